"""The landing Monte Carlo's table (docs/RUNWAY.md) from a sweep's summary.csv.

    .venv/bin/python -m ndsc_tools.landing_table target/sweeps/landings/summary.csv

One row per law and turbulence level, in the docs' order (NDSC, DSC, BSC; light, moderate).
A run has *landed* when it did not crash, touched down (`td_t_s` is a number, not NaN) and
stopped on the runway (`stopped_on_runway` 1): the sweep's `success` column is the helix's
tracking band and means nothing on a runway scenario. A summary with the sweep's own `landed`
column must agree with that, run by run (a disagreement is an error, not a table). The crashes
split into those without a touchdown (and of them, those that ended before 60 s of simulated
time: the take-off roll or the climb-out), those whose touchdown sank faster than the gear's
3.18 m/s, and the rest. "Flying" are the runs without a crash and without a touchdown. The
dispersions (sink rate in the last metre, along-track distance from NAV_LAND, cross-track
offset) are over the landed runs only: a crash's touchdown figures are the wreck's. The landed
column also counts the landings whose first contact was the nose wheel's (`td_nose_first` 1):
not crashed and stopped on the runway, but a poor landing, said rather than hidden.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

# The Cessna 182's gear sink-rate limit [m/s], above which the simulator calls a touchdown a
# hard landing: 1.2 x the 14 CFR 23.473(d) limit descent velocity (docs/SIMULATOR.md).
HARD_SINK_MPS = 3.18
# A crash before this much simulated time [s] happened in the take-off roll or the climb-out.
EARLY_S = 60.0
LAWS = ("ndsc", "dsc", "bsc")
TURBULENCE = ("light", "moderate")
HEADER = (
    "| law | turbulence | runs | landed and stopped on the runway (of which nose wheel first) "
    "| crashed: no touchdown "
    "(of which before 60 s) / touchdown sink > 3.18 m/s / later | flying at 520 s, no touchdown "
    "| sink, last metre, landed runs: median / max [m/s] | along from NAV_LAND: median "
    "(min..max) [m] | across, max abs [m] |"
)


def number(text: str) -> float:
    """A summary.csv number; NaN for `nan`, `NaN`, `-` or an empty field."""
    try:
        return float(text)
    except ValueError:
        return math.nan


def flag(text: str) -> bool:
    """A summary.csv 0/1 column (`-` and anything but 1 or true is false)."""
    return text.strip().lower() in ("1", "true")


def landed(row: dict[str, str]) -> bool:
    """Not crashed, a touchdown, stopped on the runway."""
    return (
        not flag(row["crashed"])
        and not math.isnan(number(row["td_t_s"]))
        and flag(row["stopped_on_runway"])
    )


@dataclass
class Cell:
    """The counts and dispersions of one law at one turbulence level."""

    law: str
    turbulence: str
    runs: int
    landed: int
    landed_nose_first: int
    crashed_no_touchdown: int
    crashed_no_touchdown_early: int
    crashed_hard: int
    crashed_later: int
    flying: int
    sink_mps: list[float]
    along_m: list[float]
    cross_m: list[float]

    def markdown(self) -> str:
        """The table's row."""
        name = "NDSC (`sat`)" if self.law == "ndsc" else self.law.upper()
        share = 100.0 * self.landed / self.runs if self.runs else math.nan
        sink = (
            f"{statistics.median(self.sink_mps):.2f} / {max(self.sink_mps):.2f}"
            if self.sink_mps
            else "-"
        )
        along = (
            f"{statistics.median(self.along_m):.0f} "
            f"({min(self.along_m):.0f}..{max(self.along_m):.0f})"
            if self.along_m
            else "-"
        )
        cross = f"{max(abs(x) for x in self.cross_m):.1f}" if self.cross_m else "-"
        return (
            f"| {name} | {self.turbulence} | {self.runs} | {self.landed} ({share:.1f} %; "
            f"{self.landed_nose_first}) | "
            f"{self.crashed_no_touchdown} ({self.crashed_no_touchdown_early}) / "
            f"{self.crashed_hard} / {self.crashed_later} | {self.flying} | {sink} | {along} | "
            f"{cross} |"
        )


def check_landed_column(rows: Iterable[dict[str, str]]) -> None:
    """Raises ValueError when the sweep's `landed` column disagrees with [`landed`]."""
    for r in rows:
        mark = r.get("landed")
        if mark is None or mark == "-":
            continue
        if flag(mark) != landed(r):
            raise ValueError(
                f"case {r.get('case', '?')}: summary.csv says landed={mark}, its columns say "
                f"{int(landed(r))} (crashed={r['crashed']}, td_t_s={r['td_t_s']}, "
                f"stopped_on_runway={r['stopped_on_runway']})"
            )


def cell(rows: Sequence[dict[str, str]], law: str, turbulence: str) -> Cell:
    """The cell of `law` at `turbulence`."""
    c = [r for r in rows if r["controller"] == law and r["turbulence"] == turbulence]
    crashed = [r for r in c if flag(r["crashed"])]
    no_td = [r for r in crashed if math.isnan(number(r["td_t_s"]))]
    early = [r for r in no_td if number(r["sim_duration_s"]) < EARLY_S]
    hard = [r for r in crashed if number(r["td_sink_mps"]) > HARD_SINK_MPS]
    ok = [r for r in c if landed(r)]
    flying = [r for r in c if not flag(r["crashed"]) and math.isnan(number(r["td_t_s"]))]
    return Cell(
        law=law,
        turbulence=turbulence,
        runs=len(c),
        landed=len(ok),
        landed_nose_first=sum(flag(r.get("td_nose_first", "-")) for r in ok),
        crashed_no_touchdown=len(no_td),
        crashed_no_touchdown_early=len(early),
        crashed_hard=len(hard),
        crashed_later=len(crashed) - len(no_td) - len(hard),
        flying=len(flying),
        sink_mps=[number(r["td_sink_mps"]) for r in ok],
        along_m=[number(r["td_along_m"]) for r in ok],
        cross_m=[number(r["td_cross_m"]) for r in ok],
    )


def cells(rows: Sequence[dict[str, str]]) -> list[Cell]:
    """Every law and turbulence level present in `rows`, in the docs' order."""
    check_landed_column(rows)
    return [
        cell(rows, law, turb)
        for law in LAWS
        for turb in TURBULENCE
        if any(r["controller"] == law and r["turbulence"] == turb for r in rows)
    ]


def read_summary(path: str) -> list[dict[str, str]]:
    """The rows of a summary.csv."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def table(rows: Sequence[dict[str, str]]) -> str:
    """The markdown table, header included."""
    lines = [HEADER, "|" + "---|" * 9]
    lines += [c.markdown() for c in cells(rows)]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("summary", help="the landings sweep's summary.csv")
    args = ap.parse_args(argv)
    print(table(read_summary(args.summary)))


if __name__ == "__main__":
    main()
