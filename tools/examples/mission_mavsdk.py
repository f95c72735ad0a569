#!/usr/bin/env python3
"""Fly a small mission with MAVSDK-Python 4.x (the native binding, `mavsdk.asyncio`), then RTL.

    .venv/bin/python tools/examples/mission_mavsdk.py              # ndscd up, API link
    .venv/bin/python tools/examples/mission_mavsdk.py --url udpin://0.0.0.0:14540 --legs 800 700

Connects where ndscd's API link sends (udpin://0.0.0.0:14540, PX4 SITL's offboard port),
waits for "global position ok" and "home position ok", uploads waypoints ahead of the aircraft
(the first with a speed, which MAVSDK turns into DO_CHANGE_SPEED), arms, starts the mission,
prints its progress to the end, then returns to launch and waits for the RETURN_TO_LAUNCH mode.

The MAVSDK helpers (connect, health, the plan ahead) are in ndsc_tools.mavsdk_client, which
also notes what changed in MAVSDK 4.x.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import FlightMode

from ndsc_tools.mavsdk_client import connect, first, fix, plan_ahead, wait_healthy


async def run(args) -> int:
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        print(f"waiting for a vehicle on {args.url} ...")
        drone = await connect(sdk, args.url, args.timeout)
        await wait_healthy(drone, args.timeout)
        print("global position and home ok; mode", (await drone.telemetry.flight_mode()).name)
        lat, lon, _alt, course = await fix(drone)
        plan = plan_ahead(
            lat, lon, course, args.alt, args.legs, math.radians(args.turn), args.speed
        )
        await drone.mission.set_return_to_launch_after_mission(False)
        await drone.mission.upload_mission(plan)
        print(f"uploaded {len(plan.mission_items)} waypoints")
        await drone.action.arm()
        await drone.mission.start_mission()
        total = len(plan.mission_items)

        async def progress():
            async for p in drone.mission.subscribe_mission_progress():
                print(f"mission progress {p.current}/{p.total}")
                if p.total == total and p.current == p.total:
                    return

        await asyncio.wait_for(progress(), args.mission_timeout)
        print("mission finished:", await drone.mission.is_mission_finished())
        await drone.action.return_to_launch()
        mode = await first(
            drone.telemetry.subscribe_flight_mode(),
            lambda m: m == FlightMode.RETURN_TO_LAUNCH,
            args.timeout,
        )
        print("mode", mode.name)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--url",
        default="udpin://0.0.0.0:14540",
        help="MAVSDK connection URL (default: %(default)s, ndscd's API link)",
    )
    ap.add_argument("--alt", type=float, default=120.0, help="altitude above home [m]")
    ap.add_argument(
        "--legs", type=float, nargs="+", default=[800.0, 700.0, 700.0], help="leg lengths [m]"
    )
    ap.add_argument("--turn", type=float, default=40.0, help="turn between legs [deg]")
    ap.add_argument("--speed", type=float, default=45.0, help="mission airspeed [m/s]")
    ap.add_argument("--timeout", type=float, default=20.0, help="connect/health timeout [s]")
    ap.add_argument(
        "--mission-timeout",
        type=float,
        default=600.0,
        help="wall seconds allowed for the mission (at --speed 1 it takes ~60 s)",
    )
    args = ap.parse_args(argv)
    return asyncio.run(run(args))


if __name__ == "__main__":
    sys.exit(main())
