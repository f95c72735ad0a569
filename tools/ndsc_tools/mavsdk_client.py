"""MAVSDK-Python 4.x helpers (the native binding, `mavsdk.asyncio`): the plugins of one system,
bounded waits on subscriptions, and a mission plan ahead of the aircraft.

MAVSDK 4.x notes (read from the installed package): the asyncio API is `mavsdk.asyncio`
(Mavsdk, Configuration, ComponentType) with plugins under `mavsdk.asyncio.plugins.<name>`
(TelemetryAsync, ActionAsync, MissionAsync, ParamAsync), each built from the System;
`udp://` URLs are deprecated in favour of `udpin://` / `udpout://`; `TelemetryAsync.home()`
returns the battery in 4.1.0, so use `subscribe_home()`.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator, Callable, Iterable

from mavsdk.asyncio import Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from .geo import offset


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
