#!/usr/bin/env python3
"""Markdown tables of chosen summary.csv columns (the numbers in docs/REPRODUCTION.md).

    .venv/bin/python tools/plots/plot_tables.py target/sweeps/paper_nominal \
        [--cols controller,tau_s,switching,settle_s,rms3_m] [--where controller=ndsc]
"""

import argparse
import csv
import math
import os
import sys

DEFAULT = "case,controller,tau_s,rate_hz,switching,mapping,settle_s,rms3_m,max3_m,max_jerk,max_jerk_steady,spikes,spikes_steady,sat_un_share,sat_thr,eps_rate_peak,eta_broken_share,crashed,success"


def fmt(v):
    try:
        x = float(v)
    except ValueError:
        return v
    if not math.isfinite(x):
        return "never" if math.isnan(x) else v
    if x == int(x) and abs(x) < 1e6 and "." not in v:
        return v
    return f"{x:.4g}" if abs(x) < 1e4 else f"{x:.0f}"


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("sweep")
    ap.add_argument("--cols", default=DEFAULT)
    ap.add_argument("--where", action="append", default=[], help="column=value (repeatable)")
    a = ap.parse_args(argv)
    cols = a.cols.split(",")
    with open(os.path.join(a.sweep, "summary.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    for w in a.where:
        k, v = w.split("=", 1)
        rows = [r for r in rows if r[k] == v]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
