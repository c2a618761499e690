"""Command-line commands (see naturalness_addon/__main__.py)."""
