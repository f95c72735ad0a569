#!/usr/bin/env python3
"""Monte Carlo robustness figure and table from an `ndscd sweep` with [monte_carlo].

    .venv/bin/python tools/plots/plot_montecarlo.py --sweep target/sweeps/montecarlo --out docs/figures

Prints one markdown row per (turbulence, controller): runs, success rate (no crash and within
20 m over the steady window), crashes, settling time median, 3-D steady RMS median / p90 / max,
steady max p90 / max, and the worst case (largest steady max; a crash counts as worst) with its
draw. Writes fig7_montecarlo_rms.png (the RMS distributions, log scale).
"""

import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

ORDER = ("ndsc", "dsc", "bsc")


def pct(x, q):
    x = [v for v in x if math.isfinite(v)]
    return float(np.percentile(x, q)) if x else float("nan")


def groups(rows):
    out = {}
    for r in rows:
        out.setdefault((r["turbulence"], r["controller"]), []).append(r)
    turb_order = {"none": 0, "light": 1, "moderate": 2}
    return dict(
        sorted(out.items(), key=lambda kv: (turb_order.get(kv[0][0], 9), ORDER.index(kv[0][1])))
    )


def worst(rs):
    def key(r):
        return (
            int(r["crashed"]),
            float(r["max3_m"]) if math.isfinite(float(r["max3_m"])) else math.inf,
        )

    return max(rs, key=key)


def table(rows):
    lines = [
        "| turbulence | law | runs | success | crashed | settle median [s] | RMS median [m] | RMS p90 [m] | RMS max [m] | max p90 [m] | max max [m] | worst case |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (turb, law), rs in groups(rows).items():
        ok = sum(int(r["success"]) for r in rs)
        crashed = sum(int(r["crashed"]) for r in rs)
        rms = [float(r["rms3_m"]) for r in rs]
        mx = [float(r["max3_m"]) for r in rs]
        st = [float(r["settle_s"]) for r in rs]
        w = worst(rs)
        fate = "crashed" if w["crashed"] == "1" else f"max {float(w['max3_m']):.2f} m"
        wdesc = (
            f"{w['case']} (draw {w['mc_sample']}: mass x{float(w['mass_f']):.2f}, "
            f"wind ({float(w['wind_n']):.1f}, {float(w['wind_e']):.1f}) m/s; {fate})"
        )
        lines.append(
            f"| {turb} | {law.upper()} | {len(rs)} | {100.0 * ok / len(rs):.0f} % | {crashed} | "
            f"{pct(st, 50):.1f} | {pct(rms, 50):.3f} | {pct(rms, 90):.3f} | {max(v for v in rms if math.isfinite(v)) if any(math.isfinite(v) for v in rms) else float('nan'):.3f} | "
            f"{pct(mx, 90):.2f} | {max(v for v in mx if math.isfinite(v)) if any(math.isfinite(v) for v in mx) else float('nan'):.2f} | {wdesc} |"
        )
    return "\n".join(lines)


def figure(rows, out):
    g = groups(rows)
    fig, ax = plt.subplots(figsize=(9, 5))
    data, labels = [], []
    for (turb, law), rs in g.items():
        data.append(
            [max(float(r["rms3_m"]), 1e-4) for r in rs if math.isfinite(float(r["rms3_m"]))]
        )
        labels.append(f"{law.upper()}\n{turb}")
    ax.boxplot(data, whis=(0, 100))
    ax.set_xticks(range(1, len(labels) + 1), labels)
    for i, d in enumerate(data):
        ax.plot(
            np.full(len(d), i + 1) + np.random.default_rng(i).uniform(-0.15, 0.15, len(d)),
            d,
            ".",
            ms=3,
            alpha=0.5,
        )
    ax.set_yscale("log")
    ax.set_ylabel("3-D RMS error from 60 s [m] (log)")
    ax.set_title(
        "Fig. 7: Monte Carlo (mass, inertia, aero +-20 % in the simulator; wind <= 10 m/s; Dryden)"
    )
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    path = os.path.join(out, "fig7_montecarlo_rms.png")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"wrote {path} ({os.path.getsize(path) // 1024} KB)", file=sys.stderr)


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--sweep", required=True)
    ap.add_argument("--out", help="directory for fig7 (omit: table only)")
    a = ap.parse_args(argv)
    with open(os.path.join(a.sweep, "summary.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    print(table(rows))
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        figure(rows, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
