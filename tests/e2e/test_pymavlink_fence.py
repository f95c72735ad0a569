"""pymavlink against `ndscd up`: geofence and rally points (upload, download, a fence that
excludes home refused with the old one kept, a breach and its GF_ACTION), and the ground
link's .tlog. Waits are bounded in simulated time."""

import math

import pytest

from helpers import current_fix, wall_for
from ndsc_tools import geo
from ndsc_tools.mav import Item, mavlink, mavutil, statustext

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY


def vertex(lat, lon, count, inclusion=True):
    cmd = (
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
        if inclusion
        else mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    )
    return Item(
        cmd,
        frame=mavlink.MAV_FRAME_GLOBAL,
        params=(float(count), 0.0, 0.0, 0.0),
        x=round(lat * 1e7),
        y=round(lon * 1e7),
    )


def circle(lat, lon, radius_m, inclusion=True):
    cmd = (
        mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
        if inclusion
        else mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    )
    return Item(
        cmd,
        frame=mavlink.MAV_FRAME_GLOBAL,
        params=(radius_m, 0.0, 0.0, 0.0),
        x=round(lat * 1e7),
        y=round(lon * 1e7),
    )


def rally(lat, lon, rel_alt_m):
    return Item(
        mavlink.MAV_CMD_NAV_RALLY_POINT,
        frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        x=round(lat * 1e7),
        y=round(lon * 1e7),
        z=rel_alt_m,
    )


def home_ll(v):
    h = v.home()
    assert h is not None, "no HOME_POSITION"
    return h.latitude / 1e7, h.longitude / 1e7


def same(a, b):
    assert b is not None, "download timed out"
    assert len(a) == len(b), (a, b)
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert x.same_as(y), f"item {k}: uploaded {x}, downloaded {y}"


@pytest.mark.timeout(90)
def test_fence_and_rally_round_trip_and_a_fence_excluding_home_is_refused(flying):
    v = flying
    hlat, hlon = home_ll(v)
    # An inclusion square of 6 km around home, an exclusion circle of 200 m 1.5 km north.
    corners = [(-3000, -3000), (-3000, 3000), (3000, 3000), (3000, -3000)]
    fence = [vertex(*geo.offset(hlat, hlon, n, e), count=4) for n, e in corners]
    fence.append(circle(*geo.offset(hlat, hlon, 1500, 0), 200.0, inclusion=False))
    up = v.upload_mission(fence, mission_type=FENCE)
    assert up.ack == mavlink.MAV_MISSION_ACCEPTED, up
    assert {t for (t, _) in up.requests} == {"MISSION_REQUEST_INT"}, up.requests
    same(fence, v.download_mission(mission_type=FENCE))

    points = [
        rally(*geo.offset(hlat, hlon, 2000, 0), 120.0),
        rally(*geo.offset(hlat, hlon, 0, -2000), 150.0),
    ]
    up = v.upload_mission(points, mission_type=RALLY)
    assert up.ack == mavlink.MAV_MISSION_ACCEPTED, up
    same(points, v.download_mission(mission_type=RALLY))
    # The mission list is its own: still empty.
    assert v.download_mission() == []

    # Home outside the only inclusion zone: refused, said, and the old fence kept.
    n_text = len(v.statustexts)
    away = [circle(*geo.offset(hlat, hlon, 5000, 0), 300.0)]
    up = v.upload_mission(away, mission_type=FENCE)
    assert up.ack == mavlink.MAV_MISSION_INVALID, up
    said = v.wait(
        lambda m: m.get_type() == "STATUSTEXT" and "home is outside" in statustext(m),
        wall_s=5.0,
    )
    assert said is not None or any("home is outside" in t for _, t in v.statustexts[n_text:]), (
        v.statustexts[n_text:]
    )
    same(fence, v.download_mission(mission_type=FENCE))
    # A polygon of two vertices: refused on its vertex count (param1).
    two = [vertex(*geo.offset(hlat, hlon, n, e), count=2) for n, e in corners[:2]]
    up = v.upload_mission(two, mission_type=FENCE)
    assert up.ack == mavlink.MAV_MISSION_INVALID_PARAM1, up
    same(fence, v.download_mission(mission_type=FENCE))

    # Cleared: an empty list of that type, the rally points stay.
    v.m.mav.mission_clear_all_send(1, 1, FENCE)
    ack = v.wait_type("MISSION_ACK", 3.0, cond=lambda m: m.mission_type == FENCE)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED, ack
    assert v.download_mission(mission_type=FENCE) == []
    same(points, v.download_mission(mission_type=RALLY))


