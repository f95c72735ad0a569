"""tools/ray_sweep.py against the in-process `ndscd sweep`, and a tiny `tools/tune.py --quick`.

The Ray test starts a local Ray instance (2 CPUs) for one small sweep (3 cases) and shuts it
down; both tests take a few seconds of flight each.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import tomllib

REPO = Path(__file__).resolve().parents[2]
BIN = os.environ.get("NDSCD_BIN", str(REPO / "target" / "release" / "ndscd"))
DATA = Path(__file__).resolve().parent / "data"
PY = sys.executable


def read(path: Path) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(path.read_text().splitlines()))
    return rows[0], rows[1:]


def test_ray_sweep_writes_the_in_process_sweeps_rows(tmp_path):
    cfg = str(DATA / "ray_small.toml")
    local, ray_out = tmp_path / "local", tmp_path / "ray"
    subprocess.run(
        [BIN, "sweep", "--config", cfg, "--out", str(local), "--jobs", "2"],
        check=True,
        cwd=REPO,
        capture_output=True,
        timeout=60,
    )
    subprocess.run(
        [PY, "tools/ray_sweep.py", "--config", cfg, "--out", str(ray_out), "--ndscd", BIN],
        check=True,
        cwd=REPO,
        capture_output=True,
        timeout=90,
    )
    for name in ("summary.csv", "summary_from_15.csv"):
        h1, r1 = read(local / name)
        h2, r2 = read(ray_out / name)
        assert h1 == h2
        assert len(r1) == 3 and [r[0] for r in r2] == [r[0] for r in r1]
        wall = h1.index("wall_s")
        # Every column but each run's own wall time is the same text.
        for a, b in zip(r1, r2, strict=True):
            assert a[:wall] + a[wall + 1 :] == b[:wall] + b[wall + 1 :]
        # The rows are real runs, not headers or blanks: three laws, finite errors.
        assert sorted(r[h1.index("controller")] for r in r1) == ["bsc", "dsc", "ndsc"]
        assert all(float(r[h1.index("rms3_m")]) >= 0.0 for r in r2)
    # The two windows are those of the file.
    h, r60 = read(ray_out / "summary.csv")
    _, r15 = read(ray_out / "summary_from_15.csv")
    col = h.index("steady_from_s")
    assert {r[col] for r in r60} == {"10"} and {r[col] for r in r15} == {"15"}


def test_tune_quick_starts_from_the_defaults_and_writes_a_loadable_best(tmp_path):
    out = tmp_path / "tune"
    budget = 3
    subprocess.run(
        [
            PY,
            "tools/tune.py",
            "--law",
            "dsc",
            "--budget",
            str(budget),
            "--out",
            str(out),
            "--quick",
            "--train",
            str(DATA / "tune_tiny.toml"),
            "--ndscd",
            BIN,
        ],
        check=True,
        cwd=REPO,
        capture_output=True,
        timeout=90,
    )
    header, rows = read(out / "trials.csv")
    assert header == [
        "trial",
        "position.k1",
        "position.k2",
        "position.tau_s",
        "objective",
        "wall_s",
    ]
    assert len(rows) == budget
    assert [int(r[0]) for r in rows] == list(range(budget))
    # Trial 0 is the shipped defaults (src/flight/default_controller.toml, [controller.position]).
    shipped = tomllib.loads((REPO / "src/flight/default_controller.toml").read_text())
    pos = shipped["controller"]["position"]
    assert [float(x) for x in rows[0][1:4]] == [pos["k"][0], pos["k"][1], pos["tau_s"]]
    # The best is no worse than the defaults, and best.toml holds the best trial's gains.
    objectives = [float(r[4]) for r in rows]
    best = tomllib.loads((out / "best.toml").read_text())
    i = objectives.index(min(objectives))
    assert best["controller"]["law"] == "dsc"
    assert best["controller"]["position"]["k"] == [float(rows[i][1]), float(rows[i][2])]
    # ... and flies: ndscd batch loads it (and refuses it for another law).
    ok = subprocess.run(
        [
            BIN,
            "batch",
            "--controller",
            "dsc",
            "--gains",
            str(out / "best.toml"),
            "--duration",
            "2",
            "--out",
            str(tmp_path / "b.csv"),
        ],
        check=False,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith("aircraft dsc")
    bad = subprocess.run(
        [
            BIN,
            "batch",
            "--controller",
            "bsc",
            "--gains",
            str(out / "best.toml"),
            "--duration",
            "2",
            "--out",
            str(tmp_path / "c.csv"),
        ],
        check=False,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert bad.returncode != 0 and "for dsc" in bad.stderr
    assert not (tmp_path / "c.csv").exists()
