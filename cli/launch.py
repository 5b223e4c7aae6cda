"""The console scripts: each run goes to the resident server if one answers, else runs here and starts one.

See `resident`: a run on the server skips the ~0.9 s that loading the
libraries takes in a fresh interpreter. This module imports nothing heavy
before it knows which way the run goes.
"""

from __future__ import annotations

import sys


def _launch(command: str):
    from . import resident

    if resident.enabled():
        code = resident.run_on_server(command, sys.argv)
        if code is not None:
            sys.exit(code)
    import importlib

    try:
        importlib.import_module(f"capsule_elastometry.cli.{resident.COMMANDS[command]}").main()
    finally:
        resident.start_server()


def fit():
    """``capsule-fit``."""
    _launch("fit")


def solve():
    """``capsule-solve``."""
    _launch("solve")


def study():
    """``capsule-study``."""
    _launch("study")
