"""MAVSDK-Python 4.x (native binding, mavsdk.asyncio) against `ndscd up` on its API link.

One daemon, one MAVSDK instance, the whole flow a MAVSDK user writes: connect, health,
telemetry, parameters, mission upload/download, start and progress to the end, flight modes,
return to launch, hold. MAVSDK's own timeouts are wall-clock, so the waits here are wall-clock
bounds derived from the simulated durations at SPEED.
"""

import asyncio
import math

import pytest
from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk, Vehicle
from mavsdk.asyncio.plugins.mission import MissionError
from mavsdk.asyncio.plugins.offboard import PositionNedYaw
from mavsdk.asyncio.plugins.param import ParamError
from mavsdk.asyncio.plugins.telemetry import FlightMode

from conftest import free_udp_port
from ndsc_tools import geo
from ndsc_tools import mavsdk_client as mc

SPEED = 10.0


def wall_for(sim_s: float) -> float:
    # MAVSDK has no simulated clock to wait on: wall bounds, generous for a loaded machine.
    return sim_s / SPEED * 6.0 + 20.0


async def take(gen, n: int, timeout_s: float):
    out = []

    async def scan():
        async for x in gen:
            out.append(x)
            if len(out) >= n:
                return

    try:
        await asyncio.wait_for(scan(), timeout_s)
    finally:
        await gen.aclose()
    return out


