#!/usr/bin/env bash
# One entry point for developers and CI: creates .venv (Python 3.11 + requirements-dev.txt) on first use.
#   bash tools/dev.sh demo [--out DIR]   the README demo (needs nothing outside the repository)
#   bash tools/dev.sh test [pytest args]  the whole test suite (real-data tests read ../shared/data/cmu)
#   bash tools/dev.sh bench [name]        benchmarks, printed side by side with their peers
#   bash tools/dev.sh build               the installable extension zip in dist/
#   bash tools/dev.sh py ARGS             python inside the environment
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
cd "$here"
venv="${NATURALNESS_VENV:-$here/.venv}"
stamp="$venv/.requirements.sha256"
want="$(sha256sum requirements-dev.txt | cut -d' ' -f1)"
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  py="$(command -v python3.11 || command -v python3)"
  "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || {
    echo "expected Python 3.11 (bpy 5.0 needs it), found $("$py" --version)" >&2; exit 2; }
  echo "setting up $venv (first run downloads bpy, about 800 MB installed)..." >&2
  "$py" -m venv "$venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -r requirements-dev.txt >&2
  echo "$want" > "$stamp"
fi
py="$venv/bin/python"
cmd="${1:-test}"; shift || true
case "$cmd" in
  test)  exec "$py" -m pytest "$@" ;;
  demo)  exec "$py" -m naturalness_addon demo "$@" ;;
  bench) exec "$py" -m bench "$@" ;;
  build) exec "$py" tools/build_extension.py "$@" ;;
  py)    exec "$py" "$@" ;;
  *) echo "expected one of: demo test bench build py; found '$cmd'" >&2; exit 2 ;;
esac
