"""The accuracy benchmark (issue 4): an unnatural-motion suite from held-out natural clips, and its report."""
