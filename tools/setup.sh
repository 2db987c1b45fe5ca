#!/usr/bin/env bash
# Build (or refresh) the project's environment in .venv from the hashed lock, then
# install trunkdyn itself in editable mode. Idempotent: a second run with an unchanged
# lock only re-installs the project (seconds).
#
# The lock is regenerated with (see requirements.in):
#   uv pip compile --universal --generate-hashes --python-version 3.11 requirements.in -o environment.lock
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-}
if [ -z "$PY" ]; then
  for cand in python3.11 python3; do
    if command -v "$cand" >/dev/null 2>&1; then PY=$cand; break; fi
  done
fi
if [ -z "$PY" ] || ! "$PY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  echo "setup: Python 3.11 is needed (set PYTHON=/path/to/python3.11)" >&2
  exit 2
fi

if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.environment.lock.sha256
want=$(sha256sum environment.lock | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  .venv/bin/python -m pip install --quiet --disable-pip-version-check --require-hashes \
    -r environment.lock
  echo "$want" > "$stamp"
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps \
  --no-build-isolation -e .
# The Jupyter kernel papermill runs the notebooks with is this environment's Python.
.venv/bin/python -m ipykernel install --sys-prefix --name python3 --display-name "trunkdyn (.venv)" >/dev/null
# The browser test of the book (tests/test_book.py) drives Debian's headless Chromium.
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
        chromium chromium-driver; } >/dev/null 2>&1 \
      || echo "setup: could not install chromium chromium-driver; the browser test of the book needs them" >&2
  else
    echo "setup: the browser test of the book needs chromium and chromium-driver (apt-get install chromium chromium-driver)" >&2
  fi
fi
