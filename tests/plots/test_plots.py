"""The plot scripts tools/plots/plot_figures.py and tools/plots/plot_montecarlo.py produce their
figures from a tiny sweep.

Run with the venv's pytest from the repository root (tools/test.sh):
    .venv/bin/python -m pytest -q tests/plots
Uses NDSCD_BIN (default target/release/ndscd); the sweeps are short (a few seconds).
"""

import os
import subprocess
import sys

import pytest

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
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 5000, path
    assert len(data) < 300 * 1024, f"{path} is {len(data)} bytes"


@pytest.fixture(scope="module")
def binary():
    if not os.access(BIN, os.X_OK):
        pytest.fail(f"{BIN} missing: build with cargo build --release (or set NDSCD_BIN)")
    return BIN


def test_figures_1_to_6_for_both_plants(tmp_path, binary):
    common = 'controllers = ["ndsc", "dsc", "bsc"]\nswitching = ["sat", "sign"]\nduration_s = 20.0\nsteady_from_s = 15.0\nlog_rate_hz = 10.0\n'
    nom = sweep(tmp_path, "tiny_nominal", 'plant = "nominal"\ntau_s = [0.05, 0.5]\n' + common)
    air = sweep(tmp_path, "tiny_aircraft", 'plant = "aircraft"\ntau_s = [0.2, 0.5]\n' + common)
    figs = tmp_path / "figs"
    subprocess.run(
        [
            sys.executable,
            os.path.join(ROOT, "tools", "plots", "plot_figures.py"),
            "--sweep",
            str(nom),
            "--sweep",
            str(air),
            "--out",
            str(figs),
        ],
        check=True,
        timeout=300,
        capture_output=True,
    )
    for plant in ("nominal", "aircraft"):
        for f in (
            "fig1_{}_3d",
            "fig2_{}_position",
            "fig3_{}_errors",
            "fig4_{}_un",
            "fig5_{}_tau_pos",
            "fig6_{}_tau_vel",
        ):
            assert_png(figs / (f.format(plant) + ".png"))


def test_montecarlo_figure_and_table(tmp_path, binary):
    mc = sweep(
        tmp_path,
        "tiny_mc",
        'plant = "aircraft"\ncontrollers = ["ndsc", "bsc"]\nturbulence = ["light"]\n'
        "duration_s = 15.0\nsteady_from_s = 10.0\nlog_rate_hz = 0.0\n"
        "[monte_carlo]\nsamples = 3\nmass = 0.2\ninertia = 0.2\naero = 0.2\nwind_max_mps = 10.0\n",
    )
    figs = tmp_path / "figs"
    r = subprocess.run(
        [
            sys.executable,
            os.path.join(ROOT, "tools", "plots", "plot_montecarlo.py"),
            "--sweep",
            str(mc),
            "--out",
            str(figs),
        ],
        check=True,
        timeout=120,
        capture_output=True,
        text=True,
    )
    assert_png(figs / "fig7_montecarlo_rms.png")
    lines = [line for line in r.stdout.splitlines() if line.startswith("| light")]
    assert [line.split("|")[2].strip() for line in lines] == ["NDSC", "BSC"], r.stdout
    assert all(line.split("|")[3].strip() == "3" for line in lines), r.stdout
