#!/usr/bin/env python3
"""Parameters over MAVLink with pymavlink: list, get, set (PX4's bytewise encoding).

    .venv/bin/python tools/examples/params_pymavlink.py list             # every parameter
    .venv/bin/python tools/examples/params_pymavlink.py list --match 'NDSC_*'
    .venv/bin/python tools/examples/params_pymavlink.py get NAV_ACC_RAD
    .venv/bin/python tools/examples/params_pymavlink.py set NDSC_POS_K 1.5
    .venv/bin/python tools/examples/params_pymavlink.py save params.txt  # name<TAB>value lines

Listens where ndscd (and PX4 SITL) send ground-station telemetry, udpin:0.0.0.0:14550, unless
--url says otherwise, and talks to the first autopilot it hears unless --sysid says which (a
fleet, `ndscd up --vehicles N`, has systems 1..N there). Don't run it at the same time as
QGroundControl on the same port: only one program can listen there (use the API link, --url
udpin:0.0.0.0:14540, instead; vehicle i of a fleet has 14540 + i - 1).

A set is answered with the parameter's value: the new one, or the old one if the vehicle
refused it; ndscd then also sends a STATUSTEXT saying why, which is printed. Values the
vehicle keeps survive a restart (ndscd writes them to its state directory).
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
import time

from ndsc_tools import mav
from ndsc_tools.mav import mavlink

TYPE_NAMES = {
    mavlink.MAV_PARAM_TYPE_REAL32: "REAL32",
    mavlink.MAV_PARAM_TYPE_INT32: "INT32",
    mavlink.MAV_PARAM_TYPE_UINT32: "UINT32",
    mavlink.MAV_PARAM_TYPE_INT16: "INT16",
    mavlink.MAV_PARAM_TYPE_UINT16: "UINT16",
    mavlink.MAV_PARAM_TYPE_INT8: "INT8",
    mavlink.MAV_PARAM_TYPE_UINT8: "UINT8",
}


def fmt(value, ptype) -> str:
    return f"{value:g}" if ptype == mavlink.MAV_PARAM_TYPE_REAL32 else str(int(value))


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
    p = sub.add_parser("list", help="download every parameter")
    p.add_argument("--match", default="*", help="shell pattern on the name")
    p = sub.add_parser("get", help="read one parameter")
    p.add_argument("name")
    p = sub.add_parser("set", help="write one parameter (its type is read first)")
    p.add_argument("name")
    p.add_argument("value", type=float)
    p = sub.add_parser("save", help="download every parameter into a file")
    p.add_argument("file")
    args = ap.parse_args(argv)

    v = mav.connect(args.url, args.sysid, args.timeout)
    if v is None:
        who = "an autopilot" if args.sysid is None else f"system {args.sysid}"
        print(f"no heartbeat from {who} on {args.url} within {args.timeout} s", file=sys.stderr)
        return 1

    if args.cmd in ("list", "save"):
        t0 = time.monotonic()
        dl = v.download_params()
        if not dl.complete():
            print(f"incomplete: {len(dl.by_index)} of {dl.count}", file=sys.stderr)
            return 1
        rows = sorted(dl.values().items())
        if args.cmd == "save":
            with open(args.file, "w") as f:
                f.writelines(f"{name}\t{fmt(value, ptype)}\n" for name, (value, ptype) in rows)
            print(f"saved {len(rows)} parameters to {args.file}")
            return 0
        for name, (value, ptype) in rows:
            if fnmatch.fnmatchcase(name, args.match):
                print(f"{name:16s} {fmt(value, ptype):>12s}  {TYPE_NAMES.get(ptype, ptype)}")
        print(f"({dl.count} parameters in {time.monotonic() - t0:.1f} s)")
        return 0

    if args.cmd == "get":
        got = v.read_param(args.name)
        if got is None:
            print(f"{args.name}: no answer (unknown name?)", file=sys.stderr)
            return 1
        print(f"{args.name} = {fmt(*got)}")
        return 0

    # set: the type comes from the vehicle, the value is sent bytewise.
    cur = v.read_param(args.name)
    if cur is None:
        print(f"{args.name}: no answer (unknown name?)", file=sys.stderr)
        return 1
    n_texts = len(v.statustexts)
    echo = v.set_param(args.name, args.value, cur[1])
    v.wait(lambda m: len(v.statustexts) > n_texts, wall_s=0.5)
    for _, text in v.statustexts[n_texts:]:
        print(f"vehicle: {text}")
    if echo is None:
        print(f"{args.name}: no echo", file=sys.stderr)
        return 1
    want = mav.f32(args.value) if cur[1] == mavlink.MAV_PARAM_TYPE_REAL32 else int(args.value)
    if echo[0] != want:
        print(f"{args.name} refused: still {fmt(*echo)}", file=sys.stderr)
        return 2
    print(f"{args.name} = {fmt(*echo)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
