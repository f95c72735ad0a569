#!/usr/bin/env python3
"""Objective against trial of tools/tune.py's studies (docs/REPRODUCTION.md, "Tuned gains").

    .venv/bin/python tools/plots/plot_tuning.py --tune target/tune --out docs/figures

Reads DIR/<law>_<a|b>/trials.csv (tools/tune_all.sh's layout), prints one markdown row per
study (trials, the defaults' objective, the best and its trial, wall time per trial) and writes
fig8_tuning.png: each trial's J_track (dots) and the running best (line), per law, experiment A
and B side by side, log scale.
"""

import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ORDER = ("ndsc", "dsc", "bsc")
EXPERIMENTS = (("a", "A: common attitude loop, position tuned"), ("b", "B: both loops tuned"))


def load(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--tune", required=True)
    ap.add_argument("--out", help="directory for fig8 (omit: table only)")
    a = ap.parse_args(argv)
    studies = {}
    for tag, _ in EXPERIMENTS:
        for law in ORDER:
            p = os.path.join(a.tune, f"{law}_{tag}", "trials.csv")
            if os.path.exists(p):
                studies[(tag, law)] = load(p)
    if not studies:
        ap.error(f"no {a.tune}/<law>_<a|b>/trials.csv")
    print(
        "| experiment | law | trials | J defaults (trial 0) | J best | best trial | wall per trial [s] |"
    )
    print("|---|---|---|---|---|---|---|")
    for (tag, law), rows in studies.items():
        j = [float(r["objective"]) for r in rows]
        best = min(range(len(j)), key=lambda i: (j[i], i))
        wall = sum(float(r["wall_s"]) for r in rows) / len(rows)
        print(
            f"| {tag.upper()} | {law.upper()} | {len(rows)} | {j[0]:.4f} | {j[best]:.4f} | "
            f"{rows[best]['trial']} | {wall:.2f} |"
        )
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
        for ax, (tag, title) in zip(axes, EXPERIMENTS, strict=True):
            for i, law in enumerate(ORDER):
                rows = studies.get((tag, law))
                if not rows:
                    continue
                t = [int(r["trial"]) for r in rows]
                j = [float(r["objective"]) for r in rows]
                run = [min(j[: k + 1]) for k in range(len(j))]
                ax.plot(t, j, ".", color=f"C{i}", ms=3, alpha=0.4)
                ax.plot(t, run, "-", color=f"C{i}", label=f"{law.upper()} (best {run[-1]:.3f})")
            ax.set_yscale("log")
            ax.set_xlabel("trial (0 = the shipped defaults)")
            ax.set_title(title, fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        axes[0].set_ylabel("J_track on the training set (log)")
        fig.suptitle("Fig. 8: equal-budget tuning (Optuna TPE), objective against trial")
        fig.tight_layout()
        path = os.path.join(a.out, "fig8_tuning.png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        print(f"wrote {path} ({os.path.getsize(path) // 1024} KB)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
