"""Small pymavlink helpers for talking to ndscd (or any PX4-dialect vehicle) from a script.

The example scripts in tools/examples (params_pymavlink.py, mission_pymavlink.py) and the
end-to-end tests (tests/e2e) use these functions; copy them into your own scripts freely.

What they assume about the vehicle is what PX4 does, and what ndscd does (docs/GROUND_TOOLS.md):
- HEARTBEAT from system 1, component 1, MAV_AUTOPILOT_PX4; PX4 custom modes,
  custom_mode = main_mode << 16 | sub_mode << 24 (pymavlink's `mode_string_v10` decodes them);
- parameters in the bytewise encoding (an INT32 parameter's four bytes travel in param_value's
  float, see `decode_param_value`);
- the mission protocol with MISSION_ITEM_INT (the vehicle asks with MISSION_REQUEST_INT).

Every wait here is bounded. Waits that belong to the flight are measured in the vehicle's time
(`time_boot_ms` of its messages): under `ndscd up --speed N` the vehicle's clock runs N times
faster than the wall, and a script that waits "60 s of flight" should not care about N.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

# MAVLink 2 and the common dialect are selected in the package's __init__.
from pymavlink import mavutil

from .geo import offset

mavlink = mavutil.mavlink

# PX4 main modes and AUTO sub modes (PX4 src/modules/commander/px4_custom_mode.h; pymavlink
# mavutil.PX4_CUSTOM_*).
PX4_MAIN_AUTO = mavutil.PX4_CUSTOM_MAIN_MODE_AUTO
PX4_MAIN_OFFBOARD = mavutil.PX4_CUSTOM_MAIN_MODE_OFFBOARD
PX4_SUB_READY = mavutil.PX4_CUSTOM_SUB_MODE_AUTO_READY
PX4_SUB_TAKEOFF = mavutil.PX4_CUSTOM_SUB_MODE_AUTO_TAKEOFF
PX4_SUB_LOITER = mavutil.PX4_CUSTOM_SUB_MODE_AUTO_LOITER
PX4_SUB_MISSION = mavutil.PX4_CUSTOM_SUB_MODE_AUTO_MISSION
PX4_SUB_RTL = mavutil.PX4_CUSTOM_SUB_MODE_AUTO_RTL

VEHICLE_SYSID = 1
VEHICLE_COMPID = 1

# Messages whose time_boot_ms is the vehicle's clock.
_TIMED = ("ATTITUDE", "GLOBAL_POSITION_INT", "SYSTEM_TIME", "LOCAL_POSITION_NED", "VFR_HUD")


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode for a main mode and sub mode."""
    return (main << 16) | (sub << 24)


def px4_main_sub(custom_mode: int) -> tuple[int, int]:
    """(main, sub) of a PX4 custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def f32(x: float) -> float:
    """x rounded to IEEE float32, as it travels in a MAVLink float field."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def decode_param_value(value: float, param_type: int) -> float:
    """The value of a PARAM_VALUE in the bytewise encoding (PX4, ndscd): integer types carry
    their bytes in the float field, REAL32 is the float itself."""
    raw = struct.pack("<f", value)
    if param_type in (mavlink.MAV_PARAM_TYPE_INT32,):
        return struct.unpack("<i", raw)[0]
    if param_type == mavlink.MAV_PARAM_TYPE_UINT32:
        return struct.unpack("<I", raw)[0]
    if param_type == mavlink.MAV_PARAM_TYPE_INT16:
        return struct.unpack("<h", raw[:2])[0]
    if param_type == mavlink.MAV_PARAM_TYPE_UINT16:
        return struct.unpack("<H", raw[:2])[0]
    if param_type == mavlink.MAV_PARAM_TYPE_INT8:
        return struct.unpack("<b", raw[:1])[0]
    if param_type == mavlink.MAV_PARAM_TYPE_UINT8:
        return struct.unpack("<B", raw[:1])[0]
    return value


def encode_param_value(value: float, param_type: int) -> float:
    """The float to put in PARAM_SET's param_value for the bytewise encoding."""
    if param_type == mavlink.MAV_PARAM_TYPE_REAL32:
        return float(value)
    fmt = {
        mavlink.MAV_PARAM_TYPE_INT32: "<i",
        mavlink.MAV_PARAM_TYPE_UINT32: "<I",
        mavlink.MAV_PARAM_TYPE_INT16: "<hxx",
        mavlink.MAV_PARAM_TYPE_UINT16: "<Hxx",
        mavlink.MAV_PARAM_TYPE_INT8: "<bxxx",
        mavlink.MAV_PARAM_TYPE_UINT8: "<Bxxx",
    }[param_type]
    return struct.unpack("<f", struct.pack(fmt, int(value)))[0]


