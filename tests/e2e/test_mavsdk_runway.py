"""MAVSDK-Python 4.x flies the runway takeoff of `ndscd up --scenario
configs/scenarios/airfield.toml`: on the ground and disarmed at boot; `Action.set_takeoff_altitude`
(MIS_TAKEOFF_ALT), `Action.arm`, `Action.takeoff`; the runway takeoff runs its phases and the
vehicle ends in the air (landed state IN_AIR), holding the takeoff altitude in HOLD. Then
(the second test) `Action.land`: AUTO.LAND's own pattern onto the runway, landed state LANDING,
then ON_GROUND, stopped on the runway, disarmed by itself (COM_DISARM_LAND).

The altitude tolerance: after the climb-out the takeoff loiters with its reference exactly at
the takeoff altitude (the leader's altitude command), and the cascade tracks a steady reference
to well under a metre (README: 0.045 m RMS on the helix); NAV_FW_ALT_RAD (10 m) is only the
climb's acceptance (HOLD starts that far below, the rest is climbed in HOLD), so once the
altitude is reached the loiter must do better: 5 m covers the turn onto the circle.
"""

import asyncio
import contextlib

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState

from conftest import AIRFIELD, free_udp_port
from ndsc_tools import geo
from ndsc_tools import mavsdk_client as mc

SPEED = 5.0
TAKEOFF_ALT_M = 60.0  # above home (the runway)
HOLD_TOL_M = 5.0  # module doc
# configs/scenarios/airfield.toml [runway]: threshold at home, heading 090, 1200 m x 30 m.
RUNWAY_LENGTH_M = 1200.0
RUNWAY_HALF_WIDTH_M = 15.0


def wall_for(sim_s: float) -> float:
    return sim_s / SPEED * 6.0 + 20.0


@contextlib.asynccontextmanager
async def airfield_drone(ndscd_factory, log, speed: float):
    """MAVSDK on the API link of `ndscd up` on the airfield at `speed`, the vehicle healthy."""
    port = free_udp_port()
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        daemon = ndscd_factory(
            free_udp_port(), api_remote_port=port, speed=speed, scenario=AIRFIELD
        )
        log["daemon"] = daemon
        system = await sdk.first_autopilot(timeout_s=10.0)
        assert system is not None, "MAVSDK found no autopilot within 10 s"
        d = mc.Drone(sdk, system)
        await mc.wait_healthy(d, timeout_s=15.0)
        yield d


async def runway_takeoff(ndscd_factory, log, then_land=False):
    async with airfield_drone(ndscd_factory, log, SPEED) as d:
        # At boot: on the ground, disarmed.
        ls = await mc.first(d.telemetry.subscribe_landed_state(), lambda x: True, 10.0)
        assert ls == LandedState.ON_GROUND, ls
        armed = await mc.first(d.telemetry.subscribe_armed(), lambda x: True, 10.0)
        assert not armed

        await d.action.set_takeoff_altitude(TAKEOFF_ALT_M)
        assert abs(await d.action.get_takeoff_altitude() - TAKEOFF_ALT_M) < 1e-3
        await d.action.arm()
        await d.action.takeoff()
        await mc.first(d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.TAKEOFF, 10.0)

        # The ground roll and rotation (about 20 s), the climb at FW_T_CLMB_MAX (60 m at 4 m/s
        # is 15 s) and the turn onto the loiter: 120 s of vehicle time is ample.
        await mc.first(
            d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, wall_for(120.0)
        )
        ls = await mc.first(
            d.telemetry.subscribe_landed_state(), lambda x: x == LandedState.IN_AIR, 10.0
        )
        assert ls == LandedState.IN_AIR
        assert await mc.first(d.telemetry.subscribe_armed(), lambda x: True, 5.0)

        # HOLD comes within NAV_FW_ALT_RAD (10 m) below the altitude (PX4's acceptance); the
        # loiter's reference climbs the rest at up to FW_T_CLMB_MAX: reached within 30 s.
        await mc.first(
            d.telemetry.subscribe_position(),
            lambda p: abs(p.relative_altitude_m - TAKEOFF_ALT_M) < 1.0,
            wall_for(30.0),
        )
        # Holding the altitude: 20 s of vehicle time of relative altitudes.
        alts = []

        async def sample():
            async for p in d.telemetry.subscribe_position():
                alts.append(p.relative_altitude_m)

        try:
            await asyncio.wait_for(sample(), 20.0 / SPEED)
        except TimeoutError:
            pass
        assert len(alts) > 10, alts
        worst = max(abs(a - TAKEOFF_ALT_M) for a in alts)
        log["hold"] = (min(alts), max(alts))
        assert worst < HOLD_TOL_M, (TAKEOFF_ALT_M, min(alts), max(alts))
        if then_land:
            await land_on_the_runway(d, log)


