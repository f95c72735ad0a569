"""pymavlink against `ndscd up`: mission upload/download/refusal, set current and clear, a
mission flown item by item, RTL. Waits are bounded in simulated time."""

import math

import pytest

from helpers import current_fix, sample_mission, wall_for
from ndsc_tools import geo, mav
from ndsc_tools.mav import Item, mavlink, mavutil


@pytest.mark.timeout(60)
def test_mission_upload_download_and_refusal(flying):
    v = flying
    items = sample_mission(v)
    assert [i.command for i in items] == [16, 178, 16, 16]
    up = v.upload_mission(items)
    assert up.ack == mavlink.MAV_MISSION_ACCEPTED, up
    # Items asked for in order; a repeated request is the protocol's retry (ndscd re-requests
    # after 0.25 s of its simulated time, which is 12.5 ms of wall time at --speed 20).
    seqs = [s for (_, s) in up.requests]
    assert seqs == sorted(seqs), up.requests
    assert sorted(set(seqs)) == list(range(len(items))), up.requests
    # MAVSDK answers a plain MISSION_REQUEST with UNSUPPORTED: the vehicle must ask with _INT.
    assert {t for (t, _) in up.requests} == {"MISSION_REQUEST_INT"}, up.requests

    got = v.download_mission()
    assert got is not None, "mission download timed out"
    assert len(got) == len(items)
    for k, (a, b) in enumerate(zip(items, got, strict=True)):
        assert a.same_as(b), f"item {k}: uploaded {a}, downloaded {b}"

    # MISSION_ITEM (float degrees) answers a MISSION_REQUEST_INT too (older tools send it).
    lat, lon, course, _ = current_fix(v)
    fl = mav.mission_ahead(lat, lon, course, rel_alt_m=110.0, change_speed_mps=None)
    fl[0].frame = fl[1].frame = fl[2].frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    v.m.mav.mission_count_send(1, 1, len(fl), 0)
    ack = None
    for _ in range(20):
        msg = v.wait_type(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 3.0)
        if msg is None or msg.get_type() == "MISSION_ACK":
            ack = msg
            break
        it = fl[msg.seq]
        v.m.mav.mission_item_send(
            1, 1, msg.seq, it.frame, it.command, 0, 1, *it.params, it.x / 1e7, it.y / 1e7, it.z, 0
        )
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED, ack
    got = v.download_mission()
    assert got is not None and len(got) == len(fl)
    for a, b in zip(fl, got, strict=True):
        # MISSION_ITEM carries float32 degrees (about 4e-6 deg resolution at 47 deg).
        ex = round(mav.f32(a.x / 1e7) * 1e7)
        ey = round(mav.f32(a.y / 1e7) * 1e7)
        assert b.command == a.command and abs(b.x - ex) <= 1 and abs(b.y - ey) <= 1, (a, b)
        assert abs(b.z - a.z) < 1e-3
    up = v.upload_mission(items)
    assert up.ack == mavlink.MAV_MISSION_ACCEPTED, up

    # An unsupported item (NAV_VTOL_LAND: this aircraft is no VTOL) is refused at upload with a
    # clear error, and the mission held before stays.
    lat, lon, _, _ = current_fix(v)
    bad = [
        Item.waypoint(*geo.offset(lat, lon, 900, 0), 120.0),
        Item(mavlink.MAV_CMD_NAV_VTOL_LAND, x=int(lat * 1e7), y=int(lon * 1e7), z=0.0),
    ]
    up = v.upload_mission(bad)
    assert up.ack == mavlink.MAV_MISSION_UNSUPPORTED, up
    got = v.download_mission()
    assert got is not None and len(got) == len(items), got
    assert all(a.same_as(b) for a, b in zip(items, got, strict=True)), (
        "the refused upload changed the mission"
    )


@pytest.mark.timeout(120)
def test_mission_set_current_and_clear(flying):
    v = flying
    items = sample_mission(v)
    assert v.upload_mission(items).ack == mavlink.MAV_MISSION_ACCEPTED
    ack = v.command_long(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, (2,))
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    mc = v.wait_type("MISSION_CURRENT", wall_for(5.0), sim_s=5.0, cond=lambda m: m.seq == 2)
    assert mc is not None, v.last.get("MISSION_CURRENT")
    assert mc.total == len(items), mc
    # Flying from item 2 on: 0 is never reached.
    v.reached.clear()
    v.m.set_mode("MISSION")
    assert v.wait_mode("MISSION", wall_s=1.3) is not None
    budget = 150.0
    v.wait(lambda m: 2 in [s for (_, s, _) in v.reached], wall_s=wall_for(budget), sim_s=budget)
    reached = [s for (_, s, _) in v.reached]
    assert reached and reached[0] == 2, reached

    # MISSION_CLEAR_ALL: the download is empty.
    v.m.mav.mission_clear_all_send(1, 1, 0)
    ack = v.wait_type("MISSION_ACK", 3.0, cond=lambda m: getattr(m, "mission_type", 0) == 0)
    assert ack is not None and ack.type == mavlink.MAV_MISSION_ACCEPTED, ack
    got = v.download_mission()
    assert got == [], got