def param_name(msg) -> str:
    """param_id of a PARAM_VALUE as a str (pymavlink gives str or bytes by version)."""
    pid = msg.param_id
    if isinstance(pid, bytes):
        pid = pid.decode("ascii", "replace")
    return pid.rstrip("\x00")


def statustext(msg) -> str:
    t = msg.text
    if isinstance(t, bytes):
        t = t.decode("utf-8", "replace")
    return t.rstrip("\x00")


def connect(url: str, sysid: int | None = None, wall_s: float = 10.0) -> Vehicle | None:
    """A Vehicle on `url` once its heartbeat is heard: system `sysid`, or (None) the first
    autopilot heard, as MAVSDK's `first_autopilot` picks one (a fleet's GCS link carries systems
    1..N, each API link its own). None when no such heartbeat comes within `wall_s`."""
    m = mavutil.mavlink_connection(url, source_system=255, source_component=190, dialect="common")
    end = time.monotonic() + wall_s
    while sysid is None and time.monotonic() < end:
        hb = m.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
        if (
            hb is not None
            and hb.get_srcComponent() == VEHICLE_COMPID
            and hb.type != mavlink.MAV_TYPE_GCS
        ):
            sysid = hb.get_srcSystem()
    if sysid is None:
        m.close()
        return None
    v = Vehicle(None, sysid=sysid, conn=m)
    if v.wait_heartbeat(max(0.0, end - time.monotonic())) is None:
        m.close()
        return None
    return v


