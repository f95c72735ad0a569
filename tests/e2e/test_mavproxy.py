"""MAVProxy 1.8 against `ndscd up` on the GCS link, driven through a pseudo-terminal like a user
at its prompt: parameters fetched (MAVFTP refused at once, so the parameter protocol follows
without MAVProxy's ~10 s fallback), a mission uploaded with `wp load` and fetched with
`wp list`, the mode shown, and the PX4 mode-change workaround (`long DO_SET_MODE 1 4 <sub>`).
"""

import os
import pty
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import free_udp_port
from ndsc_tools import wpl
from ndsc_tools.mav import Item, mavlink

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")
SPEED = 10.0
# PX4 SITL's home (the simulator's default, sim/src/shell/telemetry.rs): the mission is only
# uploaded and listed here, not flown.
HOME = (47.397742, 8.545594)


class MavProxy:
    def __init__(self, port: int, workdir: Path):
        self.out = ""
        master, slave = pty.openpty()
        env = dict(os.environ, TERM="dumb", PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(
            [
                str(MAVPROXY),
                f"--master=udpin:127.0.0.1:{port}",
                f"--state-basedir={workdir}",
                "--aircraft=e2e",
            ],
            stdin=slave,
            stdout=slave,
            stderr=slave,
            cwd=str(workdir),
            env=env,
            start_new_session=True,
        )
        os.close(slave)
        self.fd = master

    def pump(self, wall_s: float) -> None:
        end = time.monotonic() + wall_s
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            r, _, _ = select.select([self.fd], [], [], min(left, 0.1))
            if r:
                try:
                    data = os.read(self.fd, 65536)
                except OSError:
                    return
                if not data:
                    return
                self.out += data.decode("utf-8", "replace")

    def expect(self, pattern: str, wall_s: float, start: int = 0):
        """The first match of `pattern` in the output from `start` on (bounded wait)."""
        rx = re.compile(pattern, re.MULTILINE)
        end = time.monotonic() + wall_s
        while True:
            m = rx.search(self.out, start)
            if m:
                return m
            if time.monotonic() >= end or self.proc.poll() is not None:
                return None
            self.pump(0.1)

    def send(self, line: str) -> int:
        """Types a command; returns the output offset before it (for expect(start=...))."""
        self.pump(0.0)
        mark = len(self.out)
        os.write(self.fd, (line + "\n").encode())
        return mark

    def close(self):
        if self.proc.poll() is None:
            try:
                os.write(self.fd, b"exit\n")
                self.proc.wait(timeout=1)
            except (OSError, subprocess.TimeoutExpired):
                pass
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=1)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait(timeout=5)
        os.close(self.fd)


@pytest.fixture
def mavproxy_factory(tmp_path):
    made = []

    def start(port):
        mp = MavProxy(port, tmp_path)
        made.append(mp)
        return mp

    yield start
    for mp in made:
        mp.close()


def write_mission(path: Path, n: int = 3) -> None:
    """n waypoints north of home, 120 m up, as a QGC WPL 110 file (pymavlink.mavwp writes it)."""
    items = [
        Item(
            mavlink.MAV_CMD_NAV_WAYPOINT,
            frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            x=round((HOME[0] + 0.005 * (k + 1)) * 1e7),
            y=round((HOME[1] + 0.004 * k) * 1e7),
            z=120.0,
        )
        for k in range(n)
    ]
    wpl.save(str(path), items)


