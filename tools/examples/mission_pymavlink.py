#!/usr/bin/env python3
"""Missions with pymavlink: upload, download, fly (arm, AUTO.MISSION, every item reached), RTL.

    .venv/bin/python tools/examples/mission_pymavlink.py fly            # waypoints ahead, watch
    .venv/bin/python tools/examples/mission_pymavlink.py fly --rtl      # ... and return home
    .venv/bin/python tools/examples/mission_pymavlink.py upload --file m.txt    # QGC WPL 110
    .venv/bin/python tools/examples/mission_pymavlink.py download       # what the vehicle holds
    .venv/bin/python tools/examples/mission_pymavlink.py download --file m.txt  # ... saved
    .venv/bin/python tools/examples/mission_pymavlink.py rtl            # AUTO.RTL, watch

Listens on udpin:0.0.0.0:14550 (where ndscd and PX4 SITL send GCS telemetry) unless --url says
otherwise, and talks to the first autopilot it hears unless --sysid says which (a fleet,
`ndscd up --vehicles N`, has systems 1..N there; vehicle i's API link is 14540 + i - 1).
QGC WPL 110 files are read and written by pymavlink.mavwp (ndsc_tools.wpl), in QGroundControl's
layout: the home position on the first line (seq 0), skipped on reading as `ndscd --mission`
skips it; `download --file` writes the vehicle's home there.
Without --file the mission is generated ahead of the aircraft: legs of --legs metres,
each turned --turn degrees right of the last, at --alt metres above home, with a DO_CHANGE_SPEED
to --speed after the first waypoint.

Modes are PX4's: MAV_CMD_DO_SET_MODE with param2 = main mode (4 AUTO, 6 OFFBOARD) and param3 =
sub mode (3 LOITER, 4 MISSION, 5 RTL); pymavlink's `set_mode("MISSION")` sends exactly that.
Watching is bounded in the vehicle's time (time_boot_ms), so it behaves the same at any
`ndscd up --speed`.
"""

from __future__ import annotations

import argparse
import math
import sys

from ndsc_tools import geo, mav, wpl
from ndsc_tools.mav import Item, mavlink


def mission_result_name(code) -> str:
    for n in dir(mavlink):
        if n.startswith("MAV_MISSION_") and getattr(mavlink, n) == code and "TYPE" not in n:
            return n
    return str(code)


def describe(k: int, it: Item) -> str:
    name = (
        mavlink.enums["MAV_CMD"][it.command].name
        if it.command in mavlink.enums["MAV_CMD"]
        else str(it.command)
    )
    return (
        f"{k:3d} {name:28s} frame {it.frame} lat {it.x / 1e7:.7f} lon {it.y / 1e7:.7f} "
        f"alt {it.z:.1f} p1..4 {', '.join(f'{p:g}' for p in it.params)}"
    )


def generated(v: mav.Vehicle, args):
    gp = v.wait_type("GLOBAL_POSITION_INT", 5.0)
    if gp is None:
        raise SystemExit("no GLOBAL_POSITION_INT from the vehicle")
    course = math.atan2(gp.vy, gp.vx)
    return mav.mission_ahead(
        gp.lat / 1e7, gp.lon / 1e7, course, args.alt, args.legs, math.radians(args.turn), args.speed
    )


def upload(v, items) -> bool:
    res = v.upload_mission(items)
    if res.ack != mavlink.MAV_MISSION_ACCEPTED:
        print(f"upload refused: {mission_result_name(res.ack)}")
        for _, text in v.statustexts[-3:]:
            print(f"vehicle: {text}")
        return False
    print(f"uploaded {len(items)} items")
    return True


def watch_mission(v, items, budget_s: float) -> bool:
    """Prints MISSION_ITEM_REACHED until every navigation item was reached (or budget_s of
    vehicle time passed)."""
    navs = [k for k, it in enumerate(items) if it.is_nav]
    reached = []

    def on(m):
        if m.get_type() == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
            print(f"t={v.sim_time_s():7.1f} s  reached item {m.seq}")
        if m.get_type() == "STATUSTEXT":
            print(f"vehicle: {mav.statustext(m)}")
        return set(navs) <= set(reached)

    ok = v.wait(on, wall_s=budget_s * 10 + 60, sim_s=budget_s) is not None
    print("mission complete" if ok else f"reached {reached} of {navs} within {budget_s} s")
    return ok


