#!/usr/bin/env bash
# The Python venv (.venv) with the pinned packages of tools/requirements.txt and the project's
# own package ndsc_tools (tools/ndsc_tools, pyproject.toml; an editable install, so edits to it
# need no reinstall), created or updated when either file changes. Used by tools/test.sh and
# tools/reproduce.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$py" -m venv .venv
fi
stamp=.venv/.requirements.sha256
want=$(cat tools/requirements.txt pyproject.toml | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -r tools/requirements.txt
  # --no-deps: its dependencies are the pinned ones above.
  .venv/bin/python -m pip install --quiet --no-deps -e .
  echo "$want" > "$stamp"
fi
.venv/bin/python -c "import pymavlink, mavsdk, MAVProxy, matplotlib, pytest, ndsc_tools; print('venv ok')"
.venv/bin/ruff --version
