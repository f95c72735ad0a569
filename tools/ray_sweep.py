#!/usr/bin/env python3
"""`ndscd sweep` on Ray: one Ray task per case (README.md, "Sweeps and tuning on Ray").

Each task runs the per-case contract `ndscd sweep --config X --only CASE --out TMP/CASE --jobs 1`
(the same binary, config and flags, one case), then the driver writes DIR/summary.csv (and each
further window's summary_from_S.csv) with the rows in case order under the in-process sweep's
header, moves each case's per-run CSV to
DIR/runs/ and copies the sweep file to DIR/sweep.toml. The rows equal `ndscd sweep`'s except
`wall_s` (each run's own wall time). Relative paths (--config, --ndscd, --gains) are taken
against the current directory, which the tasks also run in: on a cluster the workers must see
the binary and the configs at the same paths (a shared filesystem), or ship them with Ray's
runtime_env (README.md).
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def list_cases(ndscd: str, config: str, extra: list[str]) -> list[str]:
    """The sweep's case ids, from `ndscd sweep --list` (the grid is expanded in one place, the
    binary, not again in Python)."""
    p = subprocess.run(
        [ndscd, "sweep", "--config", config, "--list", *extra],
        capture_output=True,
        text=True,
        check=True,
    )
    return [line.split()[0] for line in p.stdout.splitlines() if line.strip()]


def run_case(ndscd: str, config: str, case: str, tmp: str, cwd: str, extra: list[str]) -> None:
    """One case through the per-case contract, into TMP/CASE (summary.csv and, per further
    window, summary_from_S.csv)."""
    out = Path(tmp) / case
    cmd = [ndscd, "sweep", "--config", config, "--only", case, "--out", str(out), "--jobs", "1"]
    p = subprocess.run([*cmd, *extra], cwd=cwd, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise RuntimeError(f"case {case}: {' '.join(cmd)} failed: {p.stderr.strip()}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--config", required=True, help="sweep file (configs/sweeps/*.toml)")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--address", help="Ray cluster address (e.g. auto); default: a local Ray")
    ap.add_argument("--num-cpus", type=int, default=2, help="CPUs of the local Ray")
    ap.add_argument("--ndscd", default=str(ROOT / "target/release/ndscd"))
    ap.add_argument("--log-rate", help="passed to ndscd sweep --log-rate")
    ap.add_argument("--gains", help="passed to ndscd sweep --gains")
    ap.add_argument("--controllers", help="passed to ndscd sweep --controllers")
    a = ap.parse_args(argv)

    extra: list[str] = []
    for flag, v in (("--log-rate", a.log_rate), ("--gains", a.gains)):
        if v is not None:
            extra += [flag, v]
    sel = ["--controllers", a.controllers] if a.controllers else []
    cwd = os.getcwd()
    cases = list_cases(a.ndscd, a.config, sel)
    if not cases:
        print("ray_sweep: no cases", file=sys.stderr)
        return 1

    import ray

    if a.address:
        ray.init(address=a.address, log_to_driver=False)
    else:
        ray.init(num_cpus=a.num_cpus, include_dashboard=False, log_to_driver=False)
    task = ray.remote(num_cpus=1)(run_case)
    out = a.out
    (out / "runs").mkdir(parents=True, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix="ray_sweep_", dir=out)
    try:
        refs = [task.remote(a.ndscd, a.config, c, tmp, cwd, extra) for c in cases]
        ray.get(refs)
    finally:
        ray.shutdown()

    # Each case's row is kept as the bytes ndscd wrote (no second CSV writer to differ in
    # quoting); the csv module only checks that it is one record of that case. The same for
    # each further window's summary_from_S.csv (the sweep key also_steady_from_s).
    names = sorted(p.name for p in (Path(tmp) / cases[0]).glob("summary*.csv"))
    for name in names:
        header = None
        rows: list[str] = []
        for case in cases:
            text = (Path(tmp) / case / name).read_text()
            head, _, rest = text.partition("\n")
            if header is None:
                header = head
            elif head != header:
                raise RuntimeError(f"case {case}: another header in {name}")
            body = list(csv.reader(rest.splitlines()))
            if len(body) != 1 or body[0][0] != case:
                raise RuntimeError(f"case {case}: expected its one row in {name}, got {len(body)}")
            rows.append(rest.rstrip("\n"))
        (out / name).write_text("".join(line + "\n" for line in [header, *rows]))
    for case in cases:
        run_csv = Path(tmp) / case / "runs" / f"{case}.csv"
        if run_csv.exists():
            shutil.move(str(run_csv), out / "runs" / run_csv.name)
    shutil.copy(a.config, out / "sweep.toml")
    shutil.rmtree(tmp)
    print(f"ray_sweep: {len(cases)} cases; {out / 'summary.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