@pytest.mark.timeout(240)
def test_mission_flown_in_order(flying):
    v = flying
    items = sample_mission(v)
    assert v.upload_mission(items).ack == mavlink.MAV_MISSION_ACCEPTED

    ack = v.arm()
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    hb = v.wait_type("HEARTBEAT", 3.0, cond=lambda m: m.get_srcComponent() == 1)
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, "not armed after ARM accepted"

    acc = v.read_param("NAV_ACC_RAD")[0]
    # Where a reached waypoint can be: within the acceptance radius, or where the aircraft
    # crosses the perpendicular through it. On the mission's 40 deg turns an arc of radius R
    # tangent to both legs crosses that perpendicular R * (1 - sqrt(1 - tan^2(20 deg))) =
    # 0.069 R from the waypoint: under 70 m for any turn radius up to 1 km; plus 50 m of
    # tracking error.
    near = acc + 70.0 + 50.0
    wps = [k for k, it in enumerate(items) if it.is_nav]

    # pymavlink's own PX4 mode switch: DO_SET_MODE(base flags, main 4, sub 4).
    v.reached.clear()
    n_modes = len(v.modes)
    t0 = v.wait_sim_time()
    v.m.set_mode("MISSION")
    ack = v.wait_type("COMMAND_ACK", 3.0, cond=lambda a: a.command == mavlink.MAV_CMD_DO_SET_MODE)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    # QGC judges a mode change by the next heartbeats within 1.3 s.
    assert v.wait_mode("MISSION", wall_s=1.3) is not None, v.mode()
    assert v.last["HEARTBEAT"].custom_mode == mav.px4_custom_mode(4, 4)
    n_modes = len(v.modes)

    budget_s = 240.0  # simulated; the mission is ~2.3 km at 45-50 m/s (about 60 s)
    done = v.wait(
        lambda m: set(wps) <= {s for (_, s, _) in v.reached},
        wall_s=wall_for(budget_s),
        sim_s=budget_s,
    )
    reached = [s for (_, s, _) in v.reached]
    t1 = v.sim_time_s()
    assert done is not None or set(wps) <= set(reached), (
        f"reached {reached} of waypoints {wps} in {t1 - t0:.0f} s simulated "
        f"(mode {v.mode()}, MISSION_CURRENT {v.last.get('MISSION_CURRENT')})"
    )
    assert reached == sorted(reached) and len(set(reached)) == len(reached), reached
    assert [s for s in reached if s in wps] == wps, reached
    far = []
    for _, seq, gp in v.reached:
        it = items[seq] if 0 <= seq < len(items) else None
        if it is not None and it.is_nav and gp is not None:
            d = geo.distance_m(gp.lat / 1e7, gp.lon / 1e7, it.x / 1e7, it.y / 1e7)
            if d > near:
                far.append((seq, round(d)))
    assert not far, f"waypoints reported reached farther than {near:.0f} m: {far}"
    modes = set(v.modes[n_modes:])
    assert modes == {"MISSION"}, f"modes during the mission: {modes}"

    # The end: MISSION_CURRENT says COMPLETE (MAVSDK's is_mission_finished needs it).
    mc = v.wait_type(
        "MISSION_CURRENT",
        wall_for(10.0),
        sim_s=10.0,
        cond=lambda m: getattr(m, "mission_state", None) == mavlink.MISSION_STATE_COMPLETE,
    )
    assert mc is not None, (
        f"no MISSION_CURRENT with mission_state COMPLETE: {v.last.get('MISSION_CURRENT')}"
    )


