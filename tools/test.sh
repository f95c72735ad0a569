#!/usr/bin/env bash
# The one test command (README): installs what the tests need, builds, and runs every suite.
#   1. a Python venv in .venv with the pinned packages of tools/requirements.txt
#      (pymavlink, mavsdk 4.x, MAVProxy, matplotlib, pytest, ruff) and the project's package
#      ndsc_tools (tools/venv.sh);
#   2. formatting and lints (cargo fmt --check, cargo clippy -D warnings; ruff check and
#      ruff format --check on the Python files, configured in pyproject.toml), and a grep that
#      the pure layers (src/control, src/guidance, src/flight) import no simulator, MAVLink or
#      tokio and touch no sockets, files or clock;
#   3. the Rust suites (unit, property, integration over loopback UDP), release profile so the
#      closed-loop flights run at full speed;
#   4. the Python end-to-end suites (tests/e2e) against the real binaries, the plot scripts'
#      tests (tests/plots) and the package's own tests (tests/tools, no binaries needed).
# Usage: tools/test.sh [--no-python] [--no-lint]
set -euo pipefail
cd "$(dirname "$0")/.."

python_suite=1
lint=1
for arg in "$@"; do
  case "$arg" in
    --no-python) python_suite=0 ;;
    --no-lint) lint=0 ;;
    *) echo "usage: tools/test.sh [--no-python] [--no-lint]" >&2; exit 2 ;;
  esac
done

step() { printf '\n== %s\n' "$*"; }

if [ "$python_suite" = 1 ]; then
  step "python venv (.venv, pinned tools/requirements.txt)"
  tools/venv.sh
fi

if [ "$lint" = 1 ]; then
  step "cargo fmt --check"
  cargo fmt --all -- --check
  if [ "$python_suite" = 1 ]; then
    step "ruff check, ruff format --check (pyproject.toml)"
    .venv/bin/ruff check .
    .venv/bin/ruff format --check .
  fi
  step "cargo clippy -D warnings"
  cargo clippy --workspace --all-targets --release -- -D warnings
fi

step "pure layers: no simulator, MAVLink or async types, no sockets, files or clock"
# src/control, src/guidance and src/flight live in the daemon crate next to the edge that uses
# the simulator (guidance reads the vehicle's mission items), so the crate boundary cannot
# enforce this; the adapters are src/sim_adapter.rs and src/airframe_model.rs. Comment lines
# are skipped (docs may name the simulator).
pure_pattern='ndsc_sim|mavlink|tokio|std::net|std::fs|UdpSocket|TcpStream|TcpListener|File::|OpenOptions|Instant::now|SystemTime'
if grep -rnE "$pure_pattern" src/control src/guidance src/flight | grep -vE '^[^:]+:[0-9]+:[[:space:]]*//'; then
  echo "the pure layers must not use these (move the code to the edge)" >&2
  exit 1
fi

step "cargo test (release)"
cargo test --workspace --release

if [ "$python_suite" = 1 ]; then
  step "python end-to-end tests (real pymavlink, MAVSDK, MAVProxy), plot and package tests"
  # the binaries the e2e tests drive, built by the cargo test step above
  export NDSCD_BIN="$PWD/target/release/ndscd" NDSC_SIM_BIN="$PWD/target/release/ndsc-sim"
  # one run per directory: each keeps its own pytest.ini (timeouts) and conftest
  .venv/bin/python -m pytest -q tests/e2e
  .venv/bin/python -m pytest -q tests/plots
  .venv/bin/python -m pytest -q tests/tools
fi

step "all suites passed"
