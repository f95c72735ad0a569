#!/usr/bin/env python3
"""Equal-budget tuning of one law's cascade gains (docs/REPRODUCTION.md, "Tuned gains").

One optimiser for every law: Optuna's TPE sampler, driven by ask/tell beside Ray tasks (not
through Ray Tune), so the local run and the cluster run are one code path: the driver asks
Optuna for a trial, a Ray task (or, with --quick, a plain process) flies it, the driver tells
Optuna the objective. Every law gets the same budget (trials), the same sampler settings and a
search space of the same standing: each of the law's own gains log-uniform over
[default / 4, default * 4] around the shipped default. Trial 0 is the shipped defaults
(`enqueue_trial`), so the best is never worse than them on the training set.

A trial flies the training sweep (configs/sweeps/tune_train.toml: starts and seeds disjoint from
the held-out heldout_*.toml) with its gains: `ndscd sweep --config TRAIN --controllers LAW
--gains TRIAL.toml --jobs 1`.

Objective J_track (smaller is better), the mean over the training cases of
    rms3_m + CAPTURE_WEIGHT_M_PER_S * capture_s + SAT_WEIGHT_M * sat_un_share
where rms3_m is the steady 3-D position error RMS [m] (summary.csv, from steady_from_s),
capture_s is `settle_s` (within 5 m for good from [s]; the run's duration when never) and
sat_un_share the share of ticks with the position command at its limit [-]. A crashed case
costs CRASH_COST (the worst value); a trial whose sweep fails costs CRASH_COST too.

Experiments: `position` (A) fixes one common attitude loop for every law (`attitude_law =
"ndsc"` with the shipped attitude gains, the one the shipped NDSC flies) and tunes the position
loop; `both` (B) tunes the position and the attitude loop of the law itself.

Writes DIR/trials.csv (trial, each gain, objective, wall time) and DIR/best.toml, a gains file
for `ndscd batch --controller LAW --gains DIR/best.toml` and the sweep key `gains`.

Parallelism: without --address a local Ray (`ray.init(num_cpus=2)`); with --address a Ray
cluster (e.g. `auto`), whose workers must reach the ndscd binary and the configs at the same
paths (a shared filesystem; README.md, "Sweeps and tuning on Ray"). --quick runs without Ray
(plain processes, --parallel at a time) for tests and a first look.
"""

from __future__ import annotations

import argparse
import csv
import math
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# The objective's weights (module docstring): 20 s of capture cost as much as 1 m of steady RMS;
# a position command at its limit the whole run costs 2 m.
CAPTURE_WEIGHT_M_PER_S = 0.05
SAT_WEIGHT_M = 2.0
# A crashed case (or a failed trial): worse than any flown case can score (the largest finite
# per-case value is bounded by rms3 <~ 1e3 m over the helix plus 0.05 * 300 + 2).
CRASH_COST = 1000.0
# The search range around each default: [x / SPAN, x * SPAN], log-uniform, for every law.
SPAN = 4.0
# The attitude law that experiment A fixes for every law (with the shipped attitude gains).
COMMON_ATTITUDE_LAW = "ndsc"

# Each law's own gains and their shipped defaults (src/flight/default_controller.toml). NDSC:
# gamma, the switching gain K and the filter tau (p/q and eta stay: an exponent and a bound,
# not a gain); DSC: k_1, k_2 and tau; BSC: k_1, k_2 (no filter).
DEFAULTS = {
    "position": {"k": [0.2, 3.0], "tau_s": 0.2, "gamma": 0.05, "k_sw": 1.0},
    "attitude": {"k": [3.0, 6.0], "tau_s": 0.05, "gamma": 0.5, "k_sw": 5.0},
}
LAW_GAINS = {
    "ndsc": ["gamma", "k_sw", "tau_s"],
    "dsc": ["k1", "k2", "tau_s"],
    "bsc": ["k1", "k2"],
}


