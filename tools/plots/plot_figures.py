#!/usr/bin/env python3
"""The paper's Figures 1-6 from `ndscd sweep` output (docs/REPRODUCTION.md).

    .venv/bin/python tools/plots/plot_figures.py --sweep target/sweeps/paper_nominal \
        --sweep target/sweeps/paper_aircraft --out docs/figures

For each sweep directory (its summary.csv names the plant) it writes
  fig1_<plant>_3d.png        3-D trajectories: reference, DSC, NDSC (BSC when present)
  fig2_<plant>_position.png  north, east, altitude against time
  fig3_<plant>_errors.png    position and velocity tracking errors per NED axis
  fig4_<plant>_un.png        the nominal command u_n per NED axis
  fig5_<plant>_tau_pos.png   NDSC position errors for each tau (one column per switching)
  fig6_<plant>_tau_vel.png   NDSC velocity errors for each tau
Figs. 1-4 use the default tau (the BSC row's, which always runs at the default) and the
`--switching` given (default sat). Only numpy and matplotlib (Agg backend).
"""

import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

AXES = ("n", "e", "d")
AXIS_NAMES = ("north", "east", "down")
COLORS = {"ndsc": "tab:blue", "dsc": "tab:red", "bsc": "tab:green", "ref": "k"}
TAU_COLORS = [
    "tab:blue",
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
]


def read_summary(sweep):
    with open(os.path.join(sweep, "summary.csv"), newline="") as f:
        return list(csv.DictReader(f))


def read_run(sweep, row):
    """The run's CSV as a dict of numpy columns."""
    if row["csv"] in ("", "-"):
        raise SystemExit(f"{sweep}: case {row['case']} has no per-run CSV (log_rate_hz = 0)")
    path = os.path.join(sweep, row["csv"])
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {k: data[k] for k in data.dtype.names}


def pick(rows, controller, tau=None, switching=None):
    for r in rows:
        if r["controller"] != controller:
            continue
        if tau is not None and abs(float(r["tau_s"]) - tau) > 1e-12:
            continue
        if switching is not None and r["switching"] not in ("-", switching):
            continue
        return r
    return None


def default_tau(rows):
    bsc = pick(rows, "bsc")
    if bsc is not None:
        return float(bsc["tau_s"])
    taus = sorted({float(r["tau_s"]) for r in rows})
    return taus[len(taus) // 2]


def label(r):
    s = r["controller"].upper()
    if r["switching"] not in ("-", ""):
        s += f" ({r['switching']})"
    if r["controller"] != "bsc":
        s += f", tau={float(r['tau_s']):g} s"
    return s


def save(fig, out, name):
    path = os.path.join(out, name)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"wrote {path} ({os.path.getsize(path) // 1024} KB)")
    return path


def fig1(plant, runs, out):
    fig = plt.figure(figsize=(8, 6.5))
    ax = fig.add_subplot(projection="3d")
    ref = next(iter(runs.values()))[1]
    ax.plot(ref["pe_ref"], ref["pn_ref"], -ref["pd_ref"], "k--", lw=1.2, label="reference")
    for r, d in runs.values():
        ax.plot(d["pe"], d["pn"], -d["pd"], color=COLORS[r["controller"]], lw=1, label=label(r))
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_zlabel("altitude [m]")
    ax.set_title(f"Fig. 1 ({plant}): 3-D trajectories")
    ax.legend(loc="upper left", fontsize=8)
    return save(fig, out, f"fig1_{plant}_3d.png")


def fig2(plant, runs, out):
    fig, axs = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    ref = next(iter(runs.values()))[1]
    for i, (a, name) in enumerate(
        zip(AXES, ("north [m]", "east [m]", "altitude [m]"), strict=True)
    ):
        sgn = -1.0 if a == "d" else 1.0
        axs[i].plot(ref["t"], sgn * ref[f"p{a}_ref"], "k--", lw=1.2, label="reference")
        for r, d in runs.values():
            axs[i].plot(
                d["t"], sgn * d[f"p{a}"], color=COLORS[r["controller"]], lw=1, label=label(r)
            )
        axs[i].set_ylabel(name)
        axs[i].grid(alpha=0.3)
    axs[0].legend(fontsize=8, loc="upper right")
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(f"Fig. 2 ({plant}): position response")
    fig.tight_layout()
    return save(fig, out, f"fig2_{plant}_position.png")