@pytest.mark.timeout(300)
def test_rtl_heads_home(flying):
    v = flying
    home = v.home()
    assert home is not None, "no HOME_POSITION"
    hlat, hlon = home.latitude / 1e7, home.longitude / 1e7
    loiter_r = v.read_param("NAV_LOITER_RAD")[0]

    def dist():
        gp = v.last["GLOBAL_POSITION_INT"]
        return geo.distance_m(gp.lat / 1e7, gp.lon / 1e7, hlat, hlon)

    # Get well outside the loiter circle first: home is the centre of the helix's 1 km circle,
    # about one loiter radius away. A one-waypoint mission leads radially outwards.
    away = loiter_r + 800.0
    gp = v.wait_type("GLOBAL_POSITION_INT", 5.0)
    assert gp is not None
    d_now = max(dist(), 1.0)
    north, east = geo.north_east_m(hlat, hlon, gp.lat / 1e7, gp.lon / 1e7)
    out = (away + 1500.0) / d_now
    wp = Item.waypoint(*geo.offset(hlat, hlon, north * out, east * out), 120.0)
    assert v.upload_mission([wp]).ack == mavlink.MAV_MISSION_ACCEPTED
    v.m.set_mode("MISSION")
    assert v.wait_mode("MISSION", wall_s=3.0) is not None, v.mode()
    got = v.wait_type(
        "GLOBAL_POSITION_INT", wall_for(150.0), sim_s=150.0, cond=lambda m: dist() >= away
    )
    assert got is not None, f"never {away:.0f} m from home flying outwards (at {dist():.0f} m)"

    v.m.set_mode("RTL")
    ack = v.wait_type("COMMAND_ACK", 3.0, cond=lambda a: a.command == mavlink.MAV_CMD_DO_SET_MODE)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert v.wait_mode("RTL", wall_s=1.3) is not None, v.mode()
    assert v.last["HEARTBEAT"].custom_mode == mav.px4_custom_mode(4, 5)

    d0 = dist()
    modes = set()
    track = []

    def on(m):
        if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            modes.add(mavutil.mode_string_v10(m))
        if m.get_type() == "GLOBAL_POSITION_INT":
            track.append((m.time_boot_ms / 1000.0, dist()))
            return track[-1][1] <= loiter_r + 150.0
        return False

    budget = 180.0
    arrived = v.wait(on, wall_s=wall_for(budget), sim_s=budget)
    assert arrived is not None, (
        f"not within {loiter_r + 150:.0f} m of home after {budget} s simulated of RTL "
        f"(from {d0:.0f} m; last {track[-1] if track else None}; modes {modes})"
    )
    assert modes == {"RTL"}, modes
    # Then it stays over home, loitering, still in RTL.
    stay = []

    def loiter(m):
        if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            modes.add(mavutil.mode_string_v10(m))
        if m.get_type() == "GLOBAL_POSITION_INT":
            stay.append(dist())
        return False

    v.wait(loiter, wall_s=wall_for(40.0), sim_s=40.0)
    assert stay and max(stay) <= loiter_r + 200.0, (loiter_r, max(stay) if stay else None)
    assert modes == {"RTL"}, modes


def fly_and_collect(v, items, budget_s, expect_navs):
    """Uploads `items`, switches to AUTO.MISSION and returns the navigation items reached (in
    order) once `expect_navs` of them were reached or budget_s of simulated time passed."""
    assert v.upload_mission(items).ack == mavlink.MAV_MISSION_ACCEPTED
    v.reached.clear()
    v.m.set_mode("MISSION")
    assert v.wait_mode("MISSION", wall_s=1.3) is not None, v.mode()

    def navs():
        return [s for (_, s, _) in v.reached if 0 <= s < len(items) and items[s].is_nav]

    v.wait(lambda m: len(navs()) >= expect_navs, wall_s=wall_for(budget_s), sim_s=budget_s)
    return navs()


@pytest.mark.timeout(180)
def test_mission_with_legs_shorter_than_a_turn(flying):
    """Legs of 150 m with 90 deg turns, far tighter than the aircraft can turn: the reference
    stays flyable and every waypoint is still reached, in order (ArduPlane's crossing rule)."""
    v = flying
    lat, lon, course, _ = current_fix(v)
    items = mav.mission_ahead(
        lat,
        lon,
        course,
        rel_alt_m=120.0,
        legs_m=(900.0, 150.0, 150.0, 150.0),
        turn_rad=math.radians(90.0),
        change_speed_mps=None,
    )
    got = fly_and_collect(v, items, 300.0, len(items))
    assert got == list(range(len(items))), got


@pytest.mark.timeout(240)
def test_mission_do_jump_repeats(flying):
    """A, B, DO_JUMP(to A, once), C: reached A, B, A, B, C."""
    v = flying
    lat, lon, course, _ = current_fix(v)
    a = geo.offset(lat, lon, 1000 * math.cos(course), 1000 * math.sin(course))
    b = geo.offset(a[0], a[1], 1500 * math.cos(course + 0.5), 1500 * math.sin(course + 0.5))
    c = geo.offset(b[0], b[1], 1200 * math.cos(course - 1.0), 1200 * math.sin(course - 1.0))
    jump = Item(mavlink.MAV_CMD_DO_JUMP, frame=mavlink.MAV_FRAME_MISSION, params=(0, 1, 0, 0))
    items = [Item.waypoint(*a, 120.0), Item.waypoint(*b, 120.0), jump, Item.waypoint(*c, 120.0)]
    got = fly_and_collect(v, items, 500.0, 5)
    assert got == [0, 1, 0, 1, 3], got
