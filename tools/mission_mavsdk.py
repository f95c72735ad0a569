#!/usr/bin/env python3
"""Fly a small mission with MAVSDK-Python 4.x (the native binding, `mavsdk.asyncio`), then RTL.

    .venv/bin/python tools/mission_mavsdk.py                         # ndscd up, API link
    .venv/bin/python tools/mission_mavsdk.py --url udpin://0.0.0.0:14540 --legs 800 700 700

Connects where ndscd's API link sends (udpin://0.0.0.0:14540, PX4 SITL's offboard port),
waits for "global position ok" and "home position ok", uploads waypoints ahead of the aircraft
(the first with a speed, which MAVSDK turns into DO_CHANGE_SPEED), arms, starts the mission,
prints its progress to the end, then returns to launch and waits for the RETURN_TO_LAUNCH mode.

MAVSDK 4.x notes (read from the installed package): the asyncio API is `mavsdk.asyncio`
(Mavsdk, Configuration, ComponentType) with plugins under `mavsdk.asyncio.plugins.<name>`
(TelemetryAsync, ActionAsync, MissionAsync, ParamAsync), each built from the System;
`udp://` URLs are deprecated in favour of `udpin://` / `udpout://`; `TelemetryAsync.home()`
returns the battery in 4.1.0, so use `subscribe_home()`.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
from collections.abc import AsyncIterator, Callable, Iterable

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

EARTH_R_M = 6371008.8  # mean Earth radius (IUGG)


class Drone:
    """The plugins of one connected system."""

    def __init__(self, sdk: Mavsdk, system):
        self.sdk = sdk
        self.system = system
        self.telemetry = TelemetryAsync(system)
        self.action = ActionAsync(system)
        self.mission = MissionAsync(system)
        self.param = ParamAsync(system)
        self.offboard = OffboardAsync(system)


async def connect(sdk: Mavsdk, url: str, timeout_s: float = 10.0) -> Drone:
    await sdk.add_any_connection(url)
    system = await sdk.first_autopilot(timeout_s=timeout_s)
    if system is None:
        raise TimeoutError(f"no autopilot heartbeat on {url} within {timeout_s} s")
    return Drone(sdk, system)


async def first(gen: AsyncIterator, pred: Callable, timeout_s: float):
    """The first item of an async subscription for which pred(item) holds (bounded wait)."""

    async def scan():
        async for x in gen:
            if pred(x):
                return x

    try:
        return await asyncio.wait_for(scan(), timeout_s)
    finally:
        await gen.aclose()


async def wait_healthy(drone: Drone, timeout_s: float = 15.0):
    return await first(
        drone.telemetry.subscribe_health(),
        lambda h: h.is_global_position_ok and h.is_home_position_ok,
        timeout_s,
    )


async def fix(drone: Drone, timeout_s: float = 5.0) -> tuple[float, float, float, float]:
    """(lat_deg, lon_deg, rel_alt_m, course_rad) of the aircraft now."""
    pos = await first(drone.telemetry.subscribe_position(), lambda p: True, timeout_s)
    vel = await first(drone.telemetry.subscribe_velocity_ned(), lambda v: True, timeout_s)
    course = math.atan2(vel.east_m_s, vel.north_m_s)
    return pos.latitude_deg, pos.longitude_deg, pos.relative_altitude_m, course


def offset(lat_deg: float, lon_deg: float, north_m: float, east_m: float):
    dlat = math.degrees(north_m / EARTH_R_M)
    dlon = math.degrees(east_m / (EARTH_R_M * math.cos(math.radians(lat_deg))))
    return lat_deg + dlat, lon_deg + dlon


def plan_ahead(
    lat: float,
    lon: float,
    course_rad: float,
    rel_alt_m: float,
    legs_m: Iterable[float] = (800.0, 700.0, 700.0),
    turn_rad: float = math.radians(40.0),
    speed_mps: float | None = 45.0,
) -> MissionPlan:
    """Waypoints ahead of the aircraft, each leg turned `turn_rad` to the right of the last;
    the first item carries `speed_mps` (MAVSDK adds a DO_CHANGE_SPEED for it)."""
    items: list[MissionItem] = []
    course = course_rad
    for k, leg in enumerate(legs_m):
        if k > 0:
            course += turn_rad
        lat, lon = offset(lat, lon, leg * math.cos(course), leg * math.sin(course))
        items.append(
            MissionItem(
                latitude_deg=lat,
                longitude_deg=lon,
                relative_altitude_m=rel_alt_m,
                speed_m_s=speed_mps if (k == 0 and speed_mps is not None) else float("nan"),
                is_fly_through=True,
                camera_action=MissionItem.CameraAction.NONE,
                vehicle_action=MissionItem.VehicleAction.NONE,
            )
        )
    return MissionPlan(items)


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