async def land_on_the_runway(d, log):
    home = await mc.first(d.telemetry.subscribe_home(), lambda h: True, 10.0)
    states = []

    async def watch():
        async for x in d.telemetry.subscribe_landed_state():
            if not states or states[-1] != x:
                states.append(x)

    watcher = asyncio.ensure_future(watch())
    try:
        await d.action.land()
        await mc.first(d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.LAND, 10.0)
        # The loiter-down to 60 m beside the extended centre line, the 1.1 km final, the
        # roll-out: about 300 s of vehicle time; then COM_DISARM_LAND (2 s).
        await mc.first(
            d.telemetry.subscribe_landed_state(),
            lambda x: x == LandedState.ON_GROUND,
            wall_for(400.0),
        )
        armed = await mc.first(d.telemetry.subscribe_armed(), lambda a: not a, wall_for(10.0))
        assert armed is False, "still armed after landing"
    finally:
        watcher.cancel()
    assert LandedState.LANDING in states, states
    assert states.index(LandedState.LANDING) < states.index(LandedState.ON_GROUND), states
    p = await mc.first(d.telemetry.subscribe_position(), lambda p: True, 10.0)
    n, e = geo.north_east_m(home.latitude_deg, home.longitude_deg, p.latitude_deg, p.longitude_deg)
    log["stop"] = (n, e)
    # Heading 090: along-track is east, the centre line north = 0.
    assert 0.0 <= e <= RUNWAY_LENGTH_M and abs(n) <= RUNWAY_HALF_WIDTH_M, (n, e)
    v = await mc.first(d.telemetry.subscribe_velocity_ned(), lambda v: True, 10.0)
    assert abs(v.north_m_s) + abs(v.east_m_s) < 0.5, v


def fly(flight, ndscd_factory, wall_s: float, **kw) -> dict:
    """Runs `flight(ndscd_factory, log, **kw)` within wall_s; on a failure prints the daemon's
    last lines. Returns the log it filled."""
    log = {}
    try:
        asyncio.run(asyncio.wait_for(flight(ndscd_factory, log, **kw), wall_s))
    except BaseException:
        if "daemon" in log:
            print(log["daemon"].tail(60))
        raise
    return log


@pytest.mark.timeout(240)
def test_mavsdk_runway_takeoff_to_the_takeoff_altitude(ndscd_factory):
    log = fly(runway_takeoff, ndscd_factory, 200.0)
    print(f"holding between {log['hold'][0]:.2f} and {log['hold'][1]:.2f} m")


@pytest.mark.timeout(480)
def test_mavsdk_land_after_the_runway_takeoff_lands_on_the_runway_and_disarms(ndscd_factory):
    log = fly(runway_takeoff, ndscd_factory, 450.0, then_land=True)
    n, e = log["stop"]
    print(f"stopped {e:.0f} m past the threshold, {n:.2f} m off the centre line")


MISSION_SPEED = 10.0  # the mission-and-return test: no hold sampled, so a faster clock


async def mission_then_return(ndscd_factory, log):
    """Arm, take off, fly a mission uploaded with `set_return_to_launch_after_mission(True)`
    (MAVSDK appends a NAV_RETURN_TO_LAUNCH item): at that item the mode becomes Return, as with
    PX4, and the return lands on the runway and disarms."""

    def wall(sim_s: float) -> float:
        return sim_s / MISSION_SPEED * 6.0 + 20.0

    async with airfield_drone(ndscd_factory, log, MISSION_SPEED) as d:
        home = await mc.first(d.telemetry.subscribe_home(), lambda h: True, 10.0)
        await d.action.set_takeoff_altitude(TAKEOFF_ALT_M)
        await d.action.arm()
        await d.action.takeoff()
        await mc.first(
            d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, wall(120.0)
        )
        lat, lon, _alt, course = await mc.fix(d)
        plan = mc.plan_ahead(lat, lon, course, 80.0, legs_m=(600.0, 600.0))
        await d.mission.set_return_to_launch_after_mission(True)
        await d.mission.upload_mission(plan)
        await d.mission.start_mission()
        await mc.first(d.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, 10.0)
        # Two 600 m legs at 45 m/s, then the RTL item: Return.
        await mc.first(
            d.telemetry.subscribe_flight_mode(),
            lambda m: m == FlightMode.RETURN_TO_LAUNCH,
            wall(120.0),
        )
        assert await d.mission.is_mission_finished()
        # Home, AUTO.LAND's pattern onto the runway, the roll-out: as Action.land's, within
        # about 400 s of vehicle time; then COM_DISARM_LAND.
        await mc.first(
            d.telemetry.subscribe_landed_state(), lambda x: x == LandedState.ON_GROUND, wall(500.0)
        )
        armed = await mc.first(d.telemetry.subscribe_armed(), lambda a: not a, wall(10.0))
        assert armed is False, "still armed after landing"
        p = await mc.first(d.telemetry.subscribe_position(), lambda p: True, 10.0)
        n, e = geo.north_east_m(
            home.latitude_deg, home.longitude_deg, p.latitude_deg, p.longitude_deg
        )
        log["stop"] = (n, e)
        assert 0.0 <= e <= RUNWAY_LENGTH_M and abs(n) <= RUNWAY_HALF_WIDTH_M, (n, e)


@pytest.mark.timeout(300)
def test_mavsdk_mission_with_return_after_it_returns_and_lands_on_the_runway(ndscd_factory):
    log = fly(mission_then_return, ndscd_factory, 270.0)
    n, e = log["stop"]
    print(f"stopped {e:.0f} m past the threshold, {n:.2f} m off the centre line")
