"""Fixtures of the end-to-end suite: a real `ndscd up` on loopback, driven by real clients.

`ndscd_factory(...)` starts `$NDSCD_BIN up --speed N --scenario configs/scenarios/helix.toml
--gcs-bind 127.0.0.1:0 --gcs-remote 127.0.0.1:<port the test bound> --api-remote ...
--state-dir <tmp>`, waits (bounded) for its address line `ndscd gcs <addr> api <addr>`, and
always terminates and reaps the process when the test ends, passed or not. The daemon's stdout
and stderr go to files in the test's tmp dir; their tails are printed when a test fails.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ndsc_tools import mav

REPO = Path(__file__).resolve().parents[2]

SCENARIO = REPO / "configs" / "scenarios" / "helix.toml"
# The ground start: at rest on the runway, disarmed (configs/scenarios/airfield.toml).
AIRFIELD = REPO / "configs" / "scenarios" / "airfield.toml"
ADDR_LINE = re.compile(r"ndscd gcs (\S+) api (\S+)")
START_WALL_S = 30.0  # bounded wait for the address line (the daemon starts in well under 1 s)
STOP_WALL_S = 5.0  # SIGTERM, then SIGKILL after this
# Simulated seconds flown: longer than any test needs (the longest flies about 600 s; the
# scenario's own 300 s would be too short), short enough to end a daemon that outlived its test.
DURATION_S = 2000.0


def _load_prctl():
    """libc's prctl, loaded in the test process (not in the forked child), or None."""
    try:
        return ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _load_prctl() if sys.platform.startswith("linux") else None