def rtl(v, budget_s: float) -> bool:
    home = v.home()
    if home is None:
        print("no HOME_POSITION")
        return False
    hlat, hlon = home.latitude / 1e7, home.longitude / 1e7
    v.m.set_mode("RTL")  # DO_SET_MODE(base flags, 4, 5)
    if v.wait_mode("RTL", 3.0) is None:
        print(f"mode did not change to RTL (still {v.mode()})")
        return False
    loiter = v.read_param("NAV_LOITER_RAD")
    radius = loiter[0] if loiter else 500.0
    last = [None]

    def on(m):
        if m.get_type() != "GLOBAL_POSITION_INT":
            return False
        d = geo.distance_m(m.lat / 1e7, m.lon / 1e7, hlat, hlon)
        t = m.time_boot_ms / 1000.0
        if last[0] is None or t - last[0] >= 5.0:
            print(f"t={t:7.1f} s  {d:6.0f} m from home, {m.relative_alt / 1000:5.0f} m up")
            last[0] = t
        return d <= radius + 150.0

    ok = v.wait(on, wall_s=budget_s * 10 + 60, sim_s=budget_s) is not None
    print("over home, loitering" if ok else "not home yet")
    return ok


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--url", default="udpin:0.0.0.0:14550", help="pymavlink connection (default: %(default)s)"
    )
    ap.add_argument("--timeout", type=float, default=10.0, help="heartbeat wait [s]")
    ap.add_argument(
        "--sysid",
        type=int,
        help="the vehicle's system id (default: the first autopilot heard; one of a fleet, "
        "ndscd up --vehicles N, on the GCS link: 1..N)",
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("upload", "fly"):
        p = sub.add_parser(name)
        p.add_argument("--file", help="QGC WPL 110 mission file (default: generated)")
        p.add_argument("--alt", type=float, default=120.0, help="altitude above home [m]")
        p.add_argument("--legs", type=float, nargs="+", default=[800.0, 700.0, 700.0])
        p.add_argument("--turn", type=float, default=40.0, help="turn between legs [deg]")
        p.add_argument("--speed", type=float, default=45.0, help="DO_CHANGE_SPEED airspeed")
        if name == "fly":
            p.add_argument(
                "--budget",
                type=float,
                default=600.0,
                help="vehicle seconds allowed for the mission",
            )
            p.add_argument("--rtl", action="store_true", help="return home afterwards")
    p = sub.add_parser("download")
    p.add_argument("--file", help="also write the mission to this QGC WPL 110 file")
    p = sub.add_parser("rtl")
    p.add_argument("--budget", type=float, default=300.0, help="vehicle seconds allowed")
    args = ap.parse_args(argv)

    v = mav.connect(args.url, args.sysid, args.timeout)
    if v is None:
        who = "an autopilot" if args.sysid is None else f"system {args.sysid}"
        print(f"no heartbeat from {who} on {args.url} within {args.timeout} s", file=sys.stderr)
        return 1
    print(f"vehicle in {v.mode()}, {'armed' if v.armed() else 'disarmed'}")

    if args.cmd == "download":
        items = v.download_mission()
        if items is None:
            print("download timed out", file=sys.stderr)
            return 1
        print(f"{len(items)} items")
        for k, it in enumerate(items):
            print(describe(k, it))
        if args.file:
            # QGroundControl's layout: the vehicle's home on the first line (seq 0).
            h = v.home()
            home = None if h is None else (h.latitude / 1e7, h.longitude / 1e7, h.altitude / 1e3)
            wpl.save(args.file, items, home)
            print(f"saved to {args.file}")
        return 0

    if args.cmd == "rtl":
        return 0 if rtl(v, args.budget) else 1

    items = wpl.load(args.file) if args.file else generated(v, args)
    for k, it in enumerate(items):
        print(describe(k, it))
    if not upload(v, items):
        return 2
    if args.cmd == "upload":
        return 0

    ack = v.arm()
    if ack is None or ack.result != mavlink.MAV_RESULT_ACCEPTED:
        print(f"arming refused: {ack}")
        for _, text in v.statustexts[-3:]:
            print(f"vehicle: {text}")
        return 3
    n_texts = len(v.statustexts)
    v.m.set_mode("MISSION")  # DO_SET_MODE(base flags, 4, 4)
    if v.wait_mode("MISSION", 3.0) is None:
        print(f"mode did not change to MISSION (still {v.mode()})")
        for _, text in v.statustexts[n_texts:]:
            print(f"vehicle: {text}")
        return 3
    print("AUTO.MISSION")
    if not watch_mission(v, items, args.budget):
        return 4
    if args.rtl and not rtl(v, 300.0):
        return 5
    return 0


if __name__ == "__main__":
    sys.exit(main())
