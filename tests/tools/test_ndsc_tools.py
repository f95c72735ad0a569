"""The package ndsc_tools on its own, without a vehicle: the geodesy model and QGC WPL files.

Run with the venv's pytest from the repository root (tools/test.sh):
    .venv/bin/python -m pytest -q tests/tools
pymavlink is imported before ndsc_tools here (import order), which the WPL tests depend on the
package handling: it selects MAVLink 2 again whatever was imported first.
"""

import math

import pytest
from pymavlink import mavwp

from ndsc_tools import geo, mav, wpl
from ndsc_tools.mav import Item, mavlink

HOME = (47.397742, 8.545594)  # the simulator's default home


def haversine_m(lat1, lon1, lat2, lon2):
    """An independent reference: great-circle distance on the same sphere."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    a = (
        math.sin((p2 - p1) / 2) ** 2
        + math.cos(p1) * math.cos(p2) * math.sin(math.radians(lon2 - lon1) / 2) ** 2
    )
    return 2 * geo.EARTH_R_M * math.asin(math.sqrt(a))


@pytest.mark.parametrize("north, east", [(0.0, 0.0), (1500.0, 0.0), (0.0, -2500.0), (-800, 2100)])
def test_north_east_is_the_inverse_of_offset(north, east):
    lat, lon = geo.offset(*HOME, north, east)
    n, e = geo.north_east_m(*HOME, lat, lon)
    assert abs(n - north) < 1e-6 and abs(e - east) < 1e-6, (n, e)
    assert abs(geo.distance_m(*HOME, lat, lon) - math.hypot(north, east)) < 1e-6


def test_distance_agrees_with_the_great_circle_over_a_few_km():
    for north, east in [(3000.0, 0.0), (0.0, 3000.0), (2000.0, -2000.0)]:
        lat, lon = geo.offset(*HOME, north, east)
        d = geo.distance_m(*HOME, lat, lon)
        assert abs(d - haversine_m(*HOME, lat, lon)) < 0.5, (north, east, d)


def test_wpl_round_trip_keeps_the_mission(tmp_path):
    items = mav.mission_ahead(*HOME, course_rad=0.3, rel_alt_m=120.0)
    path = tmp_path / "m.txt"
    wpl.save(str(path), items)
    assert path.read_text().splitlines()[0] == "QGC WPL 110"
    got = wpl.load(str(path))
    assert len(got) == len(items)
    for a, b in zip(items, got, strict=True):
        # Degrees with six decimals: within 0.5e-6 deg (5 units of 1e-7).
        assert abs(a.x - b.x) <= 5 and abs(a.y - b.y) <= 5, (a, b)
        b.x, b.y = a.x, a.y
        # The _INT frame is written as its float counterpart.
        assert b.frame == wpl.FLOAT_FRAME.get(a.frame, a.frame)
        b.frame = a.frame
        assert a.same_as(b), (a, b)


def test_wpl_reads_a_file_as_ground_stations_write_it(tmp_path):
    path = tmp_path / "qgc.txt"
    path.write_text(
        "QGC WPL 110\n"
        "0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.0\t1\n"
        "1\t0\t3\t16\t0\t60\t0\tnan\t47.402742\t8.545594\t120.0\t1\n"
        "2\t0\t2\t178\t0\t45\t-1\t0\t0\t0\t0\t1\n"
    )
    got = wpl.load(str(path))
    assert [it.command for it in got] == [
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_DO_CHANGE_SPEED,
    ]
    assert [it.frame for it in got] == [0, 3, 2]
    wp = got[1]
    assert (wp.x, wp.y, wp.z) == (474027420, 85455940, 120.0)
    assert wp.params[1] == 60.0 and math.isnan(wp.params[3])
    assert got[2].params == (0.0, 45.0, -1.0, 0.0)
    assert isinstance(wp, Item)


def test_wpl_refuses_another_format(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("QGC WPL 999\n")
    with pytest.raises(mavwp.MAVWPError):
        wpl.load(str(path))
