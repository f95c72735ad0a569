"""pymavlink against `ndscd up`: modes by SET_MODE and by command, offboard position
setpoints, DO_REPOSITION by COMMAND_INT."""

import math

import pytest

from helpers import current_fix, hb_mode, sample_mission, wall_for
from ndsc_tools import geo, mav
from ndsc_tools.mav import mavlink, mavutil


@pytest.mark.timeout(90)
def test_modes_by_message_and_by_command(flying):
    v = flying
    assert v.upload_mission(sample_mission(v)).ack == mavlink.MAV_MISSION_ACCEPTED

    # QGC's way for PX4: the SET_MODE message, judged by the heartbeats within 1.3 s.
    v.m.mav.set_mode_send(1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mav.px4_custom_mode(4, 3))
    assert v.wait_mode("LOITER", wall_s=1.3) is not None, v.mode()

    # MAV_CMD_NAV_RETURN_TO_LAUNCH (pymavlink's set_mode_rtl).
    v.m.set_mode_rtl()
    ack = v.wait_type(
        "COMMAND_ACK", 3.0, cond=lambda a: a.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
    )
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.wait_mode("RTL", wall_s=1.3) is not None, v.mode()

    # MAV_CMD_MISSION_START (pymavlink's set_mode_auto) with a mission held.
    v.m.set_mode_auto()
    ack = v.wait_type("COMMAND_ACK", 3.0, cond=lambda a: a.command == mavlink.MAV_CMD_MISSION_START)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.wait_mode("MISSION", wall_s=1.3) is not None, v.mode()

    # NAV_LOITER_UNLIM here (lat/lon 0 = current position) -> AUTO.LOITER.
    ack = v.command_long(mavlink.MAV_CMD_NAV_LOITER_UNLIM, (0, 0, 0, float("nan"), 0, 0, 0))
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.wait_mode("LOITER", wall_s=1.3) is not None, v.mode()

    # Back to OFFBOARD (the helix) with DO_SET_MODE.
    ack = v.set_mode_px4(mav.PX4_MAIN_OFFBOARD, 0)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.wait_mode("OFFBOARD", wall_s=1.3) is not None, v.mode()

    # AUTO.READY is not a mode for a flying aircraft: whatever the answer, the heartbeats never
    # show READY (pymavlink: "UNKNOWN").
    n = len(v.modes)
    v.set_mode_px4(mav.PX4_MAIN_AUTO, mav.PX4_SUB_READY)
    for _ in range(3):
        hb_mode(v)
    assert "UNKNOWN" not in v.modes[n:] and "READY" not in v.modes[n:], v.modes[n:]

    # A mode ndscd does not have (MANUAL) is refused, the mode unchanged.
    ack = v.set_mode_px4(mavutil.PX4_CUSTOM_MAIN_MODE_MANUAL, 0)
    assert ack is not None and ack.result != mavlink.MAV_RESULT_ACCEPTED, ack
    assert hb_mode(v) == "OFFBOARD"