class Vehicle:
    """A pymavlink connection to one vehicle plus its clock and the last message of each type.

    `url` is any pymavlink connection string, e.g. "udpin:0.0.0.0:14550" (listen where ndscd and
    PX4 send their GCS telemetry).
    """

    def __init__(
        self,
        url: str | None,
        source_system: int = 255,
        source_component: int = 190,
        sysid: int = VEHICLE_SYSID,
        conn=None,
    ):
        """`sysid`: the vehicle's system id (one of a fleet: `ndscd up --vehicles N` serves
        1..N on one GCS link). `conn`: an open pymavlink connection to share (another Vehicle's
        `m`, for the fleet's other vehicles on the same link) instead of opening `url`."""
        self.sysid = sysid
        self.m = conn or mavutil.mavlink_connection(
            url, source_system=source_system, source_component=source_component, dialect="common"
        )
        self.sim_ms: int | None = None  # latest time_boot_ms seen
        self.last: dict[str, object] = {}
        self.statustexts: list[tuple[int, str]] = []  # (severity, text), in arrival order
        self.heartbeats = 0
        # Every MISSION_ITEM_REACHED seen, whichever wait received it: (time_boot_ms, seq,
        # the last GLOBAL_POSITION_INT before it).
        self.reached: list[tuple[int | None, int, object]] = []
        self.modes: list[str] = []  # mode of every vehicle heartbeat, in order

    # -- receiving -----------------------------------------------------------------------------

    def local_port(self) -> int:
        """The UDP port this connection is bound to (for udpin:127.0.0.1:0)."""
        return self.m.port.getsockname()[1]

    def _note(self, msg) -> None:
        t = msg.get_type()
        if t == "BAD_DATA":
            return
        if msg.get_srcSystem() != self.sysid:
            return
        self.last[t] = msg
        if t in _TIMED and hasattr(msg, "time_boot_ms"):
            ms = int(msg.time_boot_ms)
            if self.sim_ms is None or ms > self.sim_ms:
                self.sim_ms = ms
        if t == "STATUSTEXT":
            self.statustexts.append((msg.severity, statustext(msg)))
        if t == "HEARTBEAT" and msg.get_srcComponent() == VEHICLE_COMPID:
            self.heartbeats += 1
            self.modes.append(mavutil.mode_string_v10(msg))
        if t == "MISSION_ITEM_REACHED":
            self.reached.append((self.sim_ms, msg.seq, self.last.get("GLOBAL_POSITION_INT")))

    def recv(self, timeout_s: float = 0.1):
        """One message from the vehicle (its system id), or None after timeout_s of wall time."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.m.recv_match(blocking=True, timeout=min(left, 0.05))
            if msg is None:
                continue
            if msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != self.sysid:
                continue
            self._note(msg)
            return msg

    def wait(
        self,
        match: Callable[[object], bool],
        wall_s: float,
        sim_s: float | None = None,
        silence_s: float = 10.0,
    ):
        """The first message for which match(msg) is true, or None when `sim_s` of vehicle time
        (if given) have passed, the vehicle has been silent for `silence_s` of wall time, or
        `wall_s` of wall time (always: a safety net for a vehicle that talks but whose clock
        stands still) have passed. A slow machine slows the vehicle's clock, not the verdict."""
        wall_end = time.monotonic() + wall_s
        sim_start = self.sim_ms
        heard = time.monotonic()
        while time.monotonic() < wall_end:
            msg = self.recv(0.1)
            now = time.monotonic()
            if msg is None:
                if now - heard > silence_s:
                    return None
                continue
            heard = now
            if match(msg):
                return msg
            if sim_s is not None and self.sim_ms is not None:
                if sim_start is None:
                    sim_start = self.sim_ms
                elif self.sim_ms - sim_start > sim_s * 1000.0:
                    return None
        return None

    def wait_type(self, types, wall_s: float, sim_s: float | None = None, cond=None):
        if isinstance(types, str):
            types = (types,)
        return self.wait(
            lambda m: m.get_type() in types and (cond is None or cond(m)), wall_s, sim_s
        )

    def wait_heartbeat(self, wall_s: float = 10.0):
        """The vehicle's heartbeat (its system id, component 1); sets pymavlink's targets."""
        hb = self.wait_type(
            "HEARTBEAT", wall_s, cond=lambda m: m.get_srcComponent() == VEHICLE_COMPID
        )
        if hb is not None:
            self.m.target_system = hb.get_srcSystem()
            self.m.target_component = hb.get_srcComponent()
        return hb

    def sim_time_s(self) -> float | None:
        return None if self.sim_ms is None else self.sim_ms / 1000.0

    def wait_sim_time(self, wall_s: float = 10.0) -> float:
        """Receives until the vehicle's clock is known; returns it [s]."""
        end = time.monotonic() + wall_s
        while self.sim_ms is None and time.monotonic() < end:
            self.recv(0.1)
        if self.sim_ms is None:
            raise TimeoutError("no time_boot_ms from the vehicle")
        return self.sim_ms / 1000.0

    def mode(self) -> str | None:
        """The vehicle's mode as pymavlink names it (from the last heartbeat)."""
        hb = self.last.get("HEARTBEAT")
        return None if hb is None else mavutil.mode_string_v10(hb)

    def armed(self) -> bool:
        hb = self.last.get("HEARTBEAT")
        return bool(hb is not None and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    # -- commands ------------------------------------------------------------------------------

    def command_long(
        self, command: int, params=(0, 0, 0, 0, 0, 0, 0), target_component=0, wall_s: float = 3.0
    ):
        """Sends COMMAND_LONG (to component 0 by default, like pymavlink) and returns the
        COMMAND_ACK for it, or None."""
        p = list(params) + [0] * (7 - len(params))
        self.m.mav.command_long_send(self.sysid, target_component, command, 0, *p)
        return self.wait_type("COMMAND_ACK", wall_s, cond=lambda a: a.command == command)

    def set_mode_px4(self, main: int, sub: int = 0, wall_s: float = 3.0):
        """MAV_CMD_DO_SET_MODE with PX4's encoding (param1 base mode flags, param2 main, param3
        sub); returns the COMMAND_ACK."""
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed():
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return self.command_long(mavlink.MAV_CMD_DO_SET_MODE, (base, main, sub), wall_s=wall_s)

    def wait_mode(self, name: str, wall_s: float = 5.0):
        """The first heartbeat showing mode `name` (pymavlink's PX4 names: MISSION, RTL, ...)."""
        return self.wait_type(
            "HEARTBEAT",
            wall_s,
            cond=lambda m: (
                m.get_srcComponent() == VEHICLE_COMPID and mavutil.mode_string_v10(m) == name
            ),
        )

    def arm(self, wall_s: float = 3.0):
        return self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,), wall_s=wall_s)

    def request_message(self, msg_id: int, wall_s: float = 3.0):
        return self.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, (msg_id,), wall_s=wall_s)

    def home(self, wall_s: float = 5.0):
        """HOME_POSITION (asked for with REQUEST_MESSAGE if it has not been streamed yet)."""
        if "HOME_POSITION" in self.last:
            return self.last["HOME_POSITION"]
        self.m.mav.command_long_send(
            self.sysid,
            0,
            mavlink.MAV_CMD_REQUEST_MESSAGE,
            0,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION,
            0,
            0,
            0,
            0,
            0,
            0,
        )
        return self.wait_type("HOME_POSITION", wall_s)

    # -- parameters ----------------------------------------------------------------------------

    def download_params(self, wall_s: float = 30.0, rerequest: bool = True) -> ParamDownload:
        """PARAM_REQUEST_LIST, then (if `rerequest`) PARAM_REQUEST_READ by index for whatever is
        still missing after a quiet gap, like QGroundControl."""
        dl = ParamDownload()
        self.m.mav.param_request_list_send(self.sysid, 0)
        end = time.monotonic() + wall_s
        last_rx = time.monotonic()
        while time.monotonic() < end:
            msg = self.recv(0.1)
            if msg is not None and msg.get_type() == "PARAM_VALUE":
                dl.add(msg)
                last_rx = time.monotonic()
                if dl.complete():
                    return dl
            elif dl.count is not None and time.monotonic() - last_rx > 1.0:
                if not rerequest:
                    return dl
                for i in dl.missing()[:20]:
                    dl.rerequested += 1
                    self.m.mav.param_request_read_send(self.sysid, 0, b"", i)
                last_rx = time.monotonic()
        return dl

    def read_param(self, name: str, wall_s: float = 3.0):
        """PARAM_REQUEST_READ by name; returns (value, type) decoded bytewise, or None."""
        self.m.mav.param_request_read_send(self.sysid, 0, name.encode(), -1)
        msg = self.wait_type("PARAM_VALUE", wall_s, cond=lambda m: param_name(m) == name)
        if msg is None:
            return None
        return decode_param_value(msg.param_value, msg.param_type), msg.param_type

    def set_param(self, name: str, value: float, param_type: int, wall_s: float = 3.0):
        """PARAM_SET (bytewise) and the echoed PARAM_VALUE: returns (value, type) as echoed, or
        None if nothing came back. A refused value is echoed as the old one."""
        self.m.mav.param_set_send(
            self.sysid, 0, name.encode(), encode_param_value(value, param_type), param_type
        )
        msg = self.wait_type("PARAM_VALUE", wall_s, cond=lambda m: param_name(m) == name)
        if msg is None:
            return None
        return decode_param_value(msg.param_value, msg.param_type), msg.param_type

    # -- missions ------------------------------------------------------------------------------

    def upload_mission(
        self, items: list[Item], wall_s: float = 10.0, mission_type: int = 0
    ) -> UploadResult:
        """MISSION_COUNT, then one MISSION_ITEM_INT per request, until MISSION_ACK; of
        `mission_type` (0 mission, 1 fence, 2 rally)."""
        res = UploadResult()
        self.m.mav.mission_count_send(self.sysid, VEHICLE_COMPID, len(items), mission_type)
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            msg = self.recv(0.1)
            if msg is None:
                continue
            t = msg.get_type()
            if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                if getattr(msg, "mission_type", 0) != mission_type:
                    continue
                res.requests.append((t, msg.seq))
                if 0 <= msg.seq < len(items):
                    items[msg.seq].send(self.m, msg.seq, mission_type, self.sysid)
            elif t == "MISSION_ACK" and getattr(msg, "mission_type", 0) == mission_type:
                res.ack = msg.type
                return res
        return res

    def download_mission(self, wall_s: float = 10.0, mission_type: int = 0) -> list[Item] | None:
        """MISSION_REQUEST_LIST, then MISSION_REQUEST_INT for each item; None on a timeout."""
        mt = mission_type
        self.m.mav.mission_request_list_send(self.sysid, VEHICLE_COMPID, mt)
        cnt = self.wait_type(
            "MISSION_COUNT", 3.0, cond=lambda m: getattr(m, "mission_type", 0) == mt
        )
        if cnt is None:
            return None
        out: list[Item] = []
        end = time.monotonic() + wall_s
        for seq in range(cnt.count):
            got = None
            while got is None and time.monotonic() < end:
                self.m.mav.mission_request_int_send(self.sysid, VEHICLE_COMPID, seq, mt)
                got = self.wait_type(
                    "MISSION_ITEM_INT",
                    0.5,
                    cond=lambda m, s=seq: m.seq == s and getattr(m, "mission_type", 0) == mt,
                )
            if got is None:
                return None
            out.append(Item.from_msg(got))
        self.m.mav.mission_ack_send(self.sysid, VEHICLE_COMPID, 0, mt)
        return out