@pytest.mark.timeout(120)
def test_mavproxy_params_mission_mode(ndscd_factory, mavproxy_factory, tmp_path):
    port = free_udp_port()
    mp = mavproxy_factory(port)
    ndscd_factory(port, speed=SPEED)
    try:
        # The mode on the first heartbeat (pymavlink's PX4 decoding; MAVProxy says it).
        m = mp.expect(r"Mode (\w+)", 20.0)
        assert m is not None, "MAVProxy never showed a mode"
        assert m.group(1) == "OFFBOARD", m.group(0)

        # Parameters: MAVProxy asks MAVFTP first; ndscd NAKs it, so the PARAM protocol
        # download follows at once instead of after MAVProxy's ~10 s MAVFTP timeout.
        m = mp.expect(r"Received (\d+) parameters", 30.0)
        assert m is not None, "MAVProxy did not finish the parameter download"
        n_params = int(m.group(1))
        assert "(ftp)" not in mp.out[m.start() : m.end() + 8]
        assert n_params > 50, n_params
        # MAVProxy prints this after ten 1 s retries of an unanswered MAVFTP open
        # (MAVProxy/modules/mavproxy_ftp.py, idle_task); a NAK ends the attempt at once.
        assert "FTP: request timed out" not in mp.out, "MAVFTP was not refused: MAVProxy timed out"

        mark = mp.send("param show NDSC_*")
        assert mp.expect(r"(?:^|> )NDSC_\w+\s", 10.0, mark) is not None, mp.out[mark:]
        mp.pump(1.0)  # the rest of the listing (MAVProxy prints it in one go)
        shown = re.findall(r"(?:^|> )(NDSC_\w+)\s+[-0-9.e+]+", mp.out[mark:], re.MULTILINE)
        assert len(set(shown)) >= 16, shown  # position and attitude NDSC_ gains
        mark = mp.send("param show MAV_SYS_ID")
        assert mp.expect(r"(?:^|> )MAV_SYS_ID\s+1(\.0+)?\s", 10.0, mark) is not None, mp.out[mark:]

        # Sets through MAVProxy's PX4 path (it encodes integers bytewise for PX4): an INT32 and
        # a REAL32, each read back; MAVProxy prints the STATUSTEXT of a refusal.
        mark = mp.send("param set NDSC_POS_P 11")
        mp.pump(1.0)
        mark = mp.send("param fetch NDSC_POS_P")
        assert mp.expect(r"NDSC_POS_P = 11\b", 10.0, mark) is not None, mp.out[mark:]
        mark = mp.send("param set NAV_ACC_RAD 65")
        mp.pump(1.0)
        mark = mp.send("param fetch NAV_ACC_RAD")
        assert mp.expect(r"NAV_ACC_RAD = 65\.0", 10.0, mark) is not None, mp.out[mark:]
        mark = mp.send("param set NDSC_POS_P 8")
        assert mp.expect(r"refused: must be odd", 10.0, mark) is not None, mp.out[mark:]

        # Mission: upload with MAVProxy's own `wp load`, then `wp list` fetches it back.
        wpfile = tmp_path / "mission.txt"
        write_mission(wpfile)
        mark = mp.send(f"wp load {wpfile}")
        assert mp.expect(r"Sent all 3 waypoints", 15.0, mark) is not None, mp.out[mark:]
        mark = mp.send("wp list")
        assert mp.expect(r"Requesting 3 waypoints", 10.0, mark) is not None, mp.out[mark:]
        assert mp.expect(r"Saved 3 waypoints", 15.0, mark) is not None, mp.out[mark:]
        listed = re.findall(
            r"(?:^|> )16 3 (-?[0-9.]+) (-?[0-9.]+) ([0-9.]+) ", mp.out[mark:], re.MULTILINE
        )
        assert len(listed) == 3, mp.out[mark:]
        for k, (lat, lon, alt) in enumerate(listed):
            assert abs(float(lat) - (HOME[0] + 0.005 * (k + 1))) < 1e-6
            assert abs(float(lon) - (HOME[1] + 0.004 * k)) < 1e-6
            assert abs(float(alt) - 120.0) < 1e-3

        # MAVProxy's fence module says "fence breach" unless SYS_STATUS health has the bit.
        assert "fence breach" not in mp.out, "MAVProxy reports a fence breach"

        # Mode change under PX4: `mode RTL` is broken in MAVProxy itself (its mode table for PX4
        # holds tuples it then sends as a float); the COMMAND_LONG form works.
        mark = mp.send("long DO_SET_MODE 1 4 5")
        assert mp.expect(r"Mode RTL|RTL> ", 15.0, mark) is not None, mp.out[mark:]
    except AssertionError:
        print("---- MAVProxy output (tail) ----\n" + mp.out[-4000:])
        raise
