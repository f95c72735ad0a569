#!/usr/bin/env bash
# One run of every performance figure (and target) on this machine (docs/PERFORMANCE.md):
# criterion medians, batch vs JSBSim c172p, lockstep over UDP vs a bare UDP ping-pong, the
# real-time loop at 250 Hz idle and with the ground link flooded (jitter, latency, RSS, CPU),
# a sweep of ten 300 s helix runs, and a fleet of 20 (`up --vehicles 20`: CPU in real time,
# vehicle-seconds per wall second in lockstep).
#
#   tools/bench.sh            # real-time runs of 60 s each, criterion --quick
#   tools/bench.sh --quick    # real-time runs of 20 s each
#
# JSBSim comes from PyPI (jsbsim==1.3.3, pinned) into its own venv .venv-bench (gitignored).
set -euo pipefail
cd "$(dirname "$0")/.."

RT_S=60
for a in "$@"; do
    case "$a" in
        --quick) RT_S=20 ;;
        *) echo "usage: tools/bench.sh [--quick]" >&2; exit 2 ;;
    esac
done

VENV=.venv-bench
if ! "$VENV/bin/python" -c 'import jsbsim; assert jsbsim.__version__ == "1.3.3"' 2>/dev/null; then
    echo "bench: creating $VENV with jsbsim==1.3.3" >&2
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet jsbsim==1.3.3
fi

echo "bench: building (release)" >&2
cargo build --release --quiet --bins --example udp_pingpong --example timer_jitter
echo "bench: criterion benches (--quick)" >&2
cargo bench --quiet -p ndscd --bench control_step --bench cascade_step -- --quick >/dev/null 2>&1
cargo bench --quiet -p ndsc-sim --bench physics_step -- --quick >/dev/null 2>&1

exec "$VENV/bin/python" tools/bench/bench_run.py --jsbsim-python "$VENV/bin/python" \
    --realtime-s "$RT_S" --json target/bench.json
