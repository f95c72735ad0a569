#!/usr/bin/env python3
"""The performance harness behind tools/bench.sh (docs/PERFORMANCE.md). Run it through
tools/bench.sh, which builds the binaries and provides the JSBSim venv; it expects the repo root
as the working directory and the release binaries built. Standard library only (JSBSim runs in
its own process through tools/bench/jsbsim_bench.py).
"""

import argparse
import csv
import glob
import json
import math
import os
import re
import resource
import socket
import subprocess
import sys
import tempfile
import time

NDSCD = "target/release/ndscd"
PINGPONG = "target/release/examples/udp_pingpong"
TIMER = "target/release/examples/timer_jitter"
CLK_TCK = os.sysconf("SC_CLK_TCK")
RESULTS = {}


def say(msg=""):
    print(msg, flush=True)


def criterion_medians():
    out = {}
    for est in sorted(glob.glob("target/criterion/*/new/estimates.json")):
        name = est.split("/")[2]
        with open(est) as f:
            out[name] = json.load(f)["median"]["point_estimate"]  # [ns]
    return out


def machine():
    model = "?"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    mem_kib = 0
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemTotal"):
                mem_kib = int(line.split()[1])
    return {
        "nproc": os.cpu_count(),
        "cpu": model,
        "mem_gib": round(mem_kib / 2**20, 1),
        "kernel": os.uname().release,
        "loadavg": open("/proc/loadavg").read().split()[:3],
    }


def proc_sample(pid):
    """(VmHWM [KiB], utime+stime [s]) of a live process, or None."""
    try:
        with open(f"/proc/{pid}/status") as f:
            hwm = next(int(l.split()[1]) for l in f if l.startswith("VmHWM"))
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        cpu = (int(fields[11]) + int(fields[12])) / CLK_TCK
        return hwm, cpu
    except (OSError, StopIteration, IndexError, ValueError):
        return None


def children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(x) for x in f.read().split()]
    except OSError:
        return []


def free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def quantiles(xs, qs=(0.5, 0.99)):
    xs = sorted(xs)
    if not xs:
        return [float("nan")] * (len(qs) + 1)
    return [xs[min(len(xs) - 1, int(q * len(xs)))] for q in qs] + [xs[-1]]


def stop_line(text):
    m = re.search(r"^stopped \(.*$", text, re.MULTILINE)
    return m.group(0) if m else ""


def physics_step_s():
    """The simulator's default RK4 step [s], as sim/src/simulator.rs declares it."""
    with open("sim/src/simulator.rs") as f:
        m = re.search(r"pub const DEFAULT_STEP_S: f64 = ([0-9.eE+-]+);", f.read())
    return float(m.group(1))


