"""The landing over pymavlink, end to end: `ndscd up --scenario configs/scenarios/airfield.toml`
(lockstep, vehicle time) boots at rest on the runway; the test builds a plan shaped as
QGroundControl shapes every PX4 fixed-wing plan from the vehicle's own home and heading
(HOME_POSITION, ATTITUDE): NAV_TAKEOFF 1500 m ahead at 60 m, two circuit waypoints at 150 m,
DO_LAND_START, NAV_LOITER_TO_ALT (radius 300 m, down to 60 m, heading required) beside the
extended centre line, NAV_LAND 300 m past the threshold (a 1200 m final). Uploaded, armed,
AUTO.MISSION; judged on what the vehicle reports (GLOBAL_POSITION_INT, EXTENDED_SYS_STATE,
HEARTBEAT, MISSION_CURRENT): the ground rolls on the centre line, a soft touchdown near the land
point, stopped on the runway, disarmed by itself, the mission COMPLETE.
"""

import math
import time

import pytest
from pymavlink import mavutil

from conftest import ON_GROUND_SPEED
from ndsc_tools import geo, mav
from ndsc_tools.mav import Item

mavlink = mavutil.mavlink

SPEED = ON_GROUND_SPEED
RUNWAY_LENGTH_M = 1200.0  # configs/scenarios/airfield.toml [runway]
RUNWAY_HALF_WIDTH_M = 15.0
LAND_PAST_THRESHOLD_M = 300.0
FINAL_M = 1200.0
LOITER_RADIUS_M = 300.0
# The whole flight is about 420 s of vehicle time (takeoff 30 s, circuit, one or two laps of
# the loiter-down, a 32 s final, 15 s of roll-out).
FLIGHT_SIM_S = 700.0


def wall_for(sim_s: float) -> float:
    return sim_s / SPEED * 6.0 + 10.0


def landing_plan(home_lat, home_lon, heading_rad):
    """The plan, from home (the runway's threshold: the airfield's origin) along `heading`."""
    f = (math.cos(heading_rad), math.sin(heading_rad))
    left = (f[1], -f[0])  # (north, east) of the left-hand side

    def at(ahead_m, left_m):
        n = ahead_m * f[0] + left_m * left[0]
        e = ahead_m * f[1] + left_m * left[1]
        return geo.offset(home_lat, home_lon, n, e)

    def item(command, ll, alt, params=(0.0, 0.0, 0.0, 0.0)):
        lat, lon = ll
        return Item(command, params=params, x=round(lat * 1e7), y=round(lon * 1e7), z=alt)

    land_ahead = LAND_PAST_THRESHOLD_M
    return [
        item(mavlink.MAV_CMD_NAV_TAKEOFF, at(1500.0, 0.0), 60.0),
        item(mavlink.MAV_CMD_NAV_WAYPOINT, at(3000.0, 1000.0), 150.0),
        item(mavlink.MAV_CMD_NAV_WAYPOINT, at(-1500.0, 1000.0), 150.0),
        Item(mavlink.MAV_CMD_DO_LAND_START, frame=mavlink.MAV_FRAME_MISSION),
        # Heading required, counter-clockwise (the circle left of the final), exit at the
        # tangent: QGC's FixedWingLandingComplexItem.
        item(
            mavlink.MAV_CMD_NAV_LOITER_TO_ALT,
            at(land_ahead - FINAL_M, LOITER_RADIUS_M),
            60.0,
            (1.0, -LOITER_RADIUS_M, 0.0, 1.0),
        ),
        item(mavlink.MAV_CMD_NAV_LAND, at(land_ahead, 0.0), 0.0),
    ]


