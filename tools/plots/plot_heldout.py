#!/usr/bin/env python3
"""Held-out Monte Carlo of the tuned gains (docs/REPRODUCTION.md, "Tuned gains").

    .venv/bin/python tools/plots/plot_heldout.py --sweep default=target/sweeps/heldout_default \\
        --sweep A=target/sweeps/heldout_tuned_a --sweep B=target/sweeps/heldout_tuned_b \\
        [--file summary_from_150.csv] --out docs/figures --name from60

Prints markdown tables: per gains set and law (pooled over starts and turbulence) the runs,
success rate (summary.csv's `success`: no crash and within 20 m over the steady window),
crashes, capture time median (`settle_s`, within 5 m for good; never = the run's length) and the
steady RMS median / p90; then claim 1 per start offset: each law's capture median and the share
of paired draws (same start, turbulence and draw: common random numbers) in which NDSC is
within 5 m for good earlier than DSC, and earlier than BSC. Writes
fig9_heldout_<name>.png (capture median and success against the start, per law and gains set).
"""

import argparse
import csv
import math
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ORDER = ("ndsc", "dsc", "bsc")


def start_m(row):
    m = re.search(r"helix_start_(\d+)m", row["scenario"])
    return int(m.group(1)) if m else -1


def capture_s(row):
    s = float(row["settle_s"])
    return float(row["sim_duration_s"]) if math.isnan(s) or row["crashed"] == "1" else s


def pct(x, q):
    x = [v for v in x if math.isfinite(v)]
    return float(np.percentile(x, q)) if x else float("nan")


def load(path, name="summary.csv"):
    with open(os.path.join(path, name), newline="") as f:
        return list(csv.DictReader(f))


def pooled_table(sets):
    lines = [
        "| gains | law | runs | success | crashed | capture median [s] | RMS median [m] | RMS p90 [m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, rows in sets.items():
        for law in ORDER:
            rs = [r for r in rows if r["controller"] == law]
            if not rs:
                continue
            ok = sum(int(r["success"]) for r in rs)
            crashed = sum(int(r["crashed"]) for r in rs)
            rms = [float(r["rms3_m"]) for r in rs if r["crashed"] == "0"]
            lines.append(
                f"| {label} | {law.upper()} | {len(rs)} | {100.0 * ok / len(rs):.0f} % | {crashed} | "
                f"{pct([capture_s(r) for r in rs], 50):.1f} | {pct(rms, 50):.3f} | {pct(rms, 90):.3f} |"
            )
    return "\n".join(lines)


def paired_faster(rows, a, b, start):
    key = lambda r: (r["turbulence"], r["mc_sample"])
    ra = {key(r): capture_s(r) for r in rows if r["controller"] == a and start_m(r) == start}
    rb = {key(r): capture_s(r) for r in rows if r["controller"] == b and start_m(r) == start}
    common = sorted(set(ra) & set(rb))
    if not common:
        return float("nan")
    return 100.0 * sum(ra[k] < rb[k] for k in common) / len(common)


def claim1_table(sets):
    lines = [
        "| gains | start [m] | NDSC capture median [s] | DSC | BSC | NDSC success | DSC | BSC | NDSC earlier than DSC | than BSC |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, rows in sets.items():
        for start in sorted({start_m(r) for r in rows}):
            med, succ = [], []
            for law in ORDER:
                rs = [r for r in rows if r["controller"] == law and start_m(r) == start]
                med.append(f"{pct([capture_s(r) for r in rs], 50):.1f}" if rs else "-")
                succ.append(
                    f"{100.0 * sum(int(r['success']) for r in rs) / len(rs):.0f} %" if rs else "-"
                )
            lines.append(
                f"| {label} | {start} | {' | '.join(med)} | {' | '.join(succ)} | "
                f"{paired_faster(rows, 'ndsc', 'dsc', start):.0f} % | "
                f"{paired_faster(rows, 'ndsc', 'bsc', start):.0f} % |"
            )
    return "\n".join(lines)


def figure(sets, out, name):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    styles = ["--", "-", ":"]
    colors = {"ndsc": "C0", "dsc": "C1", "bsc": "C2"}
    for i, (label, rows) in enumerate(sets.items()):
        starts = sorted({start_m(r) for r in rows})
        for law in ORDER:
            cap, succ = [], []
            for s in starts:
                rs = [r for r in rows if r["controller"] == law and start_m(r) == s]
                cap.append(pct([capture_s(r) for r in rs], 50))
                succ.append(100.0 * sum(int(r["success"]) for r in rs) / max(len(rs), 1))
            kw = {"ls": styles[i % 3], "color": colors[law], "marker": "o", "ms": 4}
            axes[0].plot(starts, cap, label=f"{law.upper()} {label}", **kw)
            axes[1].plot(starts, succ, **kw)
    axes[0].set_xlabel("start offset from the reference [m]")
    axes[0].set_ylabel("capture (within 5 m for good) median [s]")
    axes[1].set_xlabel("start offset from the reference [m]")
    axes[1].set_ylabel("success [%]")
    for ax in axes:
        ax.set_xscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3)
    fig.suptitle(f"Fig. 9 ({name}): held-out Monte Carlo, default against tuned gains")
    fig.tight_layout()
    path = os.path.join(out, f"fig9_heldout_{name}.png")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"wrote {path} ({os.path.getsize(path) // 1024} KB)", file=sys.stderr)


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--sweep", action="append", required=True, help="LABEL=DIR (repeatable)")
    ap.add_argument("--out", help="directory for the figure (omit: tables only)")
    ap.add_argument("--name", default="from60")
    ap.add_argument("--file", default="summary.csv", help="summary.csv or summary_from_S.csv")
    a = ap.parse_args(argv)
    sets = {}
    for s in a.sweep:
        label, _, path = s.partition("=")
        if not path:
            ap.error(f"--sweep wants LABEL=DIR, got {s!r}")
        sets[label] = load(path, a.file)
    print(pooled_table(sets))
    print()
    print(claim1_table(sets))
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        figure(sets, a.out, a.name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