@dataclass
class ParamDownload:
    count: int | None = None
    by_index: dict[int, tuple[str, float, int]] = field(default_factory=dict)  # name, value, type
    messages: int = 0
    counts_seen: set = field(default_factory=set)
    duplicates: list[int] = field(default_factory=list)
    bad_index: list[int] = field(default_factory=list)
    rerequested: int = 0

    def add(self, msg) -> None:
        self.messages += 1
        self.counts_seen.add(msg.param_count)
        if self.count is None:
            self.count = msg.param_count
        i = msg.param_index
        if not (0 <= i < msg.param_count):
            self.bad_index.append(i)
            return
        if i in self.by_index:
            self.duplicates.append(i)
        self.by_index[i] = (
            param_name(msg),
            decode_param_value(msg.param_value, msg.param_type),
            msg.param_type,
        )

    def missing(self) -> list[int]:
        if self.count is None:
            return []
        return [i for i in range(self.count) if i not in self.by_index]

    def complete(self) -> bool:
        return self.count is not None and len(self.by_index) == self.count

    def values(self) -> dict[str, tuple[float, int]]:
        return {n: (v, t) for (n, v, t) in self.by_index.values()}


@dataclass
class UploadResult:
    ack: int | None = None  # MAV_MISSION_RESULT
    requests: list[tuple[str, int]] = field(default_factory=list)  # (message type, seq)