def default_of(loop: str, gain: str) -> float:
    d = DEFAULTS[loop]
    if gain == "k1":
        return d["k"][0]
    if gain == "k2":
        return d["k"][1]
    return d[gain]


def search_space(law: str, experiment: str) -> list[tuple[str, str, float]]:
    """(parameter name, loop, gain name) with the default: position loop, and for `both` the
    attitude loop too."""
    loops = ["position"] + (["attitude"] if experiment == "both" else [])
    return [(f"{loop}.{g}", loop, default_of(loop, g)) for loop in loops for g in LAW_GAINS[law]]


def gains_toml(law: str, experiment: str, params: dict[str, float], header: str = "") -> str:
    """The gains file of one trial (also best.toml): only the tuned gains and the law selection;
    everything else stays the shipped defaults."""
    lines = [header] if header else []
    lines += ["[controller]", f'law = "{law}"']
    if experiment == "position":
        lines.append(f'attitude_law = "{COMMON_ATTITUDE_LAW}"')
    for loop in ("position", "attitude"):
        mine = {k.split(".", 1)[1]: v for k, v in params.items() if k.startswith(loop + ".")}
        if not mine:
            continue
        lines.append(f"\n[controller.{loop}]")
        if "k1" in mine or "k2" in mine:
            k1 = mine.pop("k1", default_of(loop, "k1"))
            k2 = mine.pop("k2", default_of(loop, "k2"))
            lines.append(f"k = [{k1!r}, {k2!r}]")
        for name, v in mine.items():
            lines.append(f"{name} = {v!r}")
    return "\n".join(lines) + "\n"


def case_cost(row: dict[str, str]) -> float:
    if row["crashed"] == "1":
        return CRASH_COST
    rms = float(row["rms3_m"])
    settle = float(row["settle_s"])  # "nan" when never captured
    capture = float(row["sim_duration_s"]) if math.isnan(settle) else settle
    sat = float(row["sat_un_share"])
    cost = rms + CAPTURE_WEIGHT_M_PER_S * capture + SAT_WEIGHT_M * sat
    return cost if math.isfinite(cost) else CRASH_COST


def objective(rows: list[dict[str, str]]) -> float:
    """J_track of one trial's training summary (module docstring)."""
    if not rows:
        return CRASH_COST
    return sum(case_cost(r) for r in rows) / len(rows)


