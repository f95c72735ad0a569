"""QGC WPL 110 mission files (the text format of QGroundControl, Mission Planner and MAVProxy's
`wp load`/`wp save`), read and written by pymavlink's own `mavwp.MAVWPLoader`.

Each line is `seq current frame command param1 param2 param3 param4 x y z autocontinue`, with x
and y in degrees (MISSION_ITEM's float form, written with six decimals, about 0.1 m); here they
become `mav.Item`s (x, y in degrees * 1e7, as MISSION_ITEM_INT carries them) and back. The
file keeps the float frames, as QGroundControl and MAVProxy write it: an item in an `_INT`
frame is saved in its float counterpart (GLOBAL_RELATIVE_ALT_INT as GLOBAL_RELATIVE_ALT, ...).

The home line: QGroundControl and Mission Planner write the home position as the first line,
seq 0, and number the mission from 1 (DO_JUMP targets too). `load` skips such a line and moves
the jump targets down by one, exactly as `ndscd up --mission` / `batch --mission` read the file;
a file whose first line has seq 1 (no home line) keeps every item. `save` writes that layout: a
home line when the home position is given, else the items from seq 1 and no home line, so both
readers get the mission back whole.
"""

from __future__ import annotations

import dataclasses
import math

from pymavlink import mavwp

from .mav import Item, mavlink

# MISSION_ITEM_INT frames and the MISSION_ITEM frames a WPL file uses for them.
FLOAT_FRAME = {
    mavlink.MAV_FRAME_GLOBAL_INT: mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}


def items_from_loader(wp: mavwp.MAVWPLoader) -> list[Item]:
    """The loader's mission items as `Item`s, in file order."""
    out = []
    for i in range(wp.count()):
        w = wp.wp(i)
        out.append(
            Item(
                command=w.command,
                frame=w.frame,
                params=(w.param1, w.param2, w.param3, w.param4),
                x=round(w.x * 1e7),
                y=round(w.y * 1e7),
                z=w.z,
                autocontinue=w.autocontinue,
            )
        )
    return out


def first_seq(path: str) -> int | None:
    """The seq column of the file's first item line (None: no item line, or not a number)."""
    with open(path) as f:
        lines = f.read().splitlines()[1:]
    for line in lines:
        cols = line.split()
        if cols and not cols[0].startswith("#"):
            try:
                return int(cols[0])
            except ValueError:
                return None
    return None


def _jumps_moved(items: list[Item], by: int) -> list[Item]:
    """`items` with every whole DO_JUMP target moved by `by`."""
    out = []
    for it in items:
        t = it.params[0]
        if it.command == mavlink.MAV_CMD_DO_JUMP and math.isfinite(t) and t == int(t):
            it = dataclasses.replace(it, params=(t + by, *it.params[1:]))
        out.append(it)
    return out


def load(path: str) -> list[Item]:
    """The mission of a QGC WPL file, its home line skipped (module doc); mavwp raises
    MAVWPError for another format or a bad line, ValueError here for a DO_JUMP to the home
    line."""
    wp = mavwp.MAVWPLoader()
    wp.load(path)
    items = items_from_loader(wp)
    if not items or first_seq(path) != 0:
        return items
    items = items[1:]
    if any(it.command == mavlink.MAV_CMD_DO_JUMP and it.params[0] < 1 for it in items):
        raise ValueError(f"{path}: DO_JUMP to the home line (item 0)")
    return _jumps_moved(items, -1)


def _mission_item(it: Item, current: int = 0) -> mavlink.MAVLink_mission_item_message:
    """`it` as a MISSION_ITEM (float frame, degrees); its seq is the loader's to set."""
    return mavlink.MAVLink_mission_item_message(
        0,
        0,
        0,
        FLOAT_FRAME.get(it.frame, it.frame),
        it.command,
        current,
        it.autocontinue,
        *it.params,
        it.x / 1e7,
        it.y / 1e7,
        it.z,
        mavlink.MAV_MISSION_TYPE_MISSION,
    )


def loader_from_items(
    items: list[Item], home: tuple[float, float, float] | None = None
) -> mavwp.MAVWPLoader:
    """A mavwp loader holding `items` as MISSION_ITEMs numbered from 1 (none current, float
    frames), after a home line at seq 0 (lat, lon [deg], altitude AMSL [m]) when `home` is
    given, its DO_JUMP targets then counting home as 0."""
    wp = mavwp.MAVWPLoader()
    if home is not None:
        lat, lon, alt = home
        h = Item(
            mavlink.MAV_CMD_NAV_WAYPOINT,
            mavlink.MAV_FRAME_GLOBAL,
            x=round(lat * 1e7),
            y=round(lon * 1e7),
            z=alt,
        )
        wp.add(_mission_item(h, current=1))
        items = _jumps_moved(items, +1)
    for it in items:
        wp.add(_mission_item(it))
    if home is None:
        for w in wp.wpoints:
            w.seq += 1
    return wp


def save(path: str, items: list[Item], home: tuple[float, float, float] | None = None) -> None:
    """Writes `items` as a QGC WPL 110 file, with a home line when `home` (lat, lon [deg],
    altitude AMSL [m]) is given (module doc)."""
    loader_from_items(items, home).save(path)
