"""QGC WPL 110 mission files (the text format of QGroundControl, Mission Planner and MAVProxy's
`wp load`/`wp save`), read and written by pymavlink's own `mavwp.MAVWPLoader`.

Each line is `seq current frame command param1 param2 param3 param4 x y z autocontinue`, with x
and y in degrees (MISSION_ITEM's float form, written with six decimals, about 0.1 m); here they
become `mav.Item`s (x, y in degrees * 1e7, as MISSION_ITEM_INT carries them) and back. The
file keeps the float frames, as QGroundControl and MAVProxy write it: an item in an `_INT`
frame is saved in its float counterpart (GLOBAL_RELATIVE_ALT_INT as GLOBAL_RELATIVE_ALT, ...).
"""

from __future__ import annotations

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


def load(path: str) -> list[Item]:
    """The items of a QGC WPL file (mavwp raises MAVWPError for another format or a bad line)."""
    wp = mavwp.MAVWPLoader()
    wp.load(path)
    return items_from_loader(wp)


def loader_from_items(items: list[Item]) -> mavwp.MAVWPLoader:
    """A mavwp loader holding `items` as MISSION_ITEMs (seq 0.., none current, float frames)."""
    wp = mavwp.MAVWPLoader()
    for seq, it in enumerate(items):
        wp.add(
            mavlink.MAVLink_mission_item_message(
                0,
                0,
                seq,
                FLOAT_FRAME.get(it.frame, it.frame),
                it.command,
                0,
                it.autocontinue,
                *it.params,
                it.x / 1e7,
                it.y / 1e7,
                it.z,
                mavlink.MAV_MISSION_TYPE_MISSION,
            )
        )
    return wp


def save(path: str, items: list[Item]) -> None:
    """Writes `items` as a QGC WPL 110 file."""
    loader_from_items(items).save(path)
