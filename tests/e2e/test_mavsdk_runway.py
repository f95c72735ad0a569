"""MAVSDK-Python 4.x flies the runway takeoff of `ndscd up --scenario
configs/scenarios/airfield.toml`: on the ground and disarmed at boot; `Action.set_takeoff_altitude`
(MIS_TAKEOFF_ALT), `Action.arm`, `Action.takeoff`; the runway takeoff runs its phases and the
vehicle ends in the air (landed state IN_AIR), holding the takeoff altitude in HOLD.

The altitude tolerance: after the climb-out the takeoff loiters with its reference exactly at
the takeoff altitude (the leader's altitude command), and the cascade tracks a steady reference
to well under a metre (README: 0.045 m RMS on the helix); NAV_FW_ALT_RAD (10 m) is only the
climb's acceptance (HOLD starts that far below, the rest is climbed in HOLD), so once the
altitude is reached the loiter must do better: 5 m covers the turn onto the circle.
"""

import asyncio

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState

from conftest import AIRFIELD, free_udp_port
from ndsc_tools import mavsdk_client as mc

SPEED = 5.0
TAKEOFF_ALT_M = 60.0  # above home (the runway)
HOLD_TOL_M = 5.0  # module doc


def wall_for(sim_s: float) -> float:
    return sim_s / SPEED * 6.0 + 20.0


async def runway_takeoff(ndscd_factory, log):
    port = free_udp_port()
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        daemon = ndscd_factory(
            free_udp_port(), api_remote_port=port, speed=SPEED, scenario=AIRFIELD
        )
        log["daemon"] = daemon
        system = await sdk.first_autopilot(timeout_s=10.0)
        assert system is not None, "MAVSDK found no autopilot within 10 s"
        d = mc.Drone(sdk, system)
        await mc.wait_healthy(d, timeout_s=15.0)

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


@pytest.mark.timeout(240)
def test_mavsdk_runway_takeoff_to_the_takeoff_altitude(ndscd_factory):
    log = {}
    try:
        asyncio.run(asyncio.wait_for(runway_takeoff(ndscd_factory, log), 200.0))
    except BaseException:
        if "daemon" in log:
            print(log["daemon"].tail(60))
        raise
    print(f"holding between {log['hold'][0]:.2f} and {log['hold'][1]:.2f} m")
