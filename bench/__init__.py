"""Benchmarks: `python -m bench [NAME ...]` runs bench/NAME.py's main(); each prints its figures beside the
peer it is compared with, both measured in the same run."""