@pytest.mark.timeout(180)
def test_offboard_position_setpoint(flying):
    v = flying
    loiter_r = v.read_param("NAV_LOITER_RAD")[0]
    lat, lon, course, _ = current_fix(v)
    # A place 3 km to the side of the helix.
    tlat, tlon = geo.offset(lat, lon, 3000 * math.cos(course + 1.2), 3000 * math.sin(course + 1.2))
    assert v.mode() == "OFFBOARD"
    # The script below answers the vehicle's clock at --speed 20, where a wall-clock hiccup of
    # 50 ms is 1 s of vehicle time: COM_OF_LOSS_T widened so its offboard loss stays quiet.
    got = v.set_param("COM_OF_LOSS_T", 10.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert got is not None and got[0] == 10.0, got

    def dist():
        gp = v.last["GLOBAL_POSITION_INT"]
        return geo.distance_m(gp.lat / 1e7, gp.lon / 1e7, tlat, tlon)

    # Position only (PX4's type mask: ignore velocity, acceleration, yaw, yaw rate).
    mask = 0b0000_1101_1111_1000
    state = {"next": None}

    def on(m):
        t = m.get_type()
        if t in ("ATTITUDE", "GLOBAL_POSITION_INT") and (
            state["next"] is None or m.time_boot_ms >= state["next"]
        ):
            # Keep the setpoint fresh, like an offboard script at 2 Hz of vehicle time.
            v.m.mav.set_position_target_global_int_send(
                m.time_boot_ms,
                1,
                1,
                mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                mask,
                int(tlat * 1e7),
                int(tlon * 1e7),
                150.0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
            state["next"] = m.time_boot_ms + 500
        if t == "GLOBAL_POSITION_INT":
            return dist() <= loiter_r + 150.0
        return False

    n = len(v.modes)
    budget = 200.0
    got = v.wait(on, wall_s=wall_for(budget), sim_s=budget)
    assert got is not None, f"not within {loiter_r + 150:.0f} m of the setpoint ({dist():.0f} m)"
    assert set(v.modes[n:]) == {"OFFBOARD"}, set(v.modes[n:])


@pytest.mark.timeout(60)
def test_reposition_by_command_int(flying):
    """QGC's "go to location" for PX4: COMMAND_INT DO_REPOSITION (x, y in degE7) -> AUTO.LOITER
    around that place."""
    v = flying
    lat, lon, course, _ = current_fix(v)
    tlat, tlon = geo.offset(lat, lon, 2500 * math.cos(course), 2500 * math.sin(course))
    v.m.mav.command_int_send(
        1,
        1,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink.MAV_CMD_DO_REPOSITION,
        0,
        0,
        -1,
        mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE,
        0,
        float("nan"),
        int(tlat * 1e7),
        int(tlon * 1e7),
        130.0,
    )
    ack = v.wait_type("COMMAND_ACK", 3.0, cond=lambda a: a.command == mavlink.MAV_CMD_DO_REPOSITION)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.wait_mode("LOITER", wall_s=1.3) is not None, v.mode()
    loiter_r = v.read_param("NAV_LOITER_RAD")[0]

    def near(m):
        if m.get_type() != "GLOBAL_POSITION_INT":
            return False
        return geo.distance_m(m.lat / 1e7, m.lon / 1e7, tlat, tlon) <= loiter_r + 150.0

    budget = 150.0
    assert v.wait(near, wall_s=wall_for(budget), sim_s=budget) is not None, "never got there"


@pytest.mark.timeout(120)
def test_takeoff_climbs_to_mis_takeoff_alt_then_loiters(flying):
    """AUTO.TAKEOFF from the air start: climb out to MIS_TAKEOFF_ALT, then AUTO.LOITER."""
    v = flying
    real = mavlink.MAV_PARAM_TYPE_REAL32
    _, _, _, alt0 = current_fix(v)
    target = round(alt0) + 80.0
    assert v.set_param("MIS_TAKEOFF_ALT", target, real) == (target, real)
    ack = v.set_mode_px4(mav.PX4_MAIN_AUTO, mav.PX4_SUB_TAKEOFF)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.wait_mode("TAKEOFF", wall_s=1.3) is not None, v.mode()

    # 80 m at FW_T_CLMB_MAX (4 m/s by default) is 20 s; then it loiters at that altitude.
    budget = 120.0
    got = v.wait(lambda m: v.mode() == "LOITER", wall_s=wall_for(budget), sim_s=budget)
    gp = v.last["GLOBAL_POSITION_INT"]
    assert got is not None, f"still {v.mode()} at {gp.relative_alt / 1000:.0f} m (target {target})"
    assert abs(gp.relative_alt / 1000.0 - target) < 15.0, (gp.relative_alt / 1000.0, target)
    # And holds it while loitering.
    alts = []
    v.wait(
        lambda m: m.get_type() == "GLOBAL_POSITION_INT" and alts.append(m.relative_alt / 1e3),
        wall_s=wall_for(20.0),
        sim_s=20.0,
    )
    assert alts and max(abs(a - target) for a in alts) < 15.0, (target, min(alts), max(alts))
    assert hb_mode(v) == "LOITER"
