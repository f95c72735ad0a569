"""tools/ndsc_tools/landing_table.py on a hand-written summary.csv: each run's category, the
counts and the dispersions of the table's rows, and the `landed` column's cross-check.

The rows below are written by hand (the columns the table reads, plus a few it must ignore);
what each should count as is said beside it, from the definitions in docs/RUNWAY.md.
"""

import csv
import math

import pytest

from ndsc_tools import landing_table as lt

COLUMNS = [
    "case",
    "controller",
    "turbulence",
    "success",
    "crashed",
    "sim_duration_s",
    "td_t_s",
    "td_sink_mps",
    "td_along_m",
    "td_cross_m",
    "stopped_on_runway",
]

# case, law, turbulence, success, crashed, sim_duration_s, td_t_s, sink, along, cross, stopped
ROWS = [
    # NDSC light: 3 landed, 1 ran off the runway, 1 flying, 4 crashes of each kind.
    ("c0", "ndsc", "light", "0", "0", "520", "398.1", "0.48", "122.5", "0.1", "1"),  # landed
    ("c1", "ndsc", "light", "0", "0", "520", "401.0", "1.10", "80", "-2.5", "1"),  # landed
    ("c2", "ndsc", "light", "1", "0", "520", "395.0", "0.70", "200", "1.5", "1"),  # landed
    ("c3", "ndsc", "light", "0", "0", "520", "399.0", "0.90", "150", "9.0", "0"),  # ran off
    ("c4", "ndsc", "light", "1", "0", "520", "nan", "nan", "nan", "nan", "-"),  # flying
    ("c5", "ndsc", "light", "0", "1", "41.3", "nan", "nan", "nan", "nan", "-"),  # early crash
    ("c6", "ndsc", "light", "0", "1", "250", "nan", "nan", "nan", "nan", "-"),  # crash, no td
    ("c7", "ndsc", "light", "0", "1", "380", "379.0", "3.50", "20", "0.5", "0"),  # hard
    ("c8", "ndsc", "light", "0", "1", "420", "398.0", "1.20", "110", "0.3", "1"),  # later
    # A stopped_on_runway of 1 without a touchdown (not what the sweep writes) is not landed.
    ("c9", "ndsc", "light", "0", "0", "520", "nan", "nan", "nan", "nan", "1"),  # flying
    # DSC moderate: one landed run, one hard touchdown exactly at the limit (not hard: > only).
    ("d0", "dsc", "moderate", "0", "0", "520", "402.0", "2.00", "-11", "4.0", "1"),  # landed
    ("d1", "dsc", "moderate", "0", "1", "400", "399.0", "3.18", "30", "0.1", "0"),  # later
]


def write(path, rows, extra=None):
    cols = COLUMNS + ([extra[0]] if extra else [])
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for i, r in enumerate(rows):
            w.writerow(list(r) + ([extra[1][i]] if extra else []))
    return str(path)


def test_each_run_is_counted_where_the_definitions_put_it(tmp_path):
    rows = lt.read_summary(write(tmp_path / "summary.csv", ROWS))
    cells = lt.cells(rows)
    assert [(c.law, c.turbulence) for c in cells] == [("ndsc", "light"), ("dsc", "moderate")]
    n = cells[0]
    assert n.runs == 10
    assert n.landed == 3
    assert (n.crashed_no_touchdown, n.crashed_no_touchdown_early) == (2, 1)
    assert (n.crashed_hard, n.crashed_later) == (1, 1)
    assert n.flying == 2
    assert sorted(n.sink_mps) == [0.48, 0.70, 1.10]
    assert n.markdown() == (
        "| NDSC (`sat`) | light | 10 | 3 (30.0 %; 0) | 2 (1) / 1 / 1 | 2 | 0.70 / 1.10 | "
        "122 (80..200) | 2.5 |"
    )
    d = cells[1]
    assert (d.runs, d.landed, d.crashed_hard, d.crashed_later) == (2, 1, 0, 1)
    assert d.markdown() == (
        "| DSC | moderate | 2 | 1 (50.0 %; 0) | 0 (0) / 0 / 1 | 0 | 2.00 / 2.00 | -11 (-11..-11) | "
        "4.0 |"
    )


def test_the_table_has_the_docs_header_and_one_line_per_cell(tmp_path):
    text = lt.table(lt.read_summary(write(tmp_path / "summary.csv", ROWS)))
    lines = text.splitlines()
    assert lines[0] == lt.HEADER
    assert lines[0].count("|") == 10
    assert lines[1] == "|---|---|---|---|---|---|---|---|---|"
    assert len(lines) == 4


def test_the_sweeps_landed_column_must_agree(tmp_path):
    marks = ["1", "1", "1", "0", "0", "0", "0", "0", "0", "0", "1", "0"]
    ok = write(tmp_path / "ok.csv", ROWS, ("landed", marks))
    assert lt.cells(lt.read_summary(ok))[0].landed == 3
    # The helix's success column is not the verdict: c2 (success 1) is landed, c4 is not.
    assert [lt.landed(r) for r in lt.read_summary(ok)][2:5] == [True, False, False]
    bad = list(marks)
    bad[9] = "1"  # c9: stopped_on_runway 1 but no touchdown
    path = write(tmp_path / "bad.csv", ROWS, ("landed", bad))
    with pytest.raises(ValueError, match="case c9"):
        lt.cells(lt.read_summary(path))


def test_numbers_read_as_the_sweep_writes_them():
    assert math.isnan(lt.number("nan")) and math.isnan(lt.number("NaN"))
    assert math.isnan(lt.number("-"))
    assert lt.number("3.18") == 3.18
    assert lt.flag("1") and not lt.flag("0") and not lt.flag("-")


def test_main_prints_the_table(tmp_path, capsys):
    lt.main([write(tmp_path / "summary.csv", ROWS)])
    out = capsys.readouterr().out
    assert out.splitlines()[2].startswith("| NDSC (`sat`) | light | 10 | 3 (30.0 %; 0)")


def test_nose_wheel_first_landings_are_counted_among_the_landed(tmp_path):
    # c1 touched nose wheel first and stopped on the runway: landed, and counted as such;
    # c3 (nose first too) ran off the runway: not landed, so not in the count.
    nose = ["0", "1", "0", "1", "-", "-", "-", "0", "0", "-", "0", "0"]
    rows = lt.read_summary(write(tmp_path / "s.csv", ROWS, ("td_nose_first", nose)))
    n = lt.cells(rows)[0]
    assert (n.landed, n.landed_nose_first) == (3, 1)
    assert n.markdown().startswith("| NDSC (`sat`) | light | 10 | 3 (30.0 %; 1) |")