def fig3(plant, runs, out):
    fig, axs = plt.subplots(3, 2, figsize=(11, 7.5), sharex=True)
    for i, (a, name) in enumerate(zip(AXES, AXIS_NAMES, strict=True)):
        for r, d in runs.values():
            c = COLORS[r["controller"]]
            axs[i, 0].plot(d["t"], d[f"p{a}"] - d[f"p{a}_ref"], color=c, lw=1, label=label(r))
            axs[i, 1].plot(d["t"], d[f"v{a}"] - d[f"v{a}_ref"], color=c, lw=1, label=label(r))
        axs[i, 0].set_ylabel(f"e_p {name} [m]")
        axs[i, 1].set_ylabel(f"e_v {name} [m/s]")
        for j in range(2):
            axs[i, j].set_yscale("symlog", linthresh=0.01)
            axs[i, j].grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8)
    axs[0, 0].set_title(f"Fig. 3 ({plant}): position error (symlog, linear below 1 cm)")
    axs[0, 1].set_title("velocity error (symlog, linear below 1 cm/s)")
    axs[-1, 0].set_xlabel("t [s]")
    axs[-1, 1].set_xlabel("t [s]")
    fig.tight_layout()
    return save(fig, out, f"fig3_{plant}_errors.png")


def fig4(plant, runs, out):
    fig, axs = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    for i, (a, name) in enumerate(zip(AXES, AXIS_NAMES, strict=True)):
        for r, d in runs.values():
            axs[i].plot(d["t"], d[f"un_{a}"], color=COLORS[r["controller"]], lw=0.8, label=label(r))
        axs[i].set_ylabel(f"u_n {name} [m/s^2]")
        axs[i].grid(alpha=0.3)
    axs[0].legend(fontsize=8, loc="upper right")
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(
        f"Fig. 4 ({plant}): nominal command u_n (50 Hz samples of the control-rate command)"
    )
    fig.tight_layout()
    return save(fig, out, f"fig4_{plant}_un.png")


def fig_tau(plant, sweep, rows, out, kind):
    """Top: the capture (first 60 s, linear); bottom: the 3-D error norm over the run (log)."""
    nd = [r for r in rows if r["controller"] == "ndsc"]
    sws = sorted({r["switching"] for r in nd}, key=lambda s: (s != "sat", s))
    taus = sorted({float(r["tau_s"]) for r in nd})
    if len(taus) < 2:
        return None
    fig, axs = plt.subplots(2, len(sws), figsize=(5.5 * len(sws), 7), squeeze=False)
    var, unit = ("p", "m") if kind == "pos" else ("v", "m/s")
    for j, sw in enumerate(sws):
        for k, tau in enumerate(taus):
            r = pick(nd, "ndsc", tau, sw)
            if r is None:
                continue
            d = read_run(sweep, r)
            e = np.sqrt(sum((d[f"{var}{a}"] - d[f"{var}{a}_ref"]) ** 2 for a in AXES))
            c = TAU_COLORS[k % len(TAU_COLORS)]
            early = d["t"] <= 60.0
            axs[0, j].plot(d["t"][early], e[early], lw=0.9, color=c, label=f"tau={tau:g} s")
            axs[1, j].plot(d["t"], np.maximum(e, 1e-5), lw=0.6, color=c, label=f"tau={tau:g} s")
        axs[0, j].set_title(f"NDSC, {sw} switching")
        axs[0, j].set_ylabel(f"|e_{var}| [{unit}], first 60 s")
        axs[1, j].set_yscale("log")
        axs[1, j].set_ylabel(f"|e_{var}| [{unit}] (log)")
        axs[1, j].set_xlabel("t [s]")
        for i in range(2):
            axs[i, j].grid(alpha=0.3)
    axs[0, 0].legend(fontsize=7, ncol=2)
    n = 5 if kind == "pos" else 6
    what = "position" if kind == "pos" else "velocity"
    fig.suptitle(f"Fig. {n} ({plant}): NDSC 3-D {what} error under tau")
    fig.tight_layout()
    return save(fig, out, f"fig{n}_{plant}_tau_{kind}.png")


def plot_sweep(sweep, out, switching):
    rows = read_summary(sweep)
    if not rows:
        raise SystemExit(f"{sweep}: empty summary")
    plant = rows[0]["plant"]
    tau = default_tau(rows)
    runs = {}
    for c in ("bsc", "dsc", "ndsc"):
        r = pick(rows, c, None if c == "bsc" else tau, switching)
        if r is not None:
            runs[c] = (r, read_run(sweep, r))
    if "ndsc" not in runs or "dsc" not in runs:
        raise SystemExit(f"{sweep}: needs NDSC and DSC runs at tau {tau} ({switching})")
    written = [
        fig1(plant, runs, out),
        fig2(plant, runs, out),
        fig3(plant, runs, out),
        fig4(plant, runs, out),
    ]
    for kind in ("pos", "vel"):
        p = fig_tau(plant, sweep, rows, out, kind)
        if p:
            written.append(p)
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--sweep", action="append", required=True, help="a sweep output directory (repeatable)"
    )
    ap.add_argument("--out", required=True, help="directory for the PNGs")
    ap.add_argument("--switching", default="sat", help="NDSC switching of Figs. 1-4 (default sat)")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    for s in a.sweep:
        plot_sweep(s, a.out, a.switching)
    return 0


if __name__ == "__main__":
    sys.exit(main())