def bench_batch(repeats, write_csv=True):
    """`ndscd batch` on the helix, 300 s, best of `repeats`: wall and CPU time of the process
    (getrusage of the child: the figure a loaded machine disturbs least)."""
    best = None
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as d:
            out = ["--out", f"{d}/b.csv"] if write_csv else ["--no-csv"]
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(
                [NDSCD, "batch", "--plant", "aircraft", "--duration", "300", *out],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            wall = time.perf_counter() - t0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
        if best is None or wall < best[0]:
            best = (wall, cpu)
    wall, cpu = best
    h = physics_step_s()
    return {
        "csv": write_csv,
        "sim_s": 300.0,
        "wall_s": wall,
        "cpu_s": cpu,
        "physics_step_s": h,
        "sim_s_per_wall_s": 300.0 / wall,
        "sim_s_per_cpu_s": 300.0 / cpu if cpu > 0 else math.inf,
        "physics_steps_per_s": 300.0 / h / wall,
    }


def report_batch_vs_jsbsim(b, nocsv, j, ok):
    """Section 2's lines and targets: per simulated second (the figure that counts) and per
    step, ours with and without the CSV, beside JSBSim c172p in the same run."""
    ratio_sim = b["sim_s_per_wall_s"] / j["sim_s_per_wall_s"]
    ratio_cpu = b["sim_s_per_cpu_s"] / j["sim_s_per_cpu_s"]
    ratio_steps = b["physics_steps_per_s"] / j["steps_per_s"]
    ok["batch sim-s/wall-s >= 3x JSBSim c172p"] = ratio_sim >= 3
    # Steps/s is printed beside it but is no target any more: a longer physics step lowers it
    # while the run gets faster (it was ">= 5" at the 1 ms step).
    h_ms = b["physics_step_s"] * 1e3
    say(
        f"   ndscd batch : {b['sim_s_per_wall_s']:8.0f} sim s/wall s, "
        f"{b['sim_s_per_cpu_s']:8.0f} sim s/CPU s, {b['physics_steps_per_s']:10.0f} physics "
        f"steps/s at {h_ms:g} ms ({b['wall_s']:.3f} s wall, {b['cpu_s']:.3f} s CPU)"
    )
    say(
        f"   without CSV : {nocsv['sim_s_per_wall_s']:8.0f} sim s/wall s, "
        f"{nocsv['sim_s_per_cpu_s']:8.0f} sim s/CPU s ({nocsv['wall_s']:.3f} s wall, "
        f"{nocsv['cpu_s']:.3f} s CPU): the CSV's share "
        f"{100.0 * (1.0 - nocsv['cpu_s'] / b['cpu_s']):.0f} % of the CPU"
    )
    say(
        f"   JSBSim c172p: {j['sim_s_per_wall_s']:8.0f} sim s/wall s, "
        f"{j['sim_s_per_cpu_s']:8.0f} sim s/CPU s, {j['steps_per_s']:10.0f} "
        f"steps/s at dt={j['dt_s']:.6f} s (jsbsim {j['jsbsim_version']}, best of 3)"
    )
    say(
        f"   ratio of sim s/wall s: {ratio_sim:.2f} (target >= 3); of sim s/CPU s: "
        f"{ratio_cpu:.2f}; of steps/s: {ratio_steps:.2f} (no target: steps differ in length)"
    )
    return {"sim_s_per_wall_s": ratio_sim, "sim_s_per_cpu_s": ratio_cpu, "steps": ratio_steps}


def bench_jsbsim(python, seconds):
    r = subprocess.run(
        [python, "tools/bench/jsbsim_bench.py", "--seconds", str(seconds)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(r.stdout.strip().splitlines()[-1])


def bench_lockstep(logs, prefix=(), ndscd=None):
    r = subprocess.run(
        [
            *prefix,
            ndscd or NDSCD,
            "up",
            "--speed",
            "0",
            "--duration",
            "300",
            "--no-gcs",
            "--quiet",
            "--log-dir",
            logs,
            "--state-dir",
            f"{logs}/state",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    line = stop_line(r.stdout)
    m = re.search(r"wall=([\d.]+)s \((\d+) ticks/s\)", line)
    return {"ticks_per_s": float(m.group(2)), "wall_s": float(m.group(1)), "stop_line": line}


def bench_pingpong(seconds, up, down, prefix=()):
    r = subprocess.run(
        [*prefix, PINGPONG, "--seconds", str(seconds), "--up", str(up), "--down", str(down)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(r.stdout)


def realtime_config(tmp, trigger="state", rt_priority=0):
    with open("configs/ndscd.toml") as f:
        text = f.read()
    for key, want in (("realtime_trigger", f'"{trigger}"'), ("rt_priority", str(rt_priority))):
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {want}", text)
        if n != 1:
            raise SystemExit(f"configs/ndscd.toml changed shape: no single {key} line")
    text = re.sub(r'(?m)^mode = "lockstep"', 'mode = "realtime"', text)
    text = re.sub(r"(?m)^csv_rate_hz = .*$", "csv_rate_hz = 250.0", text)  # every tick
    text = re.sub(r"(?m)^tlog = true", "tlog = false", text)
    if not re.search(r'(?m)^mode = "realtime"', text) or "csv_rate_hz = 250.0" not in text:
        raise SystemExit("configs/ndscd.toml changed shape: cannot switch it to realtime")
    path = f"{tmp}/realtime-{trigger}-{rt_priority}.toml"
    with open(path, "w") as f:
        f.write(text)
    return path


def realtime_up(ndscd, cfg, seconds, logs, port):
    """argv of a real-time `ndscd up` run with config `cfg` for `seconds`, its ground link
    bound to `port` (the flood's target), logs and state under `logs`."""
    return [
        ndscd,
        "up",
        "--config",
        cfg,
        "--duration",
        str(seconds),
        "--quiet",
        "--log-dir",
        logs,
        "--state-dir",
        f"{logs}/state",
        "--gcs-bind",
        f"127.0.0.1:{port}",
        "--api-bind",
        "127.0.0.1:0",
    ]


def start_flood(port, seconds, *extra):
    """tools/bench/flood.py sending 10 000 datagrams/s to `port` for `seconds`."""
    return subprocess.Popen(
        [
            sys.executable,
            "tools/bench/flood.py",
            "--target",
            f"127.0.0.1:{port}",
            "--rate",
            "10000",
            "--seconds",
            str(seconds),
            *extra,
        ],
        stdout=subprocess.PIPE,
        text=True,
    )


def bench_realtime(tmp, seconds, flood, prefix=(), trigger="state", rt_priority=0):
    cfg = realtime_config(tmp, trigger, rt_priority)
    logs = tempfile.mkdtemp(dir=tmp, prefix="rt")
    port = free_port()
    cmd = [*prefix, *realtime_up(NDSCD, cfg, seconds, logs, port)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    flooder = start_flood(port, seconds + 2) if flood else None
    first = {}
    last = {}
    sim_pid = None
    while p.poll() is None:
        if sim_pid is None:
            kids = children(p.pid)
            sim_pid = kids[0] if kids else None
        for role, pid in (("daemon", p.pid), ("sim", sim_pid)):
            if pid is None:
                continue
            s = proc_sample(pid)
            if s is not None:
                t = time.monotonic()
                first.setdefault(role, (t, s))
                last[role] = (t, s)
        time.sleep(0.2)
    out, err = p.communicate()
    if p.returncode != 0:
        raise SystemExit(f"realtime run failed: {err[-2000:]}")
    fl = None
    if flooder is not None:
        fo, _ = flooder.communicate(timeout=30)
        fl = json.loads(fo.strip().splitlines()[-1])
    gcs = re.search(r"^gcs link: .*?(?= \| api link|$)", out, re.MULTILINE)
    res = {"stop_line": stop_line(out), "flood": fl, "gcs_line": gcs.group(0) if gcs else ""}
    for role in ("daemon", "sim"):
        if role in last:
            (t0, (_, c0)), (t1, (hwm, c1)) = first[role], last[role]
            res[role] = {
                "vmhwm_mib": hwm / 1024.0,
                "cpu_pct": 100.0 * (c1 - c0) / max(t1 - t0, 1e-9),
            }
    period, age = [], []
    with open(glob.glob(f"{logs}/*.csv")[0]) as f:
        rows = csv.DictReader(f)
        for r in rows:
            w, a = float(r["period_ms"]), float(r["state_age_ms"])
            if not math.isnan(w):
                period.append(w)
            age.append(a)
    nominal = 4.0
    jit = [abs(w - nominal) * 1e3 for w in period]  # [us]
    res["ticks"] = len(age)
    res["jitter_us"] = quantiles(jit)
    res["state_age_us"] = quantiles([a * 1e3 for a in age])
    m = re.search(r"tick latency p50=([\d.]+)ms p99=([\d.]+)ms max=([\d.]+)ms", res["stop_line"])
    res["tick_latency_us"] = [float(x) * 1e3 for x in m.groups()] if m else None
    return res


def flood_cpu_run(tmp, flood_s, ndscd, idle_s=5.0, burst_ms=1.0):
    """One run of the daemon's CPU with the ground link idle, then flooded: `ndscd up` in real
    time (the configuration of `bench_realtime`), 1 s to start, `idle_s` without traffic, then
    `tools/bench/flood.py` at 10 000 datagrams/s for `flood_s`; the daemon's utime+stime over
    each window (the flood's window starts 0.5 s after the flooder, as Python takes that long to
    start). Returns the two CPU shares [% of a core] and the daemon's gcs link line."""
    cfg = realtime_config(tmp, "state", 0)
    logs = tempfile.mkdtemp(dir=tmp, prefix="flood")
    port = free_port()
    total = 1.0 + idle_s + 0.5 + flood_s + 1.0
    cmd = realtime_up(ndscd, cfg, total, logs, port)
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t_start = time.monotonic()

        def at(t, what):
            time.sleep(max(0.0, t_start + t - time.monotonic()))
            s = proc_sample(p.pid)
            if s is None:
                raise SystemExit(f"flood run: the daemon is gone before {what}")
            return time.monotonic(), s[1]

        i0 = at(1.0, "the idle window")
        i1 = at(1.0 + idle_s, "the flood")
        flooder = start_flood(port, flood_s + 0.5, "--burst-ms", str(burst_ms))
        f0 = at(1.0 + idle_s + 0.5, "the flood window")
        load1 = os.getloadavg()[0]
        f1 = at(1.0 + idle_s + 0.5 + flood_s, "the end of the flood")
        fo, _ = flooder.communicate(timeout=30)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    if p.returncode != 0:
        raise SystemExit(f"flood run failed: {err[-2000:]}")
    gcs = re.search(r"^gcs link: .*?(?= \| api link|$)", out, re.MULTILINE)
    return {
        "idle_cpu_pct": 100.0 * (i1[1] - i0[1]) / (i1[0] - i0[0]),
        "flood_cpu_pct": 100.0 * (f1[1] - f0[1]) / (f1[0] - f0[0]),
        # The CPU time itself and the window's wall time: on a shared machine the share of a
        # core is of wall time others also used.
        "flood_cpu_s": f1[1] - f0[1],
        "flood_wall_s": f1[0] - f0[0],
        "loadavg_1min": load1,
        "flood": json.loads(fo.strip().splitlines()[-1]),
        "gcs_line": gcs.group(0) if gcs else "",
    }


def spread(xs):
    """median, min, max."""
    xs = sorted(xs)
    n = len(xs)
    med = xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])
    return med, xs[0], xs[-1]


def only_flood(tmp, repeats, flood_s, binaries, burst_ms=1.0):
    """`--only flood`: `repeats` rounds of `flood_cpu_run`, the binaries alternated in each
    round; per binary every run and the median with the spread."""
    say(
        f"flood: daemon CPU, 5 s idle then {flood_s:.0f} s at 10 000 datagrams/s, "
        f"bursts every {burst_ms:g} ms, {repeats} rounds, load average at start {' '.join(machine()['loadavg'])}"
    )
    res = {b: [] for b in binaries}
    for k in range(repeats):
        for b in binaries:
            r = flood_cpu_run(tmp, flood_s, b, burst_ms=burst_ms)
            res[b].append(r)
            say(
                f"   round {k + 1} {b}: idle {r['idle_cpu_pct']:.2f} %, flooded "
                f"{r['flood_cpu_pct']:.2f} % ({r['flood_cpu_s']:.2f} s CPU in "
                f"{r['flood_wall_s']:.1f} s), load {r['loadavg_1min']:.2f}; {r['gcs_line']}"
            )
    for b, rs in res.items():
        fm, flo, fhi = spread([r["flood_cpu_pct"] for r in rs])
        im, ilo, ihi = spread([r["idle_cpu_pct"] for r in rs])
        cm, clo, chi = spread([r["flood_cpu_s"] for r in rs])
        say(
            f"   {b}: flooded median {fm:.2f} % ({flo:.2f} to {fhi:.2f}), CPU {cm:.2f} s "
            f"({clo:.2f} to {chi:.2f}) per {flood_s:.0f} s of flood, idle median "
            f"{im:.2f} % ({ilo:.2f} to {ihi:.2f})"
        )
    return res


def child_cpu_s():
    """utime+stime of the waited-for children so far [s]."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def only_lockstep(tmp, repeats, binaries):
    """`--only lockstep`: `repeats` rounds of the lockstep run and the ping-pong, both on CPU 0
    and where the scheduler puts them, the binaries alternated; the ratio and the CPU time
    (both processes, user + system) per control period and per round trip, with medians."""
    say(
        f"lockstep vs ping-pong, {repeats} rounds, load average at start "
        f"{' '.join(machine()['loadavg'])}"
    )
    placements = [("cpu0", ("taskset", "-c", "0")), ("scheduler", ())]
    res = {(b, pl): [] for b in binaries for pl, _ in placements}
    for k in range(repeats):
        for pl, prefix in placements:
            c0 = child_cpu_s()
            pp = bench_pingpong(3.0, 320, 93, prefix)
            pp_cpu_us = (child_cpu_s() - c0) / (pp["round_trips_per_s"] * 3.0) * 1e6
            for b in binaries:
                c0 = child_cpu_s()
                ls = bench_lockstep(f"{tmp}/lockstep", prefix, b)
                n = ls["ticks_per_s"] * ls["wall_s"]
                ls_cpu_us = (child_cpu_s() - c0) / n * 1e6
                r = ls["ticks_per_s"] / pp["round_trips_per_s"]
                res[(b, pl)].append(
                    {"ratio": r, "period_cpu_us": ls_cpu_us, "rtt_cpu_us": pp_cpu_us}
                )
                say(
                    f"   round {k + 1} {pl:9s} {b}: {ls['ticks_per_s']:.0f} periods/s "
                    f"({ls_cpu_us:.2f} us CPU each), ping-pong {pp['round_trips_per_s']:.0f}/s "
                    f"({pp_cpu_us:.2f} us CPU each), ratio {r:.3f}"
                )
    for (b, pl), rs in res.items():
        m, lo, hi = spread([r["ratio"] for r in rs])
        cm, clo, chi = spread([r["period_cpu_us"] for r in rs])
        pm, plo, phi = spread([r["rtt_cpu_us"] for r in rs])
        say(
            f"   {pl:9s} {b}: ratio median {m:.3f} ({lo:.3f} to {hi:.3f}); CPU per period "
            f"{cm:.2f} us ({clo:.2f} to {chi:.2f}), per round trip {pm:.2f} us ({plo:.2f} to "
            f"{phi:.2f})"
        )
    return res


def bench_sweep(tmp, config="configs/sweeps/bench10.toml"):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [
            NDSCD,
            "sweep",
            "--config",
            config,
            "--out",
            f"{tmp}/sweep-{os.path.basename(config)}",
            "--jobs",
            "2",
        ],
        check=True,
        capture_output=True,
    )
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
    # On a loaded machine the two jobs wait for the CPU; cpu / 2 is the wall time two free
    # cores would take (the runs are independent and CPU-bound).
    return {"wall_s": wall, "cpu_s": cpu, "wall_on_2_free_cores_s": cpu / 2.0}


FLEET_N = 20


def fleet_config(tmp):
    """configs/ndscd.toml as shipped (logs on), in real time: what `up --vehicles N` runs."""
    with open("configs/ndscd.toml") as f:
        text = f.read()
    text, n = re.subn(r'(?m)^mode = "lockstep"', 'mode = "realtime"', text)
    if n != 1:
        raise SystemExit("configs/ndscd.toml changed shape: cannot switch it to realtime")
    path = f"{tmp}/fleet-realtime.toml"
    with open(path, "w") as f:
        f.write(text)
    return path


def fleet_up(tmp, n, extra):
    """argv of `ndscd up --vehicles n` with ephemeral ground links sending to a free port."""
    logs = tempfile.mkdtemp(dir=tmp, prefix="fleet")
    port = free_port()
    return [
        NDSCD,
        "up",
        "--vehicles",
        str(n),
        "--quiet",
        "--log-dir",
        logs,
        "--state-dir",
        f"{logs}/state",
        "--gcs-bind",
        "127.0.0.1:0",
        "--api-bind",
        "127.0.0.1:0",
        "--gcs-remote",
        f"127.0.0.1:{port}",
        "--api-remote",
        f"127.0.0.1:{port}",
        *extra,
    ]


def bench_fleet(tmp, seconds, n=FLEET_N):
    """The cost of a fleet (docs/PERFORMANCE.md, "A fleet"): `n` vehicles in one daemon and one
    simulator process, ground links on. Real time for `seconds`: the CPU of both processes
    together [% of one core]; lockstep at --speed 0 for 60 simulated s: vehicle-seconds flown
    per wall second."""
    cmd = fleet_up(tmp, n, ["--config", fleet_config(tmp), "--duration", str(seconds)])
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first, last = {}, {}
    sim_pid = None
    while p.poll() is None:
        if sim_pid is None:
            kids = children(p.pid)
            sim_pid = kids[0] if kids else None
        for role, pid in (("daemon", p.pid), ("sim", sim_pid)):
            s = proc_sample(pid) if pid is not None else None
            if s is not None:
                first.setdefault(role, (time.monotonic(), s))
                last[role] = (time.monotonic(), s)
        time.sleep(0.2)
    out, err = p.communicate()
    if p.returncode != 0:
        raise SystemExit(f"fleet real-time run failed: {err[-2000:]}")
    rt = {"stop_line": stop_line(out)}
    for role in ("daemon", "sim"):
        if role in last:
            (t0, (_, c0)), (t1, (hwm, c1)) = first[role], last[role]
            rt[role] = {"vmhwm_mib": hwm / 1024.0, "cpu_pct": 100.0 * (c1 - c0) / (t1 - t0)}
    rt["cpu_pct_total"] = sum(rt[r]["cpu_pct"] for r in ("daemon", "sim") if r in rt)
    sim_s = 60.0
    t0 = time.perf_counter()
    r = subprocess.run(
        fleet_up(tmp, n, ["--speed", "0", "--duration", str(sim_s)]),
        check=True,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    ls = {
        "wall_s": wall,
        "vehicle_s_per_wall_s": n * sim_s / wall,
        "stop_line": stop_line(r.stdout),
    }
    return {"vehicles": n, "realtime_s": seconds, "realtime": rt, "lockstep": ls}


def say_fleet(f, ok):
    n, rt, ls = f["vehicles"], f["realtime"], f["lockstep"]
    for role in ("daemon", "sim"):
        if role in rt:
            say(
                f"   real time, {role:6s}: CPU {rt[role]['cpu_pct']:.1f} % of a core, peak RSS "
                f"{rt[role]['vmhwm_mib']:.1f} MiB"
            )
    say(f"   real time, both: CPU {rt['cpu_pct_total']:.1f} % of a core (target <= 25 %)")
    say(
        f"   lockstep --speed 0, 60 s: {ls['vehicle_s_per_wall_s']:.0f} vehicle-seconds per "
        f"wall second ({ls['wall_s']:.2f} s wall for {n} vehicles)"
    )
    ok[f"fleet of {n}, real time, daemon + sim CPU <= 25 %"] = rt["cpu_pct_total"] <= 25.0


def bench_sweep100(tmp, ok):
    """Section 6b: a hundred 300 s helix runs (configs/sweeps/bench100.toml) on 2 cores."""
    say("\n6b. sweep of a hundred 300 s helix runs (configs/sweeps/bench100.toml, --jobs 2)")
    sw = bench_sweep(tmp, "configs/sweeps/bench100.toml")
    ok["sweep of a hundred <= 10 s"] = sw["wall_s"] <= 10.0
    say(
        f"   wall {sw['wall_s']:.2f} s (target <= 10 s); CPU {sw['cpu_s']:.2f} s, i.e. "
        f"{sw['wall_on_2_free_cores_s']:.2f} s on 2 free cores"
    )
    return sw


def fmt3(xs):
    return " / ".join("nan" if math.isnan(x) else f"{x:.0f}" for x in xs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--jsbsim-python", help="python of the JSBSim venv (the full run)")
    ap.add_argument("--realtime-s", type=float, default=60.0)
    ap.add_argument("--json", default=None, help="also write all results here")
    ap.add_argument(
        "--only",
        choices=("flood", "lockstep"),
        help="only the ground-link flood's CPU, or only lockstep vs ping-pong, repeated",
    )
    ap.add_argument("--repeats", type=int, default=3, help="rounds of --only")
    ap.add_argument("--flood-s", type=float, default=15.0, help="flood window of --only flood [s]")
    ap.add_argument("--burst-ms", type=float, default=1.0, help="the flood's burst period [ms]")
    ap.add_argument(
        "--ndscd",
        action="append",
        help="ndscd binaries for --only, alternated in each round (default target/release/ndscd)",
    )
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="ndscd-bench-")
    if args.only:
        binaries = args.ndscd or [NDSCD]
        if args.only == "flood":
            res = only_flood(tmp, args.repeats, args.flood_s, binaries, args.burst_ms)
        else:
            res = {
                f"{b} {pl}": v for (b, pl), v in only_lockstep(tmp, args.repeats, binaries).items()
            }
        if args.json:
            with open(args.json, "w") as f:
                json.dump(res, f, indent=1)
        return
    if not args.jsbsim_python:
        ap.error("--jsbsim-python is needed for the full run")
    ok = {}

    m = machine()
    say(
        f"machine: {m['nproc']} x {m['cpu']}, {m['mem_gib']} GiB, Linux {m['kernel']}, "
        f"load average at start {' '.join(m['loadavg'])}"
    )

    say("\n1. criterion medians (--quick)")
    med = criterion_medians()
    for name, ns in med.items():
        say(f"   {name:45s} {ns:10.1f} ns")

    say(
        "\n2. batch: aircraft helix 300 s (250 Hz control, CSV 50 Hz), best of 3, vs JSBSim "
        "c172p flying alone"
    )
    b = bench_batch(3)
    b_nocsv = bench_batch(3, write_csv=False)
    j = bench_jsbsim(args.jsbsim_python, 300.0)
    batch_ratios = report_batch_vs_jsbsim(b, b_nocsv, j, ok)

    say("\n3. lockstep over UDP (ndscd up --speed 0 --duration 300 --no-gcs) vs bare ping-pong")
    # Placement matters on a VM: a wake-up on the other (halted) vCPU costs tens of us, so the
    # two processes are measured both where the scheduler puts them and both on CPU 0.
    placements = [("scheduler's placement", ())]
    if (
        subprocess.run(["taskset", "-c", "0", "true"], capture_output=True, check=False).returncode
        == 0
    ):
        placements.append(("both on CPU 0 (taskset -c 0)", ("taskset", "-c", "0")))
    lockstep = {}
    for label, prefix in placements:
        ls = bench_lockstep(f"{tmp}/lockstep", prefix)
        pp = bench_pingpong(3.0, 320, 93, prefix)
        r3 = ls["ticks_per_s"] / pp["round_trips_per_s"]
        lockstep[label] = {"lockstep": ls, "pingpong": pp, "ratio": r3}
        ok[f"lockstep/ping-pong >= 0.5, {label}"] = r3 >= 0.5
        say(f"   {label}:")
        say(
            f"   lockstep : {ls['ticks_per_s']:8.0f} control periods/s ({ls['wall_s']:.2f} s "
            f"wall for 75000)"
        )
        say(
            f"   ping-pong: {pp['round_trips_per_s']:8.0f} round trips/s ({pp['up_bytes']} B / "
            f"{pp['down_bytes']} B, rtt p50 {pp['rtt_p50_us']:.1f} us p99 "
            f"{pp['rtt_p99_us']:.1f} us)"
        )
        say(f"   ratio: {r3:.2f} (target >= 0.5)")

    say("\n4. the machine's limit: a bare 250 Hz timer loop, 5 s each (examples/timer_jitter.rs)")
    timers = []
    for prefix in ((), ("chrt", "-f", "10")):
        if (
            prefix
            and subprocess.run([*prefix, "true"], capture_output=True, check=False).returncode != 0
        ):
            continue
        r = subprocess.run(
            [*prefix, TIMER, "--seconds", "5", "--rate", "250"],
            check=True,
            capture_output=True,
            text=True,
        )
        for line in r.stdout.strip().splitlines():
            t = json.loads(line)
            t["sched"] = "SCHED_FIFO" if prefix else "default"
            timers.append(t)
            say(
                f"   {t['timer']:22s} ({t['sched']:10s}) |period - 4 ms| p50/p99/max: "
                f"{t['jitter_p50_us']:.0f} / {t['jitter_p99_us']:.0f} / {t['jitter_max_us']:.0f} us"
            )

    rt = {}
    # (label, flooded, trigger, rt_priority): the default configuration (the targets), the
    # timer trigger for comparison, and SCHED_FIFO where this user may set it.
    runs = [
        ("idle", False, "state", 0),
        ("flooded", True, "state", 0),
        ("idle, timer trigger", False, "timer", 0),
    ]
    fifo = (
        subprocess.run(["chrt", "-f", "10", "true"], capture_output=True, check=False).returncode
        == 0
    )
    if fifo:
        runs += [
            ("idle, SCHED_FIFO", False, "state", 10),
            ("flooded, SCHED_FIFO", True, "state", 10),
        ]
    for key, flood, trigger, prio in runs:
        say(
            f"\n4/5. real time 250 Hz, {args.realtime_s:.0f} s, {key} "
            f'(realtime_trigger = "{trigger}", rt_priority = {prio})'
        )
        r = bench_realtime(tmp, args.realtime_s, flood, (), trigger, prio)
        rt[key] = r
        say(
            f"   ticks {r['ticks']}; jitter |period - 4 ms| p50/p99/max: "
            f"{fmt3(r['jitter_us'])} us (target p99 <= 100)"
        )
        say(
            f"   state age (datagram in -> command out) p50/p99/max: "
            f"{fmt3(r['state_age_us'])} us (target p99 <= 200)"
        )
        if r["tick_latency_us"]:
            say(
                f"   tick latency (tick start -> command out) p50/p99/max: "
                f"{fmt3(r['tick_latency_us'])} us"
            )
        st = re.search(r"stale=(\d+) fallback=(\d+)", r["stop_line"])
        if st:
            say(f"   stale ticks {st.group(1)}, fallback ticks {st.group(2)}")
        for role in ("daemon", "sim"):
            if role in r:
                say(
                    f"   {role:6s}: peak RSS {r[role]['vmhwm_mib']:.1f} MiB, CPU "
                    f"{r[role]['cpu_pct']:.1f} % of a core"
                )
        if r["flood"]:
            fl = r["flood"]
            say(
                f"   flood: {fl['sent']} datagrams at {fl['rate_per_s']:.0f}/s "
                f"({fl['valid']} valid, {fl['invalid']} invalid), {fl['replies']} datagrams back"
            )
            say(f"   daemon's {r['gcs_line']}")
        if trigger != "state":
            continue
        ok[f"jitter p99 <= 100 us ({key})"] = r["jitter_us"][1] <= 100
        ok[f"state age p99 <= 200 us ({key})"] = r["state_age_us"][1] <= 200
        if prio == 0:
            for role in ("daemon", "sim"):
                if role in r:
                    ok[f"{role} RSS <= 20 MiB ({key})"] = r[role]["vmhwm_mib"] <= 20
                    ok[f"{role} CPU <= 5 % ({key})"] = r[role]["cpu_pct"] <= 5

    say("\n6. sweep of ten 300 s helix runs (configs/sweeps/bench10.toml, --jobs 2)")
    sw = bench_sweep(tmp)
    ok["sweep of ten <= 2 s"] = sw["wall_s"] <= 2.0
    say(
        f"   wall {sw['wall_s']:.2f} s (target <= 2 s); CPU {sw['cpu_s']:.2f} s, i.e. "
        f"{sw['wall_on_2_free_cores_s']:.2f} s on 2 free cores"
    )

    sw100 = bench_sweep100(tmp, ok)

    say(f"\n7. a fleet: ndscd up --vehicles {FLEET_N}, ground links on")
    fleet = bench_fleet(tmp, args.realtime_s)
    say_fleet(fleet, ok)

    with open("/proc/loadavg") as f:
        load = " ".join(f.read().split()[:3])
    say(f"\nload average at end {load}")
    say("targets:")
    for k, v in ok.items():
        say(f"   {'met   ' if v else 'MISSED'} {k}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "machine": m,
                    "criterion_ns": med,
                    "batch": b,
                    "batch_no_csv": b_nocsv,
                    "batch_vs_jsbsim": batch_ratios,
                    "jsbsim": j,
                    "lockstep": lockstep,
                    "timers": timers,
                    "realtime": rt,
                    "sweep": sw,
                    "fleet": fleet,
                    "sweep100": sw100,
                    "targets": ok,
                },
                f,
                indent=1,
            )


if __name__ == "__main__":
    main()