def _die_with_parent():
    """In the child before exec: SIGTERM when the test process dies (Linux prctl
    PR_SET_PDEATHSIG), so a killed pytest cannot leave a daemon behind. Only this one libc call
    runs between fork and exec (no import, nothing that could wait on a lock another thread of
    the test process held at the fork)."""
    _PRCTL(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1


def ndscd_bin() -> Path:
    env = os.environ.get("NDSCD_BIN")
    return Path(env) if env else REPO / "target" / "release" / "ndscd"


def free_udp_port() -> int:
    """An ephemeral loopback UDP port, released for a client that binds it itself (MAVSDK,
    MAVProxy cannot report the port they bound)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _parse_addr(a: str):
    host, port = a.rsplit(":", 1)
    return host, int(port)


class Daemon:
    def __init__(self, proc: subprocess.Popen, out_path: Path, err_path: Path, argv: list[str]):
        self.proc = proc
        self.out_path = out_path
        self.err_path = err_path
        self.argv = argv
        self.gcs = None  # (host, port) the daemon's GCS link bound
        self.api = None
        self.apis = []  # a fleet's API links, vehicle by vehicle (`api` is the first)
        self._lines: list[str] = []
        self._found = threading.Event()
        self._threads = []

    def _pump(self, stream, path: Path):
        with open(path, "w", encoding="utf-8", errors="replace") as f:
            for line in iter(stream.readline, ""):
                f.write(line)
                f.flush()
                if self.gcs is None:
                    m = ADDR_LINE.search(line)
                    if m:
                        self.gcs = _parse_addr(m.group(1))
                        self.apis = [_parse_addr(a) for a in m.group(2).split(",")]
                        self.api = self.apis[0]
                        self._found.set()
        stream.close()

    def start_pumps(self):
        for stream, path in ((self.proc.stdout, self.out_path), (self.proc.stderr, self.err_path)):
            t = threading.Thread(target=self._pump, args=(stream, path), daemon=True)
            t.start()
            self._threads.append(t)

    def wait_ready(self, wall_s: float = START_WALL_S):
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            if self._found.wait(0.1):
                return
            if self.proc.poll() is not None:
                break
        self.stop()
        raise RuntimeError(
            f"ndscd printed no 'ndscd gcs ... api ...' line within {wall_s} s "
            f"(exit {self.proc.poll()}):\n{self.tail()}"
        )

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> int | None:
        """SIGTERM, bounded wait, SIGKILL; always reaps."""
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGTERM)
                self.proc.wait(timeout=STOP_WALL_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=STOP_WALL_S)
        for t in self._threads:
            t.join(timeout=2.0)
        return self.proc.returncode

    def tail(self, n: int = 30) -> str:
        parts = []
        for p in (self.out_path, self.err_path):
            try:
                lines = p.read_text(errors="replace").splitlines()[-n:]
            except OSError:
                lines = []
            parts.append(f"--- {p.name} (last {n} lines)\n" + "\n".join(lines))
        return "\n".join(parts)


@pytest.fixture
def ndscd_factory(tmp_path, request):
    """Returns start(gcs_remote_port, api_remote_port=None, speed=20, state_dir=None, extra=(),
    scenario=SCENARIO) -> Daemon. Every daemon started is stopped and reaped at teardown."""
    started: list[Daemon] = []
    counter = [0]

    def start(
        gcs_remote_port: int,
        api_remote_port: int | None = None,
        speed: float = 20.0,
        state_dir: Path | None = None,
        extra=(),
        scenario: Path = SCENARIO,
    ) -> Daemon:
        binary = ndscd_bin()
        if not binary.exists():
            pytest.fail(f"{binary} does not exist: cargo build --release (or set NDSCD_BIN)")
        counter[0] += 1
        n = counter[0]
        run_dir = tmp_path / f"ndscd{n}"
        run_dir.mkdir()
        state = state_dir if state_dir is not None else run_dir / "state"
        state.mkdir(parents=True, exist_ok=True)
        if api_remote_port is None:
            api_remote_port = free_udp_port()
        argv = [
            str(binary),
            "up",
            "--speed",
            str(speed),
            "--scenario",
            str(scenario),
            "--duration",
            str(DURATION_S),
            "--gcs-bind",
            "127.0.0.1:0",
            "--gcs-remote",
            f"127.0.0.1:{gcs_remote_port}",
            "--api-remote",
            f"127.0.0.1:{api_remote_port}",
            "--state-dir",
            str(state),
            "--log-dir",
            str(run_dir / "logs"),
            "--quiet",
        ]
        argv += ["--api-bind", "127.0.0.1:0"]
        argv += list(extra)
        proc = subprocess.Popen(
            argv,
            cwd=str(REPO),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            bufsize=1,
            # Only the one libc call of _die_with_parent runs between fork and exec.
            preexec_fn=_die_with_parent if _PRCTL is not None else None,  # noqa: PLW1509
        )
        d = Daemon(proc, run_dir / "stdout.txt", run_dir / "stderr.txt", argv)
        started.append(d)
        d.start_pumps()
        d.wait_ready()
        return d

    yield start

    failed = getattr(request.node, "rep_call", None)
    for d in started:
        rc = d.stop()
        if failed is not None and failed.failed:
            print(f"\nndscd {' '.join(d.argv[1:])}\nexit {rc}\n{d.tail()}")


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)


@pytest.fixture
def vehicle_factory():
    """Returns connect(url) -> ndsc_tools.mav.Vehicle; closes every connection at teardown."""
    made = []

    def connect(url: str = "udpin:127.0.0.1:0"):
        v = mav.Vehicle(url)
        made.append(v)
        return v

    yield connect
    for v in made:
        with contextlib.suppress(OSError):
            v.m.close()


# The --speed of the `on_ground` fixture (the runway tests' wall-time budgets use it).
ON_GROUND_SPEED = 10.0


def _connected(ndscd_factory, vehicle_factory, **daemon_args):
    """A pymavlink Vehicle on a freshly started daemon (`daemon_args` to the factory),
    heartbeat received; the daemon is `v.daemon`."""
    v = vehicle_factory("udpin:127.0.0.1:0")
    d = ndscd_factory(v.local_port(), **daemon_args)
    hb = v.wait_heartbeat(wall_s=10.0)
    assert hb is not None, "no heartbeat from system 1 component 1 within 10 s\n" + d.tail()
    v.daemon = d
    return v


@pytest.fixture
def flying(ndscd_factory, vehicle_factory):
    """A pymavlink Vehicle on a freshly started daemon at --speed 20, heartbeat received."""
    return _connected(ndscd_factory, vehicle_factory, speed=20.0)


@pytest.fixture
def on_ground(ndscd_factory, vehicle_factory):
    """A pymavlink Vehicle on the airfield scenario (at rest on the runway, disarmed) at
    --speed ON_GROUND_SPEED, heartbeat received."""
    return _connected(ndscd_factory, vehicle_factory, speed=ON_GROUND_SPEED, scenario=AIRFIELD)
