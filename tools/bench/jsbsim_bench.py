#!/usr/bin/env python3
"""Steps per second of JSBSim's c172p at its default 1/120 s step, for comparison with
ndsc-sim's physics step (sim/benches/physics_step.rs).

Needs the `jsbsim` PyPI package (deliberately not in tools/requirements.txt):
    python3 -m venv /tmp/jsbvenv && /tmp/jsbvenv/bin/pip install jsbsim==1.3.3
    /tmp/jsbvenv/bin/python tools/bench/jsbsim_bench.py [--seconds 600] [--ours-ns 500]

The aircraft starts in level cruise (3000 ft, 100 KCAS, engine running, JSBSim's own trim),
then FGFDMExec::Run() is called in a loop; the timing covers only that loop. Each call from
Python adds the binding's overhead (about 0.03 us a call, measured; JSBSim's step about 5 us), as
any Python user of the package pays it. Prints one JSON object.
"""

import argparse
import json
import time

import jsbsim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0, help="simulated time to run [s]")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs; the best is reported")
    ap.add_argument(
        "--ours-ns",
        type=float,
        default=None,
        help="ndsc-sim physics step [ns] from the criterion bench, to print the ratio",
    )
    args = ap.parse_args()

    best = None
    for _ in range(args.repeats):
        fdm = jsbsim.FGFDMExec(None)  # the package's bundled aircraft, engines, systems
        fdm.set_debug_level(0)
        if not fdm.load_model("c172p"):
            raise SystemExit("cannot load c172p")
        dt = fdm.get_delta_t()
        fdm["ic/h-sl-ft"] = 3000.0
        fdm["ic/vc-kts"] = 100.0
        fdm["ic/psi-true-deg"] = 90.0
        fdm["ic/gamma-deg"] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["fcs/mixture-cmd-norm"] = 1.0
        fdm["fcs/throttle-cmd-norm"] = 0.8
        try:
            fdm["simulation/do_simple_trim"] = 1  # steady level flight
        except Exception:  # noqa: BLE001, S110 (whatever the trim raises is not what we measure)
            pass
        n = round(args.seconds / dt)
        run = fdm.run
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(n):
            run()
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        rate = n / wall
        if best is None or rate > best["steps_per_s"]:
            best = {
                "model": "c172p",
                "jsbsim_version": jsbsim.__version__,
                "dt_s": dt,
                "steps": n,
                "wall_s": wall,
                "cpu_s": cpu,
                "sim_s_per_cpu_s": n * dt / cpu,
                "steps_per_s": rate,
                "us_per_step": 1e6 / rate,
                "sim_s_per_wall_s": n * dt / wall,
                "final_altitude_ft": fdm["position/h-sl-ft"],
            }
    if args.ours_ns:
        ours = 1e9 / args.ours_ns
        best["ndsc_sim_steps_per_s"] = ours
        best["ratio_steps_per_s"] = ours / best["steps_per_s"]
        # Per simulated second: ndsc-sim runs 1000 steps/s of sim time, JSBSim 1/dt.
        best["ratio_sim_s_per_wall_s"] = (ours / 1000.0) / best["sim_s_per_wall_s"]
    print(json.dumps(best))


if __name__ == "__main__":
    main()
