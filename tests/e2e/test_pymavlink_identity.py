"""pymavlink against `ndscd up`: identity, AUTOPILOT_VERSION, SYS_STATUS and streams, what
QGroundControl asks on connect, the wall-clock heartbeat, both links at once, the .tlog.

Each test starts its own daemon (fixture `flying`, --speed 20); waits that concern the flight
are bounded in the vehicle's simulated time (time_boot_ms), with a wall-clock safety net.
"""

import itertools
import time

import pytest

from helpers import wall_for
from ndsc_tools import mav
from ndsc_tools.mav import mavlink, mavutil


@pytest.mark.timeout(60)
def test_heartbeat_and_identity(flying):
    v = flying
    hbs = []
    while len(hbs) < 5:
        hb = v.wait_type(
            "HEARTBEAT", 5.0, cond=lambda m: m.get_srcComponent() == mav.VEHICLE_COMPID
        )
        assert hb is not None, f"heartbeats stopped after {len(hbs)}"
        hbs.append(hb)
    for hb in hbs:
        assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
        assert hb.type == mavlink.MAV_TYPE_FIXED_WING, hb
        assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4, hb
        assert hb.get_msgbuf()[0] == 0xFD, "heartbeat is not a MAVLink 2 frame"
        assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, hb
        name = mavutil.mode_string_v10(hb)
        assert name not in ("READY", "UNKNOWN"), (name, hex(hb.custom_mode))
        # The helix of `up` is flown in OFFBOARD (the scenario's built-in trajectory).
        assert name == "OFFBOARD", (name, hex(hb.custom_mode))
        assert hb.custom_mode == mav.px4_custom_mode(mav.PX4_MAIN_OFFBOARD), hex(hb.custom_mode)

    # AUTOPILOT_VERSION on MAV_CMD_REQUEST_MESSAGE, as QGroundControl asks for it on connect.
    ack = v.request_message(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack is not None, "no COMMAND_ACK for REQUEST_MESSAGE(AUTOPILOT_VERSION)"
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert ack.get_srcComponent() == 1, ack
    av = v.last.get("AUTOPILOT_VERSION") or v.wait_type("AUTOPILOT_VERSION", 3.0)
    assert av is not None, "AUTOPILOT_VERSION did not follow the ACCEPTED ack"
    need = (
        mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    )
    assert av.capabilities & need == need, hex(av.capabilities)
    # PX4 encodes major.minor.patch in the top three bytes; QGC warns below 1.4.1.
    assert (av.flight_sw_version >> 8) >= (1 << 16 | 4 << 8 | 1), hex(av.flight_sw_version)

    # Anything the vehicle does not do is answered UNSUPPORTED at once, never with silence.
    ack = v.command_long(mavlink.MAV_CMD_DO_SET_SERVO, (1, 1500), wall_s=3.0)
    assert ack is not None, "no COMMAND_ACK for an unsupported command (DO_SET_SERVO)"
    assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED, ack


# The streams ndscd sends (STATUSTEXT aside: it is sent when there is something to say).
STREAMS = [
    "SYS_STATUS",
    "EXTENDED_SYS_STATE",
    "HOME_POSITION",
    "GLOBAL_POSITION_INT",
    "GPS_RAW_INT",
    "LOCAL_POSITION_NED",
    "ATTITUDE",
    "ATTITUDE_QUATERNION",
    "VFR_HUD",
    "NAV_CONTROLLER_OUTPUT",
    "ATTITUDE_TARGET",
    "POSITION_TARGET_GLOBAL_INT",
    "SERVO_OUTPUT_RAW",
    "MISSION_CURRENT",
    "BATTERY_STATUS",
    "WIND_COV",
    "ALTITUDE",
]


@pytest.mark.timeout(120)
def test_sys_status_and_streams(flying):
    v = flying
    seen = {}

    v1 = []

    def on(m):
        seen[m.get_type()] = seen.get(m.get_type(), 0) + 1
        if m.get_msgbuf()[0] != 0xFD:
            v1.append(m.get_type())
        return False

    v.wait_sim_time()
    v.wait(on, wall_s=wall_for(10.0), sim_s=10.0)
    # QGC drops non-heartbeat MAVLink 1 traffic.
    assert not v1, f"MAVLink 1 frames: {sorted(set(v1))}"
    missing = [t for t in STREAMS if t not in seen]
    assert not missing, f"not streamed within 10 s simulated: {missing} (seen {sorted(seen)})"
    # The controller's own figures (hypersurface s, errors, filter error rate).
    assert "NAMED_VALUE_FLOAT" in seen or "DEBUG_FLOAT_ARRAY" in seen, sorted(seen)

    ss = v.last["SYS_STATUS"]
    # MAVSDK: global position ok needs the GPS bit in present, enabled and health; armable needs
    # PREARM_CHECK health. MAVProxy: "fence breach" unless the geofence bit is healthy.
    gps = mavlink.MAV_SYS_STATUS_SENSOR_GPS
    assert ss.onboard_control_sensors_present & gps, hex(ss.onboard_control_sensors_present)
    assert ss.onboard_control_sensors_enabled & gps, hex(ss.onboard_control_sensors_enabled)
    assert ss.onboard_control_sensors_health & gps, hex(ss.onboard_control_sensors_health)
    # MAVProxy's fence module starts "healthy" and says "fence breach" on the first SYS_STATUS
    # whose health lacks the bit (MAVProxy/modules/mavproxy_fenceitem_protocol.py).
    assert ss.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE, hex(
        ss.onboard_control_sensors_health
    )
    assert ss.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK, hex(
        ss.onboard_control_sensors_health
    )

    # SET_MESSAGE_INTERVAL in the vehicle's time: ATTITUDE at 2 Hz gives 20 +- 1 in 10 s.
    ack = v.command_long(
        mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (mavlink.MAVLINK_MSG_ID_ATTITUDE, 500000)
    )
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    # Let one interval pass so the old rate is flushed out, then count.
    v.wait(lambda m: False, wall_s=wall_for(1.0), sim_s=1.0)
    times = []

    def att(m):
        if m.get_type() == "ATTITUDE":
            times.append(m.time_boot_ms)
        return False

    v.wait(att, wall_s=wall_for(10.0), sim_s=10.0)
    assert 19 <= len(times) <= 21, f"{len(times)} ATTITUDE in 10 s simulated at 2 Hz"


@pytest.mark.timeout(60)
def test_qgc_connect_requests_are_answered(flying):
    v = flying
    # Every REQUEST_MESSAGE QGC sends on connect needs a quick COMMAND_ACK (UNSUPPORTED is fine;
    # silence costs it retries and seconds).
    asks = [
        (mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0),
        (mavlink.MAVLINK_MSG_ID_AVAILABLE_MODES, 1),
        (397, 0),  # COMPONENT_METADATA (not in pymavlink 2.4.50's dialects)
        (395, 0),  # COMPONENT_INFORMATION (ditto)
        (mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, 0),
        (mavlink.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION, 0),
        (mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0),
    ]
    for msg_id, p2 in asks:
        ack = v.command_long(
            mavlink.MAV_CMD_REQUEST_MESSAGE, (msg_id, p2), target_component=1, wall_s=1.0
        )
        assert ack is not None, f"no COMMAND_ACK within 1 s for REQUEST_MESSAGE({msg_id})"
        assert ack.get_srcComponent() == 1, ack
    for msg_id in (mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, mavlink.MAVLINK_MSG_ID_HOME_POSITION):
        ack = v.request_message(msg_id)
        assert ack.result == mavlink.MAV_RESULT_ACCEPTED, (msg_id, ack)

    # The PX4 parameters QGC's setup pages read, with honest values for a simulated aircraft.
    need = {
        "SYS_AUTOSTART",
        "SYS_AUTOCONFIG",
        "CAL_GYRO0_ID",
        "CAL_ACC0_ID",
        "SYS_HAS_MAG",
        "COM_RC_IN_MODE",
    } | {f"COM_FLTMODE{i}" for i in range(1, 7)}
    vals = {n: v.read_param(n) for n in sorted(need)}
    missing = [n for n, x in vals.items() if x is None]
    assert not missing, f"QGC would say 'Parameters are missing': {missing}"
    assert vals["CAL_GYRO0_ID"][0] != 0 and vals["CAL_ACC0_ID"][0] != 0, vals
    if vals["SYS_HAS_MAG"][0] != 0:
        mag = v.read_param("CAL_MAG0_ID")
        assert mag is not None and mag[0] != 0, mag
    if vals["COM_RC_IN_MODE"][0] != 1:
        for n in ("RC_MAP_ROLL", "RC_MAP_PITCH", "RC_MAP_YAW", "RC_MAP_THROTTLE"):
            assert v.read_param(n) is not None, n

    # Fence and rally downloads are asked for only if the capability bits say so; if they do,
    # they must be answered.
    av = v.last["AUTOPILOT_VERSION"]
    for bit, mtype in (
        (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE, 1),
        (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY, 2),
    ):
        if av.capabilities & bit:
            v.m.mav.mission_request_list_send(1, 1, mtype)
            got = v.wait_type(
                ("MISSION_COUNT", "MISSION_ACK"),
                1.5,
                cond=lambda m, t=mtype: getattr(m, "mission_type", 0) == t,
            )
            assert got is not None, f"mission_type {mtype} advertised but not answered"

    # PING is answered (to us).
    v.m.mav.ping_send(123456, 7, 0, 0)
    pong = v.wait_type("PING", 2.0, cond=lambda m: m.seq == 7)
    assert pong is not None and pong.target_system == 255, pong

    # A command for another system is not ours: no ACK.
    v.m.mav.command_long_send(42, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    stray = v.wait_type(
        "COMMAND_ACK", 1.0, cond=lambda a: a.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    )
    assert stray is None, stray


@pytest.mark.timeout(60)
def test_heartbeat_on_the_wall_clock_at_low_speed(ndscd_factory, vehicle_factory):
    """At --speed 0.25 a heartbeat per simulated second is one per 4 wall seconds; ground tools
    time links out on the wall clock (MAVSDK 3 s, QGC 3.5 s), so ndscd sends at least one per
    wall second as well."""

    v = vehicle_factory()
    ndscd_factory(v.local_port(), speed=0.25)
    assert v.wait_heartbeat() is not None
    stamps = []
    end = time.monotonic() + 6.0
    while time.monotonic() < end:
        hb = v.wait_type("HEARTBEAT", 1.0, cond=lambda m: m.get_srcComponent() == 1)
        if hb is not None:
            stamps.append(time.monotonic())
    gaps = [b - a for a, b in itertools.pairwise(stamps)]
    assert len(stamps) >= 4 and max(gaps) < 2.0, (len(stamps), [round(g, 2) for g in gaps])


@pytest.mark.timeout(60)
def test_gcs_and_api_links_at_once(ndscd_factory, vehicle_factory):
    """A ground station on the GCS link and a script on the API link at the same time: both see
    the vehicle, and a mode change made on one shows on the other."""
    gcs = vehicle_factory()
    api = vehicle_factory()
    ndscd_factory(gcs.local_port(), api_remote_port=api.local_port())
    assert gcs.wait_heartbeat() is not None, "no heartbeat on the GCS link"
    assert api.wait_heartbeat() is not None, "no heartbeat on the API link"
    ack = api.set_mode_px4(mav.PX4_MAIN_AUTO, mav.PX4_SUB_LOITER)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    assert gcs.wait_mode("LOITER", wall_s=2.0) is not None, gcs.mode()
    assert gcs.read_param("NAV_ACC_RAD") == api.read_param("NAV_ACC_RAD")


@pytest.mark.timeout(60)
def test_tlog_readable_by_pymavlink(ndscd_factory, vehicle_factory):
    """The run's .tlog opens with pymavlink (mavlogdump's reader) and holds the flight."""
    v = vehicle_factory()
    d = ndscd_factory(v.local_port())
    assert v.wait_heartbeat() is not None
    v.wait(lambda m: False, wall_s=wall_for(20.0), sim_s=20.0)
    d.stop()
    logs = sorted((d.out_path.parent / "logs").glob("*.tlog"))
    assert logs, f"no .tlog in {d.out_path.parent / 'logs'}"
    mlog = mavutil.mavlink_connection(str(logs[-1]))
    counts = {}
    stamps = []
    while True:
        m = mlog.recv_match()
        if m is None:
            break
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        stamps.append(m._timestamp)
    assert counts, "empty tlog"
    assert "BAD_DATA" not in counts, counts
    assert stamps == sorted(stamps), "tlog timestamps go backwards"
    assert sum(counts.values()) > 100, counts