@pytest.mark.timeout(300)
def test_a_qgc_shaped_plan_takes_off_lands_on_the_runway_and_disarms(on_ground):
    v = on_ground
    home = v.home()
    assert home is not None, "no HOME_POSITION"
    home_lat, home_lon = home.latitude / 1e7, home.longitude / 1e7
    att = v.wait_type("ATTITUDE", wall_for(1.0))
    assert att is not None
    heading = att.yaw
    plan = landing_plan(home_lat, home_lon, heading)
    up = v.upload_mission(plan)
    assert up.ack == mavlink.MAV_MISSION_ACCEPTED, up
    ack = v.arm()
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    ack = v.set_mode_px4(4, 4)  # AUTO.MISSION
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack

    f = (math.cos(heading), math.sin(heading))

    def along_cross(msg):
        n, e = geo.north_east_m(home_lat, home_lon, msg.lat / 1e7, msg.lon / 1e7)
        return n * f[0] + e * f[1], -n * f[1] + e * f[0]

    track = []  # (sim s, along, cross, rel alt, vz down [m/s], landed_state)
    landed_state = None
    complete = False
    disarmed_at = None
    end = time.monotonic() + wall_for(FLIGHT_SIM_S)
    t0 = v.wait_sim_time()
    while time.monotonic() < end and v.sim_time_s() - t0 < FLIGHT_SIM_S:
        m = v.recv(0.2)
        if m is None:
            continue
        t = m.get_type()
        if t == "EXTENDED_SYS_STATE":
            landed_state = m.landed_state
        elif t == "GLOBAL_POSITION_INT":
            a, c = along_cross(m)
            track.append(
                (v.sim_time_s(), a, c, m.relative_alt / 1000.0, m.vz / 100.0, landed_state)
            )
        elif t == "MISSION_CURRENT" and m.mission_state == mavlink.MISSION_STATE_COMPLETE:
            complete = True
        elif (
            t == "HEARTBEAT"
            and m.get_srcComponent() == mav.VEHICLE_COMPID
            and disarmed_at is None
            and len(track) > 10
            and not v.armed()
        ):
            disarmed_at = v.sim_time_s()
        if complete and disarmed_at is not None:
            break
    assert track, "no GLOBAL_POSITION_INT\n" + v.daemon.tail()
    rest_h = track[0][3]
    airborne = [i for i, s in enumerate(track) if s[3] > rest_h + 3.0]
    assert airborne, "never took off\n" + v.daemon.tail()
    first_air, last_air = airborne[0], airborne[-1]
    # The takeoff's ground roll: on the wheels up to the lift-off.
    roll = [s for s in track[:first_air] if s[3] < rest_h + 0.3 and s[1] > 10.0]
    assert roll, "no ground roll seen"
    worst_roll = max(abs(s[2]) for s in roll)
    assert worst_roll <= 3.0, f"takeoff roll {worst_roll:.2f} m off the centre line"
    # The touchdown: the first sample after the flight back at the resting height.
    td = next((i for i in range(last_air, len(track)) if track[i][3] <= rest_h + 0.15), None)
    assert td is not None, "never touched down\n" + v.daemon.tail()
    sink = max(s[4] for s in track[last_air : td + 1] if s[3] <= rest_h + 1.0)
    assert sink <= 1.0, f"sink {sink:.2f} m/s in the last metre"
    _, a_td, c_td, _, _, _ = track[td]
    assert -50.0 <= a_td - LAND_PAST_THRESHOLD_M <= 250.0, a_td
    assert abs(c_td) <= 5.0, f"touchdown {c_td:.2f} m off the centre line"
    # The landing was reported as such before the touchdown.
    assert any(s[5] == mavlink.MAV_LANDED_STATE_LANDING for s in track[last_air:td]), (
        "never LANDING"
    )
    # Stopped on the runway, on the ground, disarmed by itself, the mission complete.
    _, a_end, c_end, _, _, ls_end = track[-1]
    assert 0.0 <= a_end <= RUNWAY_LENGTH_M and abs(c_end) <= RUNWAY_HALF_WIDTH_M, (a_end, c_end)
    worst_rollout = max(abs(s[2]) for s in track[td:])
    assert worst_rollout <= 3.0, f"roll-out {worst_rollout:.2f} m off the centre line"
    assert ls_end == mavlink.MAV_LANDED_STATE_ON_GROUND, ls_end
    assert disarmed_at is not None, "still armed\n" + v.daemon.tail()

    # The STATUSTEXT follows the heartbeat that showed the disarm.
    def said():
        return any("auto disarm on land" in txt for _, txt in v.statustexts)

    v.wait(lambda m: said(), wall_s=wall_for(3.0), sim_s=3.0)
    assert said(), v.statustexts
    assert complete, "no MISSION_CURRENT COMPLETE"
    reached = [seq for _, seq, _ in v.reached]
    assert reached[-1] == len(plan) - 1, reached
    print(
        f"ground roll within {worst_roll:.2f} m; touchdown {a_td - LAND_PAST_THRESHOLD_M:.1f} m "
        f"past the land point, {c_td:.2f} m off the line, sink {sink:.2f} m/s in the last metre; "
        f"roll-out within {worst_rollout:.2f} m; stopped {a_end:.0f} m past the threshold"
    )