def run_trial(
    ndscd: str, train: str, law: str, gains_path: str, out_dir: str, cwd: str
) -> tuple[float, float, str]:
    """Flies one trial's training sweep; returns (objective, wall time [s], error text)."""
    t0 = time.monotonic()
    cmd = [
        ndscd,
        "sweep",
        "--config",
        train,
        "--controllers",
        law,
        "--gains",
        gains_path,
        "--out",
        out_dir,
        "--jobs",
        "1",
        "--log-rate",
        "0",
    ]
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        return CRASH_COST, wall, p.stderr.strip().splitlines()[-1:][0] if p.stderr else "failed"
    with open(Path(out_dir) / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return objective(rows), wall, ""


class LocalRunner:
    """Plain processes, `parallel` at a time (--quick)."""

    def __init__(self, parallel: int):
        self.pool = ThreadPoolExecutor(max_workers=parallel)
        self.slots = parallel

    def submit(self, *args):
        return self.pool.submit(run_trial, *args)

    def wait_one(self, pending):
        done, _ = wait(pending, return_when=FIRST_COMPLETED)
        return [(f, f.result()) for f in done]

    def close(self):
        self.pool.shutdown()


class RayRunner:
    """One Ray task (1 CPU) per trial, on a local instance or the cluster at `address`."""

    def __init__(self, address: str | None, num_cpus: int):
        import ray

        self.ray = ray
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        self.slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.task = ray.remote(num_cpus=1)(run_trial)

    def submit(self, *args):
        return self.task.remote(*args)

    def wait_one(self, pending):
        done, _ = self.ray.wait(list(pending), num_returns=1)
        return [(r, self.ray.get(r)) for r in done]

    def close(self):
        self.ray.shutdown()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--law", required=True, choices=sorted(LAW_GAINS))
    ap.add_argument("--budget", type=int, required=True, help="trials (trial 0 = the defaults)")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--train", default=str(ROOT / "configs/sweeps/tune_train.toml"))
    ap.add_argument("--address", help="Ray cluster address (e.g. auto); default: a local Ray")
    ap.add_argument("--quick", action="store_true", help="no Ray: plain processes")
    ap.add_argument("--experiment", choices=["position", "both"], default="position")
    ap.add_argument("--ndscd", default=str(ROOT / "target/release/ndscd"))
    ap.add_argument("--parallel", type=int, default=2, help="local CPUs / plain processes")
    ap.add_argument("--seed", type=int, default=0, help="TPE sampler seed")
    a = ap.parse_args(argv)
    if a.budget < 1:
        ap.error("--budget must be >= 1")
    if not Path(a.ndscd).is_file():
        ap.error(f"no ndscd binary at {a.ndscd} (cargo build --release)")

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = search_space(a.law, a.experiment)
    sampler = optuna.samplers.TPESampler(seed=a.seed, constant_liar=True)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    study.enqueue_trial({name: d for name, _, d in space})

    out = a.out.resolve()
    (out / "trials").mkdir(parents=True, exist_ok=True)
    train = str(Path(a.train).resolve())
    runner = LocalRunner(a.parallel) if a.quick else RayRunner(a.address, a.parallel)
    rows: list[dict] = []
    pending: dict = {}
    asked = 0
    t_start = time.monotonic()
    try:
        while asked < a.budget or pending:
            while asked < a.budget and len(pending) < runner.slots:
                trial = study.ask()
                params = {
                    name: trial.suggest_float(name, d / SPAN, d * SPAN, log=True)
                    for name, _, d in space
                }
                tdir = out / "trials" / f"t{trial.number:04d}"
                tdir.mkdir(exist_ok=True)
                gpath = tdir / "gains.toml"
                gpath.write_text(gains_toml(a.law, a.experiment, params))
                ref = runner.submit(a.ndscd, train, a.law, str(gpath), str(tdir), str(ROOT))
                pending[ref] = (trial, params)
                asked += 1
            for ref, (value, wall, err) in runner.wait_one(pending):
                trial, params = pending.pop(ref)
                study.tell(trial, value)
                rows.append({"trial": trial.number, **params, "objective": value, "wall_s": wall})
                note = f" ({err})" if err else ""
                print(f"tune {a.law} {a.experiment}: trial {trial.number} J={value:.4f}{note}")
    finally:
        runner.close()
    elapsed = time.monotonic() - t_start

    rows.sort(key=lambda r: r["trial"])
    names = [name for name, _, _ in space]
    with open(out / "trials.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["trial", *names, "objective", "wall_s"])
        for r in rows:
            w.writerow(
                [
                    r["trial"],
                    *(repr(r[n]) for n in names),
                    repr(r["objective"]),
                    f"{r['wall_s']:.3f}",
                ]
            )
    best = min(rows, key=lambda r: (r["objective"], r["trial"]))
    header = (
        f"# tools/tune.py --law {a.law} --experiment {a.experiment} --budget {a.budget}: best of"
        f" {len(rows)} trials\n# (trial {best['trial']}, J_track = {best['objective']:.6g} on"
        f" {Path(a.train).name}; trial 0, the defaults: {rows[0]['objective']:.6g})."
    )
    (out / "best.toml").write_text(
        gains_toml(a.law, a.experiment, {n: best[n] for n in names}, header)
    )
    print(
        f"tune {a.law} {a.experiment}: {len(rows)} trials in {elapsed:.1f} s"
        f" ({len(rows) / elapsed:.3f} trials/s); best trial {best['trial']}"
        f" J={best['objective']:.4f} (defaults {rows[0]['objective']:.4f}); {out / 'best.toml'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
