"""The package ndsc_tools on its own, without a vehicle: the geodesy model and QGC WPL files.

Run with the venv's pytest from the repository root (tools/test.sh):
    .venv/bin/python -m pytest -q tests/tools
pymavlink is imported before ndsc_tools here (import order), which the WPL tests depend on the
package handling: it selects MAVLink 2 again whatever was imported first.
"""

import math
from pathlib import Path

import pytest
from pymavlink import mavwp

from ndsc_tools import geo, mav, wpl
from ndsc_tools.mav import Item, mavlink

HOME = (47.397742, 8.545594)  # the simulator's default home
REPO = Path(__file__).resolve().parents[2]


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
    items.append(mav.Item(mavlink.MAV_CMD_DO_JUMP, mavlink.MAV_FRAME_MISSION, (1.0, 2.0, 0, 0)))
    for home in (None, (*HOME, 488.0)):
        path = tmp_path / "m.txt"
        wpl.save(str(path), items, home)
        lines = path.read_text().splitlines()
        assert lines[0] == "QGC WPL 110"
        # With a home: QGroundControl's layout, home at seq 0 and the jump counting it; without,
        # the items from seq 1, so no reader takes the first item for a home line.
        assert lines[1].split("\t")[0] == ("0" if home else "1"), lines[1]
        assert lines[-1].split("\t")[4] == ("2.000000" if home else "1.000000"), lines[-1]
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


def test_wpl_reads_the_bundled_files_as_ndscd_does():
    # The home line is skipped and the DO_JUMP (1, counting home) becomes item 0, as
    # `ndscd --mission` reads them (src/vehicle/mission/plan_file.rs).
    got = wpl.load(str(REPO / "configs" / "missions" / "square.waypoints"))
    assert [it.command for it in got] == [16, 16, 16, 16, 177, 17]
    assert got[4].params[:2] == (0.0, 1.0)
    got = wpl.load(str(REPO / "configs" / "missions" / "runway_landing.waypoints"))
    assert got[0].command == mavlink.MAV_CMD_NAV_TAKEOFF


def test_wpl_reads_a_file_as_ground_stations_write_it(tmp_path):
    path = tmp_path / "qgc.txt"
    path.write_text(
        "QGC WPL 110\n"
        "0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.0\t1\n"
        "1\t0\t3\t16\t0\t60\t0\tnan\t47.402742\t8.545594\t120.0\t1\n"
        "2\t0\t2\t178\t0\t45\t-1\t0\t0\t0\t0\t1\n"
    )
    got = wpl.load(str(path))
    # The home line (seq 0) is not a mission item.
    assert [it.command for it in got] == [
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_DO_CHANGE_SPEED,
    ]
    assert [it.frame for it in got] == [3, 2]
    wp = got[0]
    assert (wp.x, wp.y, wp.z) == (474027420, 85455940, 120.0)
    assert wp.params[1] == 60.0 and math.isnan(wp.params[3])
    assert got[1].params == (0.0, 45.0, -1.0, 0.0)
    assert isinstance(wp, Item)


def test_wpl_refuses_a_jump_to_the_home_line(tmp_path):
    path = tmp_path / "jump.txt"
    path.write_text(
        "QGC WPL 110\n"
        "0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.0\t1\n"
        "1\t0\t3\t16\t0\t0\t0\t0\t47.402742\t8.545594\t120.0\t1\n"
        "2\t0\t2\t177\t0\t1\t0\t0\t0\t0\t0\t1\n"
    )
    with pytest.raises(ValueError, match="home line"):
        wpl.load(str(path))


def test_wpl_refuses_another_format(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("QGC WPL 999\n")
    with pytest.raises(mavwp.MAVWPError):
        wpl.load(str(path))