@dataclass
class Item:
    """One MISSION_ITEM_INT's content (seq aside)."""

    command: int
    frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    x: int = 0  # lat * 1e7
    y: int = 0  # lon * 1e7
    z: float = 0.0
    autocontinue: int = 1

    @staticmethod
    def waypoint(lat_deg: float, lon_deg: float, rel_alt_m: float, acc_radius_m: float = 0.0):
        return Item(
            mavlink.MAV_CMD_NAV_WAYPOINT,
            params=(0.0, acc_radius_m, 0.0, float("nan")),
            x=round(lat_deg * 1e7),
            y=round(lon_deg * 1e7),
            z=rel_alt_m,
        )

    @staticmethod
    def change_speed(airspeed_mps: float):
        # param1 speed type 0 = airspeed, param2 speed, param3 throttle -1 = no change.
        return Item(
            mavlink.MAV_CMD_DO_CHANGE_SPEED,
            frame=mavlink.MAV_FRAME_MISSION,
            params=(0.0, airspeed_mps, -1.0, 0.0),
        )

    @property
    def is_nav(self) -> bool:
        return self.command < mavlink.MAV_CMD_NAV_LAST

    def send(self, m, seq: int, mission_type: int = 0, target_system: int = VEHICLE_SYSID) -> None:
        m.mav.mission_item_int_send(
            target_system,
            VEHICLE_COMPID,
            seq,
            self.frame,
            self.command,
            0,
            self.autocontinue,
            *self.params,
            self.x,
            self.y,
            self.z,
            mission_type,
        )

    @staticmethod
    def from_msg(msg) -> Item:
        return Item(
            msg.command,
            msg.frame,
            (msg.param1, msg.param2, msg.param3, msg.param4),
            msg.x,
            msg.y,
            msg.z,
            msg.autocontinue,
        )

    def same_as(self, other: Item) -> bool:
        """Equal as they travel (float32 fields; NaN equals NaN)."""

        def eq(a, b):
            a, b = f32(a), f32(b)
            return (math.isnan(a) and math.isnan(b)) or a == b

        return (
            self.command == other.command
            and self.frame == other.frame
            and self.x == other.x
            and self.y == other.y
            and eq(self.z, other.z)
            and all(eq(a, b) for a, b in zip(self.params, other.params, strict=True))
            and bool(self.autocontinue) == bool(other.autocontinue)
        )


# -- missions ahead of the aircraft ------------------------------------------------------------


def mission_ahead(
    lat_deg: float,
    lon_deg: float,
    course_rad: float,
    rel_alt_m: float,
    legs_m: Iterable[float] = (800.0, 700.0, 700.0),
    turn_rad: float = math.radians(40.0),
    change_speed_mps: float | None = 45.0,
) -> list[Item]:
    """Waypoints ahead of an aircraft at (lat, lon) flying `course_rad` (from north, clockwise):
    the first leg straight on, each following one turned by `turn_rad` to the right, with a
    DO_CHANGE_SPEED after the first waypoint (if `change_speed_mps`). Gentle turns and legs
    longer than a turn radius keep every waypoint reachable for a fast fixed-wing."""
    items: list[Item] = []
    lat, lon, course = lat_deg, lon_deg, course_rad
    for k, leg in enumerate(legs_m):
        if k > 0:
            course += turn_rad
        lat, lon = offset(lat, lon, leg * math.cos(course), leg * math.sin(course))
        items.append(Item.waypoint(lat, lon, rel_alt_m))
        if k == 0 and change_speed_mps is not None:
            items.append(Item.change_speed(change_speed_mps))
    return items