async def flow(ndscd_factory, log):
    port = free_udp_port()
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        # The 4.x URL form; udp:// is deprecated in 4.x.
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        daemon = ndscd_factory(free_udp_port(), api_remote_port=port, speed=SPEED)
        log["daemon"] = daemon
        system = await sdk.first_autopilot(timeout_s=10.0)
        assert system is not None, "MAVSDK found no autopilot within 10 s"
        d = mc.Drone(sdk, system)

        # Identity as MAVSDK reads it.
        assert await system.get_system_id() == 1
        assert await system.autopilot_type() == Autopilot.PX4
        assert await system.vehicle_type() == Vehicle.FIXED_WING

        # Health: global position needs SYS_STATUS's GPS bit (present, enabled, healthy); home
        # needs HOME_POSITION.
        try:
            await mc.wait_healthy(d, timeout_s=15.0)
        except asyncio.TimeoutError:
            h = await d.telemetry.health()
            pytest.fail(f"health not ok within 15 s: {vars(h)}")

        h = await d.telemetry.health()
        assert h.is_armable, vars(h)  # SYS_STATUS PREARM_CHECK health
        # Home: the simulator's (PX4 SITL's default home, sim/src/shell/telemetry.rs).
        home = await mc.first(d.telemetry.subscribe_home(), lambda x: True, 10.0)
        assert abs(home.latitude_deg - 47.397742) < 1e-6, vars(home)
        assert abs(home.longitude_deg - 8.545594) < 1e-6, vars(home)

        # Telemetry flows: positions and attitudes, finite and changing.
        pos = await take(d.telemetry.subscribe_position(), 5, 10.0)
        assert len(pos) == 5
        for p in pos:
            assert math.isfinite(p.latitude_deg) and math.isfinite(p.longitude_deg), vars(p)
            assert 20.0 < p.relative_altitude_m < 1000.0, vars(p)
        assert (pos[0].latitude_deg, pos[0].longitude_deg) != (
            pos[-1].latitude_deg,
            pos[-1].longitude_deg,
        ), "position not changing while flying"
        att = await take(d.telemetry.subscribe_attitude_euler(), 5, 10.0)
        assert all(math.isfinite(a.roll_deg) and math.isfinite(a.yaw_deg) for a in att)
        ts = [a.timestamp_us for a in att]
        assert ts == sorted(ts) and ts[0] < ts[-1], ts

        mode = await mc.first(d.telemetry.subscribe_flight_mode(), lambda m: True, 5.0)
        assert mode == FlightMode.OFFBOARD, mode

        # Parameters: bytewise integers, floats, set and read back, a refusal not reported as
        # success.
        assert await d.param.get_param_int("MAV_SYS_ID") == 1
        assert await d.param.get_param_int("SYS_AUTOSTART") > 0
        acc = await d.param.get_param_float("NAV_ACC_RAD")
        assert math.isfinite(acc) and acc > 0
        await d.param.set_param_float("NAV_ACC_RAD", 60.0)
        assert await d.param.get_param_float("NAV_ACC_RAD") == 60.0
        with pytest.raises(ParamError):
            await d.param.set_param_int("NDSC_POS_P", 8)  # must be odd: refused
        assert (await d.param.get_param_int("NDSC_POS_P")) % 2 == 1
        allp = await d.param.get_all_params()
        names = [p.name for p in allp.int_params] + [p.name for p in allp.float_params]
        assert len(names) == len(set(names)) and len(names) > 50, len(names)
        assert "NDSC_POS_K" in names and "SYS_AUTOSTART" in names
        sysid = [p.value for p in allp.int_params if p.name == "MAV_SYS_ID"]
        assert sysid == [1], sysid  # bytewise decoding, as for PX4

        # Mission: upload (MAVSDK needs MISSION_REQUEST_INT), download and compare.
        lat, lon, _, course = await mc.fix(d)
        plan = mc.plan_ahead(lat, lon, course, 120.0)
        total = len(plan.mission_items)
        await d.mission.set_return_to_launch_after_mission(False)
        await d.mission.upload_mission(plan)
        got = await d.mission.download_mission()
        assert len(got.mission_items) == total
        for a, b in zip(plan.mission_items, got.mission_items, strict=True):
            assert abs(a.latitude_deg - b.latitude_deg) < 1e-6
            assert abs(a.longitude_deg - b.longitude_deg) < 1e-6
            assert abs(a.relative_altitude_m - b.relative_altitude_m) < 0.01

        await d.action.arm()
        await d.mission.start_mission()
        mode = await mc.first(
            d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, 5.0
        )
        assert mode == FlightMode.MISSION

        seen = []

        async def progress():
            async for p in d.mission.subscribe_mission_progress():
                seen.append((p.current, p.total))
                if p.total == total and p.current == total:
                    return

        try:
            await asyncio.wait_for(progress(), wall_for(240.0))
        except asyncio.TimeoutError:
            pytest.fail(f"mission progress never reached {total}/{total}: {seen[-5:]}")
        currents = [c for (c, _) in seen]
        assert currents == sorted(currents), seen
        finished = False
        for _ in range(50):  # bounded: MISSION_CURRENT's mission_state COMPLETE
            finished = await d.mission.is_mission_finished()
            if finished:
                break
            await asyncio.sleep(0.1)
        assert finished, "is_mission_finished() stayed False at progress total/total"

        # Offboard: a position setpoint in the local frame (origin = home), 2.5 km from here;
        # MAVSDK streams SET_POSITION_TARGET_LOCAL_NED and switches to OFFBOARD.
        loiter_r = await d.param.get_param_float("NAV_LOITER_RAD")
        p = await mc.first(d.telemetry.subscribe_position(), lambda x: True, 5.0)
        here_n, here_e = geo.north_east_m(
            home.latitude_deg, home.longitude_deg, p.latitude_deg, p.longitude_deg
        )
        tn = here_n + 2500.0 * math.cos(course + 2.0)
        te = here_e + 2500.0 * math.sin(course + 2.0)
        tlat, tlon = geo.offset(home.latitude_deg, home.longitude_deg, tn, te)
        # MAVSDK streams on the wall clock (20 Hz), the vehicle judges COM_OF_LOSS_T on its own
        # clock, here SPEED times faster: the loss time is widened for the run.
        await d.param.set_param_float("COM_OF_LOSS_T", 60.0)
        await d.offboard.set_position_ned(PositionNedYaw(tn, te, -150.0, 0.0))
        await d.offboard.start()
        mode = await mc.first(
            d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5.0
        )
        assert mode == FlightMode.OFFBOARD

        def near(x):
            return geo.distance_m(x.latitude_deg, x.longitude_deg, tlat, tlon) <= loiter_r + 150.0

        try:
            await mc.first(d.telemetry.subscribe_position(), near, wall_for(200.0))
        except asyncio.TimeoutError:
            p = await mc.first(d.telemetry.subscribe_position(), lambda x: True, 5.0)
            pytest.fail(
                "offboard setpoint not reached: "
                f"{geo.distance_m(p.latitude_deg, p.longitude_deg, tlat, tlon):.0f} m away"
            )
        assert await d.telemetry.flight_mode() == FlightMode.OFFBOARD
        await d.offboard.stop()  # MAVSDK switches to HOLD

        # Return to launch (MAVSDK sends DO_SET_MODE AUTO.RTL), then hold (AUTO.LOITER).
        await d.action.return_to_launch()
        mode = await mc.first(
            d.telemetry.subscribe_flight_mode(),
            lambda m: m == FlightMode.RETURN_TO_LAUNCH,
            5.0,
        )
        assert mode == FlightMode.RETURN_TO_LAUNCH
        await d.action.hold()
        mode = await mc.first(
            d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 5.0
        )
        assert mode == FlightMode.HOLD

        # An unsupported item is refused at upload, not accepted and skipped.
        bad = mc.plan_ahead(lat, lon, course, 120.0)
        bad.mission_items[1].vehicle_action = bad.mission_items[1].VehicleAction.LAND
        with pytest.raises(MissionError):
            await d.mission.upload_mission(bad)


@pytest.mark.timeout(240)
def test_mavsdk_flow(ndscd_factory):
    log = {}
    asyncio.run(flow(ndscd_factory, log))
