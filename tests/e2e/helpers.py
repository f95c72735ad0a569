"""Helpers shared by the pymavlink end-to-end tests (the `flying` fixture is in conftest.py)."""

import math

from ndsc_tools import mav
from ndsc_tools.mav import mavutil

SPEED = 20.0  # the `flying` fixture's --speed


def wall_for(sim_s: float) -> float:
    """Wall-clock safety net for a wait of sim_s simulated seconds at SPEED: generous, because
    a loaded machine slows the lockstep clock (the waits themselves end on simulated time)."""
    return sim_s / SPEED * 10.0 + 20.0


def current_fix(v):
    """(lat, lon, course_rad, rel_alt_m) of the aircraft from GLOBAL_POSITION_INT."""
    gp = v.wait_type("GLOBAL_POSITION_INT", 5.0)
    assert gp is not None, "no GLOBAL_POSITION_INT"
    course = math.atan2(gp.vy, gp.vx)  # vx north, vy east [cm/s]
    return gp.lat / 1e7, gp.lon / 1e7, course, gp.relative_alt / 1000.0


def sample_mission(v):
    """WAYPOINT, DO_CHANGE_SPEED, WAYPOINT, WAYPOINT ahead of the aircraft (legs 800, 700,
    700 m, 40 deg turns), 120 m above home."""
    lat, lon, course, _ = current_fix(v)
    return mav.mission_ahead(lat, lon, course, rel_alt_m=120.0)


def hb_mode(v, wall_s=1.3):
    """The mode of the next vehicle heartbeat."""
    hb = v.wait_type("HEARTBEAT", wall_s, cond=lambda m: m.get_srcComponent() == 1)
    return None if hb is None else mavutil.mode_string_v10(hb)
