"""The ground start over pymavlink: `ndscd up --scenario configs/scenarios/airfield.toml` boots
at rest on the runway, disarmed, on the ground, in PX4's HOLD (AUTO.LOITER), facing along the
runway; arming without a takeoff disarms itself after COM_DISARM_PRFLT; and a takeoff command
in the air (the helix's air start) is refused and changes nothing.
"""

import math

import pytest
from pymavlink import mavutil

from conftest import ON_GROUND_SPEED
from ndsc_tools import mav

mavlink = mavutil.mavlink

SPEED = ON_GROUND_SPEED
RUNWAY_HEADING_DEG = 90.0  # configs/scenarios/airfield.toml [runway] heading_deg


def wall_for(sim_s: float) -> float:
    return sim_s / SPEED * 6.0 + 10.0


def _vehicle_hb(v):
    return v.wait_type(
        "HEARTBEAT", wall_for(2.0), cond=lambda m: m.get_srcComponent() == mav.VEHICLE_COMPID
    )


@pytest.mark.timeout(60)
def test_airfield_boots_on_ground_standby_disarmed_along_the_runway(on_ground):
    v = on_ground
    # A few seconds of vehicle time: the state settles on the gear, the detector keeps landed.
    v.wait(lambda m: False, wall_s=wall_for(3.0), sim_s=3.0)
    hb = _vehicle_hb(v)
    assert hb is not None
    assert not (hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED), "armed at boot"
    assert hb.system_status == mavlink.MAV_STATE_STANDBY, hb.system_status
    assert mavutil.mode_string_v10(hb) == "LOITER", mavutil.mode_string_v10(hb)  # PX4's HOLD
    ext = v.wait_type("EXTENDED_SYS_STATE", wall_for(3.0))
    assert ext is not None, "no EXTENDED_SYS_STATE"
    assert ext.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND, ext.landed_state
    att = v.wait_type("ATTITUDE", wall_for(1.0))
    assert att is not None
    heading = math.degrees(att.yaw) % 360.0
    assert abs(heading - RUNWAY_HEADING_DEG) < 2.0, heading
    gp = v.wait_type("GLOBAL_POSITION_INT", wall_for(1.0))
    assert gp is not None
    assert abs(gp.relative_alt / 1000.0) < 3.0, gp.relative_alt  # on the ground, not climbing
    assert abs(gp.vz) < 50, gp.vz  # cm/s: at rest


@pytest.mark.timeout(60)
def test_armed_on_the_ground_without_a_takeoff_it_disarms_after_com_disarm_prflt(on_ground):
    v = on_ground
    prflt = v.read_param("COM_DISARM_PRFLT")
    assert prflt is not None and abs(prflt[0] - 10.0) < 1e-6, prflt  # PX4's default
    ack = v.arm()
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    t0 = v.wait_sim_time()
    assert v.wait(lambda m: v.armed(), wall_s=wall_for(2.0), sim_s=2.0) is not None
    got = v.wait(lambda m: not v.armed(), wall_s=wall_for(15.0), sim_s=15.0)
    assert got is not None, "still armed 15 s after arming"
    dt = v.sim_time_s() - t0
    assert 9.0 <= dt <= 11.5, dt  # 10 s plus a heartbeat period

    # The STATUSTEXT follows the heartbeat that showed the disarm.
    def said():
        return any("auto preflight disarming" in t for _, t in v.statustexts)

    v.wait(lambda m: said(), wall_s=wall_for(2.0), sim_s=2.0)
    assert said(), v.statustexts


@pytest.mark.timeout(60)
def test_a_takeoff_command_in_the_air_is_refused(flying):
    v = flying
    before = v.mode()
    ack = v.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, float("nan"), 0, 0, 600.0))
    assert ack is not None and ack.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED, ack
    txt = v.wait_type("STATUSTEXT", wall_for(1.0))
    assert txt is not None and "already in the air" in mav.statustext(txt), txt
    hb = _vehicle_hb(v)
    assert mavutil.mode_string_v10(hb) == before
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
