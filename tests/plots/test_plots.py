"""The plot scripts tools/plots/plot_figures.py and tools/plots/plot_montecarlo.py draw what the
sweep measured: each figure's curves are read back from matplotlib's artists and compared with
the CSV they were drawn from (per-run CSVs, summary.csv), read here without the scripts' code.

Run with the venv's pytest from the repository root (tools/test.sh):
    .venv/bin/python -m pytest -q tests/plots
Uses NDSCD_BIN (default target/release/ndscd); the sweeps are short (a few seconds).
"""

import csv
import importlib.util
import math
import os
import subprocess

import pytest
from matplotlib.figure import Figure

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BIN = os.environ.get("NDSCD_BIN", os.path.join(ROOT, "target", "release", "ndscd"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def sweep(tmp_path, name, body):
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(f'name = "{name}"\nscenarios = ["configs/scenarios/helix.toml"]\n' + body)
    out = tmp_path / name
    subprocess.run(
        [BIN, "sweep", "--config", str(cfg), "--out", str(out), "--jobs", "2"],
        cwd=ROOT,
        check=True,
        timeout=120,
        capture_output=True,
    )
    assert (out / "summary.csv").is_file()
    return out


def assert_png(path):
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_MAGIC, path


def load(name):
    """Imports tools/plots/<name>.py as a module (the scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(
        name, os.path.join(ROOT, "tools", "plots", f"{name}.py")
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def saved(monkeypatch):
    """Every figure saved while the fixture is active, by file name, with its artists intact."""
    figs = {}
    orig = Figure.savefig

    def record(self, fname, *a, **k):
        figs[os.path.basename(str(fname))] = self
        return orig(self, fname, *a, **k)

    monkeypatch.setattr(Figure, "savefig", record)
    return figs


def read_csv(path):
    """A CSV as a dict of float columns, read without numpy (independent of the scripts)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = {}
    for k in rows[0]:
        try:
            out[k] = [float(r[k]) for r in rows]
        except ValueError:
            pass  # a text column (the aircraft's flight mode)
    return out


def summary(sweep_dir):
    with open(sweep_dir / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


def lines_by_label(ax):
    return {ln.get_label(): ln for ln in ax.get_lines()}


@pytest.fixture(scope="module")
def binary():
    if not os.access(BIN, os.X_OK):
        pytest.fail(f"{BIN} missing: build with cargo build --release (or set NDSCD_BIN)")
    return BIN


def test_figures_1_to_6_plot_the_runs_csv_data(tmp_path, binary, saved):
    common = 'controllers = ["ndsc", "dsc", "bsc"]\nswitching = ["sat", "sign"]\nduration_s = 20.0\nsteady_from_s = 15.0\nlog_rate_hz = 10.0\n'
    nom = sweep(tmp_path, "tiny_nominal", 'plant = "nominal"\ntau_s = [0.05, 0.5]\n' + common)
    air = sweep(tmp_path, "tiny_aircraft", 'plant = "aircraft"\ntau_s = [0.2, 0.5]\n' + common)
    figs = tmp_path / "figs"
    pf = load("plot_figures")
    assert pf.main(["--sweep", str(nom), "--sweep", str(air), "--out", str(figs)]) == 0
    for plant, sw, tau in (("nominal", nom, 0.05), ("aircraft", air, 0.2)):
        names = [
            f.format(plant) + ".png"
            for f in (
                "fig1_{}_3d",
                "fig2_{}_position",
                "fig3_{}_errors",
                "fig4_{}_un",
                "fig5_{}_tau_pos",
                "fig6_{}_tau_vel",
            )
        ]
        for n in names:
            assert_png(figs / n)
            assert n in saved, n
        rows = summary(sw)
        # Figs. 1-4 draw the default tau with NDSC's `sat` (named in the legend), DSC at the
        # same tau and BSC: each curve is its run's CSV column, point for point.
        want = {
            f"NDSC (sat), tau={tau:g} s": next(
                r
                for r in rows
                if r["controller"] == "ndsc"
                and r["switching"] == "sat"
                and float(r["tau_s"]) == tau
            ),
            f"DSC, tau={tau:g} s": next(
                r for r in rows if r["controller"] == "dsc" and float(r["tau_s"]) == tau
            ),
            "BSC": next(r for r in rows if r["controller"] == "bsc"),
        }
        fig4 = saved[names[3]]
        fig2 = saved[names[1]]
        for lab, r in want.items():
            d = read_csv(sw / r["csv"])
            for i, a in enumerate(("n", "e", "d")):
                ln = lines_by_label(fig4.axes[i])[lab]
                assert list(ln.get_xdata()) == d["t"], (plant, lab, a)
                assert list(ln.get_ydata()) == d[f"un_{a}"], (plant, lab, a)
                # Fig. 2's third panel is altitude: minus the down position.
                ln = lines_by_label(fig2.axes[i])[lab]
                sgn = -1.0 if a == "d" else 1.0
                assert list(ln.get_ydata()) == [sgn * x for x in d[f"p{a}"]], (plant, lab, a)
        # Figs. 5-6: one curve per tau and switching, the 3-D error norm of that run's CSV.
        for n, var in ((names[4], "p"), (names[5], "v")):
            fig = saved[n]
            for j, sw_name in enumerate(("sat", "sign")):
                bottom = fig.axes[2 + j]  # subplots(2, 2): the bottom row, log scale
                assert bottom.get_yscale() == "log"
                nd = [r for r in rows if r["controller"] == "ndsc" and r["switching"] == sw_name]
                assert len(bottom.get_lines()) == len(nd) == 2, (n, sw_name)
                for r in nd:
                    d = read_csv(sw / r["csv"])
                    e = [
                        max(
                            math.sqrt(
                                sum((d[f"{var}{a}"][k] - d[f"{var}{a}_ref"][k]) ** 2 for a in "ned")
                            ),
                            1e-5,
                        )
                        for k in range(len(d["t"]))
                    ]
                    ln = lines_by_label(bottom)["tau={:g} s".format(float(r["tau_s"]))]
                    assert ln.get_ydata() == pytest.approx(e, rel=1e-12, abs=0), (n, r["case"])


def test_montecarlo_figure_and_table_plot_the_summary(tmp_path, binary, saved, capsys):
    mc = sweep(
        tmp_path,
        "tiny_mc",
        'plant = "aircraft"\ncontrollers = ["ndsc", "bsc"]\nturbulence = ["light"]\n'
        "duration_s = 15.0\nsteady_from_s = 10.0\nlog_rate_hz = 0.0\n"
        "[monte_carlo]\nsamples = 3\nmass = 0.2\ninertia = 0.2\naero = 0.2\nwind_max_mps = 10.0\n",
    )
    figs = tmp_path / "figs"
    pm = load("plot_montecarlo")
    assert pm.main(["--sweep", str(mc), "--out", str(figs)]) == 0
    out = capsys.readouterr().out
    assert_png(figs / "fig7_montecarlo_rms.png")
    rows = summary(mc)
    lines = [line for line in out.splitlines() if line.startswith("| light")]
    assert [line.split("|")[2].strip() for line in lines] == ["NDSC", "BSC"], out
    ax = saved["fig7_montecarlo_rms.png"].axes[0]
    # One box per law; the dots over box i are that law's three RMS values (floored at 1e-4).
    dots = [ln for ln in ax.get_lines() if ln.get_marker() == "."]
    assert len(dots) == 2
    for i, (law, line) in enumerate(zip(("ndsc", "bsc"), lines, strict=True)):
        rms = sorted(max(float(r["rms3_m"]), 1e-4) for r in rows if r["controller"] == law)
        assert sorted(dots[i].get_ydata()) == rms, law
        assert all(abs(x - (i + 1)) <= 0.15 for x in dots[i].get_xdata()), law
        cells = [c.strip() for c in line.split("|")]
        # runs, and the median RMS the table prints, from the summary itself.
        assert cells[3] == "3", line
        med = sorted(float(r["rms3_m"]) for r in rows if r["controller"] == law)[1]
        assert cells[7] == f"{med:.3f}", line
