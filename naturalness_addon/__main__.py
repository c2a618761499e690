"""`python -m naturalness_addon COMMAND ...` -- each command lives in naturalness_addon/cli/COMMAND.py.

A command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int`` (the exit
status). Modules are imported only when their command runs, so ``--help`` stays fast.
"""
from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = ("demo", "train", "score", "smooth", "validate", "stats", "bench")


def _load(name):
    return importlib.import_module(f"{__package__}.cli.{name.replace('-', '_')}")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog="python -m naturalness_addon",
                                     description="Naturalness of human motion (Ren 2006): tools outside Blender.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    available = {}
    for name in COMMANDS:
        try:
            module = _load(name)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.endswith(f"cli.{name}"):
                continue  # command not built yet
            raise
        available[name] = module
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    return int(available[args.command].run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
