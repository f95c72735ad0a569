"""The example scripts of tools/examples run as a user runs them, as programs against `ndscd up`:
params_pymavlink.py reads and sets a parameter (and reports a refused one), mission_pymavlink.py
flies a mission, downloads it, saves it to a QGC WPL file and uploads that, on one vehicle and on one vehicle of a fleet (`--sysid`), and
mission_mavsdk.py flies its mission over the API link and returns home.
"""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO, free_udp_port

EXAMPLES = REPO / "tools" / "examples"
SPEED = 20.0


def _run(script: str, *args: str, wall_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        check=False,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=wall_s,
    )


def _ok(p: subprocess.CompletedProcess) -> str:
    assert p.returncode == 0, f"rc {p.returncode}\nstdout:\n{p.stdout}\nstderr:\n{p.stderr}"
    return p.stdout


def test_pymavlink_examples_read_set_fly_and_download(ndscd_factory, tmp_path):
    port = free_udp_port()
    d = ndscd_factory(port, speed=SPEED)
    url = ("--url", f"udpin:127.0.0.1:{port}")
    out = _ok(_run("params_pymavlink.py", *url, "get", "NAV_LOITER_RAD"))
    assert "NAV_LOITER_RAD = 900" in out, out
    out = _ok(_run("params_pymavlink.py", *url, "set", "NAV_LOITER_RAD", "1000"))
    assert "NAV_LOITER_RAD = 1000" in out, out
    # Below the flyable radius: refused, the old value kept, the vehicle's reason printed.
    p = _run("params_pymavlink.py", *url, "set", "NAV_LOITER_RAD", "10")
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "refused: still 1000" in p.stderr and "vehicle: " in p.stdout, (p.stdout, p.stderr)
    out = _ok(_run("mission_pymavlink.py", *url, "fly", "--budget", "400", wall_s=90.0))
    assert "AUTO.MISSION" in out and "mission complete" in out, out
    out = _ok(_run("mission_pymavlink.py", *url, "download"))
    assert "4 items" in out, out
    # Saved in QGroundControl's layout (the vehicle's home on the first line, seq 0) and sent
    # back whole: the home line is not uploaded as an item.
    saved = tmp_path / "m.waypoints"
    _ok(_run("mission_pymavlink.py", *url, "download", "--file", str(saved)))
    first = saved.read_text().splitlines()[1].split("\t")
    assert first[0] == "0" and abs(float(first[8]) - 47.397742) < 1e-6, first
    out = _ok(_run("mission_pymavlink.py", *url, "upload", "--file", str(saved)))
    assert "uploaded 4 items" in out, out
    assert d.alive(), d.tail()


def test_pymavlink_examples_pick_one_vehicle_of_a_fleet(ndscd_factory):
    port = free_udp_port()
    d = ndscd_factory(port, speed=SPEED, extra=("--vehicles", "2"))
    url = ("--url", f"udpin:127.0.0.1:{port}")
    _ok(_run("params_pymavlink.py", *url, "--sysid", "2", "set", "NAV_LOITER_RAD", "1100"))
    out = _ok(_run("params_pymavlink.py", *url, "--sysid", "1", "get", "NAV_LOITER_RAD"))
    assert "NAV_LOITER_RAD = 900" in out, out
    out = _ok(_run("params_pymavlink.py", *url, "--sysid", "2", "get", "NAV_LOITER_RAD"))
    assert "NAV_LOITER_RAD = 1100" in out, out
    p = _run("params_pymavlink.py", *url, "--sysid", "3", "--timeout", "2", "get", "NAV_ACC_RAD")
    assert p.returncode == 1 and "no heartbeat from system 3" in p.stderr, (p.stdout, p.stderr)
    assert d.alive(), d.tail()


def test_mavsdk_example_flies_its_mission_over_the_api_link(ndscd_factory):
    api = free_udp_port()
    d = ndscd_factory(free_udp_port(), api_remote_port=api, speed=SPEED)
    out = _ok(
        _run(
            "mission_mavsdk.py",
            "--url",
            f"udpin://127.0.0.1:{api}",
            "--mission-timeout",
            "60",
            wall_s=100.0,
        )
    )
    assert "mission finished: True" in out and "RETURN_TO_LAUNCH" in out, out
    assert d.alive(), d.tail()