@pytest.mark.timeout(120)
def test_leaving_a_small_fence_is_reported_and_returns(flying):
    v = flying
    got = v.set_param("GF_ACTION", 3, mavlink.MAV_PARAM_TYPE_INT32)
    assert got is not None and got[0] == 3, got
    hlat, hlon = home_ll(v)
    lat, lon, _, _ = current_fix(v)
    # An inclusion circle through home and the aircraft (the helix is 1 km from home): the
    # aircraft is inside now and leaves it within a quarter of the helix's 126 s circle.
    n, e = geo.north_east_m(hlat, hlon, lat, lon)
    d = math.hypot(n, e)
    assert d > 500.0, d
    c = geo.offset(hlat, hlon, n / 2, e / 2)
    up = v.upload_mission([circle(*c, d / 2 + 150.0)], mission_type=FENCE)
    assert up.ack == mavlink.MAV_MISSION_ACCEPTED, up
    assert v.mode() == "OFFBOARD"

    breached = v.wait(
        lambda m: m.get_type() == "STATUSTEXT" and "Geofence breached" in statustext(m),
        wall_s=wall_for(60.0),
        sim_s=60.0,
    )
    assert breached is not None, f"no breach within 60 s of vehicle time: {v.statustexts[-5:]}"
    assert "returning" in statustext(breached), statustext(breached)
    assert breached.severity <= mavlink.MAV_SEVERITY_CRITICAL
    rtl = v.wait(
        lambda m: (
            m.get_type() == "HEARTBEAT"
            and m.get_srcComponent() == 1
            and mavutil.mode_string_v10(m) == "RTL"
        ),
        wall_s=wall_for(5.0),
        sim_s=5.0,
    )
    assert rtl is not None, f"no AUTO.RTL heartbeat after the breach: {v.modes[-5:]}"
    # While outside, SYS_STATUS says the geofence is not healthy.
    bit = mavlink.MAV_SYS_STATUS_GEOFENCE
    unhealthy = v.wait_type(
        "SYS_STATUS",
        wall_for(5.0),
        sim_s=5.0,
        cond=lambda m: not (m.onboard_control_sensors_health & bit),
    )
    assert unhealthy is not None, "SYS_STATUS kept the geofence healthy while breached"


@pytest.mark.timeout(60)
def test_ground_tlog_holds_both_sides_in_time_order(ndscd_factory, vehicle_factory):
    """`<stem>.gcs.tlog` ([logs] gcs_tlog) opens with pymavlink and holds the vehicle's and
    this ground station's HEARTBEATs, stamps never going backwards."""
    v = vehicle_factory()
    d = ndscd_factory(v.local_port())
    assert v.wait_heartbeat() is not None
    for _ in range(5):
        v.m.mav.heartbeat_send(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
        )
        v.wait(lambda m: False, wall_s=wall_for(2.0), sim_s=2.0)
    d.stop()
    logs = sorted((d.out_path.parent / "logs").glob("*.gcs.tlog"))
    assert len(logs) == 1, logs
    mlog = mavutil.mavlink_connection(str(logs[0]))
    beats = {}
    stamps = []
    n = 0
    while True:
        m = mlog.recv_match()
        if m is None:
            break
        n += 1
        assert m.get_type() != "BAD_DATA", m
        stamps.append(m._timestamp)
        if m.get_type() == "HEARTBEAT":
            beats[m.get_srcSystem()] = beats.get(m.get_srcSystem(), 0) + 1
    assert n > 50, n
    assert beats.get(1, 0) >= 2, beats
    assert beats.get(255, 0) == 5, beats
    assert stamps == sorted(stamps), "ground tlog stamps go backwards"
