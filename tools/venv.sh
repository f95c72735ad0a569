#!/usr/bin/env bash
# The Python venv (.venv) with the pinned packages of tools/requirements.txt, created or updated
# when the requirements change. Used by tools/test.sh and tools/reproduce.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$py" -m venv .venv
fi
stamp=.venv/.requirements.sha256
want=$(sha256sum tools/requirements.txt | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -r tools/requirements.txt
  echo "$want" > "$stamp"
fi
.venv/bin/python -c "import pymavlink, mavsdk, MAVProxy, matplotlib, pytest; print('venv ok')"
.venv/bin/ruff --version
