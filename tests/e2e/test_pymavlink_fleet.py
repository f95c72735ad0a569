"""A fleet in one process: `ndscd up --vehicles 3` on loopback, driven by one pymavlink client on
the shared GCS link (as QGroundControl sees a PX4 SITL fleet) and one on each API link.

Each vehicle answers only what is addressed to it: a mission and a mode change sent to vehicle 2
move vehicle 2 alone, a PARAM_SET on vehicle 3 leaves 1 and 2 as they were, a PARAM_SET to the
broadcast system 0 changes nobody (PX4's parameter manager takes its own system id only).
"""

from __future__ import annotations

import itertools
import math
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from conftest import AIRFIELD, ON_GROUND_SPEED
from ndsc_tools import mav

FLEET = 3
SPEED = 5.0  # lockstep pacing: three vehicles at x5 stay within the shared machine's means
PARAM = "NAV_LOITER_RAD"  # REAL32, default 900 m
PARAM_NEW = 1200.0


def _fleet(ndscd_factory, vehicle_factory):
    """The daemon and one mav.Vehicle per system id, all on the one GCS connection."""
    v1 = vehicle_factory("udpin:127.0.0.1:0")
    d = ndscd_factory(v1.local_port(), speed=SPEED, extra=("--vehicles", str(FLEET)))
    vs = [v1] + [mav.Vehicle(None, sysid=k, conn=v1.m) for k in range(2, FLEET + 1)]
    return d, vs


def _heartbeat_systems(m, wall_s: float) -> set[int]:
    """System ids of the autopilot heartbeats (component 1) seen within wall_s."""
    seen: set[int] = set()
    end = time.monotonic() + wall_s
    while time.monotonic() < end and len(seen) < FLEET:
        msg = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
        if msg is not None and msg.get_srcComponent() == 1 and msg.type != mavlink.MAV_TYPE_GCS:
            seen.add(msg.get_srcSystem())
    return seen


def _mode_of(v: mav.Vehicle, wall_s: float = 5.0) -> str | None:
    hb = v.wait_type("HEARTBEAT", wall_s, cond=lambda m: m.get_srcComponent() == 1)
    return None if hb is None else mavutil.mode_string_v10(hb)


def test_three_vehicles_one_gcs_link_each_answers_for_itself(ndscd_factory, vehicle_factory):
    d, vs = _fleet(ndscd_factory, vehicle_factory)
    assert _heartbeat_systems(vs[0].m, wall_s=10.0) == {1, 2, 3}, d.tail()
    assert len(d.apis) == FLEET, d.tail()
    for v in vs:
        assert v.wait_heartbeat(wall_s=5.0) is not None, d.tail()
        assert _mode_of(v) == "OFFBOARD"

    # Separated starts: the same helix in plan, stacked 50 m apart.
    alts = []
    for v in vs:
        gp = v.wait_type("GLOBAL_POSITION_INT", 5.0)
        assert gp is not None, d.tail()
        alts.append(gp.relative_alt / 1000.0)
    assert all(b - a > 30.0 for a, b in itertools.pairwise(alts)), alts

    # A mission and a mode change for vehicle 2 only.
    v1, v2, v3 = vs
    gp = v2.wait_type("GLOBAL_POSITION_INT", 5.0)
    course = math.atan2(gp.vy, gp.vx)
    items = mav.mission_ahead(gp.lat / 1e7, gp.lon / 1e7, course, gp.relative_alt / 1000.0)
    up = v2.upload_mission(items)
    assert up.ack == mavlink.MAV_MISSION_ACCEPTED, (up, d.tail())
    ack = v2.set_mode_px4(4, 4)  # AUTO.MISSION
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, d.tail()
    assert v2.wait_mode("MISSION", wall_s=5.0) is not None, d.tail()
    for other in (v1, v3):
        assert _mode_of(other) == "OFFBOARD"
        assert other.download_mission() == [], f"vehicle {other.sysid} got a mission"
    got = v2.download_mission()
    assert got is not None and len(got) == len(items)
    assert all(a.same_as(b) for a, b in zip(got, items, strict=True))

    # A parameter set on vehicle 3; the others keep theirs.
    before = [v.read_param(PARAM) for v in vs]
    assert all(b is not None and b[0] == before[0][0] for b in before), before
    assert PARAM_NEW != before[0][0]
    echo = v3.set_param(PARAM, PARAM_NEW, mavlink.MAV_PARAM_TYPE_REAL32)
    assert echo is not None and echo[0] == PARAM_NEW, echo
    assert v1.read_param(PARAM)[0] == before[0][0]
    assert v2.read_param(PARAM)[0] == before[1][0]
    assert v3.read_param(PARAM)[0] == PARAM_NEW

    # PX4: a PARAM_SET to system 0 is for nobody.
    v1.m.mav.param_set_send(
        0,
        0,
        PARAM.encode(),
        mav.encode_param_value(700.0, mavlink.MAV_PARAM_TYPE_REAL32),
        mavlink.MAV_PARAM_TYPE_REAL32,
    )
    assert [v.read_param(PARAM)[0] for v in vs] == [before[0][0], before[1][0], PARAM_NEW]

    # Each vehicle's own API link answers, for that vehicle only.
    for k, (host, port) in enumerate(d.apis, start=1):
        api = mavutil.mavlink_connection(
            f"udpout:{host}:{port}", source_system=255, source_component=190, dialect="common"
        )
        try:
            api.mav.heartbeat_send(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
            )
            api.mav.command_long_send(
                k,
                0,
                mavlink.MAV_CMD_REQUEST_MESSAGE,
                0,
                mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                0,
                0,
                0,
                0,
                0,
                0,
            )
            systems: set[int] = set()
            version = None
            end = time.monotonic() + 5.0
            while time.monotonic() < end and version is None:
                msg = api.recv_match(blocking=True, timeout=0.2)
                if msg is None or msg.get_type() == "BAD_DATA":
                    continue
                systems.add(msg.get_srcSystem())
                if msg.get_type() == "AUTOPILOT_VERSION":
                    version = msg
            assert version is not None and version.get_srcSystem() == k, (k, d.tail())
            assert systems == {k}, (k, systems)
        finally:
            api.close()
    assert d.alive()


