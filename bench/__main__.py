"""Run benchmarks: `python -m bench` lists them, `python -m bench NAME [ARGS]` runs one, `all` runs every one."""
from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def available() -> list[str]:
    here = Path(__file__).parent
    return sorted(m.name for m in pkgutil.iter_modules([str(here)]) if not m.name.startswith("_"))


def main(argv) -> int:
    names = available()
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: python -m bench NAME [ARGS] | all\navailable:", " ".join(names))
        return 0 if argv else 2
    if argv[0] == "all":
        status = 0
        for name in names:
            print(f"== {name}", flush=True)
            status |= int(importlib.import_module(f"bench.{name}").main([]) or 0)
        return status
    if argv[0] not in names:
        print(f"unknown benchmark {argv[0]!r}; expected one of: {' '.join(names)}", file=sys.stderr)
        return 2
    return int(importlib.import_module(f"bench.{argv[0]}").main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
