"""Blender logs from C straight onto stdout (files loaded, renders saved); commands whose stdout carries a
report (JSON lines) send that chatter to stderr instead."""
from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def stdout_to_stderr():
    """Redirect file descriptor 1 to 2 for the duration (C-level writes included)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