def test_a_fleet_on_the_airfield_takes_off_from_beside_the_runway(ndscd_factory, vehicle_factory):
    """Vehicle 2 is parked on the grass 22.5 m right of the runway's centre line (7.5 m beyond
    the 30 m runway's edge), where the fleet rule puts it: armed with a takeoff it rolls on its
    own line, parallel to the runway, and climbs away; vehicle 1, on the centre line, stays
    parked and disarmed."""
    v1 = vehicle_factory("udpin:127.0.0.1:0")
    d = ndscd_factory(
        v1.local_port(), speed=ON_GROUND_SPEED, extra=("--vehicles", "2"), scenario=AIRFIELD
    )
    v2 = mav.Vehicle(None, sysid=2, conn=v1.m)
    for v in (v1, v2):
        assert v.wait_heartbeat(wall_s=10.0) is not None, d.tail()
    gp1 = v1.wait_type("GLOBAL_POSITION_INT", 5.0)
    gp2 = v2.wait_type("GLOBAL_POSITION_INT", 5.0)
    assert gp1 is not None and gp2 is not None, d.tail()
    south_m = (gp1.lat - gp2.lat) / 1e7 * math.radians(1.0) * 6_378_137.0
    assert abs(south_m - 22.5) < 0.5, south_m  # the runway heads east: right is south
    field_amsl_m = gp2.alt / 1000.0 - gp2.relative_alt / 1000.0
    ack = v2.command_long(
        mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, float("nan"), 0, 0, field_amsl_m + 80.0)
    )
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, (ack, d.tail())
    ack = v2.arm()
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, (ack, d.tail())
    said: list[str] = []

    def climbed(m) -> bool:
        if m.get_type() == "STATUSTEXT":
            said.append(m.text)
        return m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > 30_000

    sim_s = 90.0
    up = v2.wait(climbed, wall_s=sim_s / ON_GROUND_SPEED * 6.0 + 20.0, sim_s=sim_s)
    assert up is not None, (said, d.tail())
    assert not any("aborted" in t for t in said), said
    # It rolled parallel to the runway: still about 22.5 m south of the centre line.
    off_m = (gp1.lat - up.lat) / 1e7 * math.radians(1.0) * 6_378_137.0
    assert abs(off_m - 22.5) < 5.0, off_m
    hb = v1.wait_type("HEARTBEAT", 5.0, cond=lambda m: m.get_srcComponent() == 1)
    assert hb is not None and not (hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    gp1 = v1.wait_type("GLOBAL_POSITION_INT", 5.0)
    assert gp1 is not None and abs(gp1.relative_alt) < 3000, gp1
    assert d.alive()
