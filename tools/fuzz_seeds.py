#!/usr/bin/env python3
"""Seed corpus for the cargo-fuzz targets in fuzz/ (tools/fuzz.sh), from recorded traffic.

  tools/fuzz_seeds.py RUN.tlog [OUT_DIR]      (OUT_DIR default: fuzz/seeds)

RUN.tlog is the `.tlog` of a short run (`ndscd up --speed 0 --duration 5 --log-dir DIR`): the
simulator link's frames as recorded, 8-byte big-endian stamp + one raw frame per record.
Ground-station traffic (what QGroundControl/MAVProxy send: heartbeat, parameter and mission
protocol, commands, mode changes, setpoints) is encoded with pymavlink (the test venv's,
tools/venv.sh) when it is importable. The loaders' seeds are the shipped config files. Only
small files are written (one frame or one tick per seed).
"""

import os
import struct
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def tlog_frames(path):
    """The raw frames of a .tlog (a trailing partial record is ignored)."""
    with open(path, "rb") as f:
        data = f.read()
    i, out = 8, []
    while i + 2 <= len(data):
        stx, n = data[i], data[i + 1]
        if stx == 0xFD:
            signed = i + 3 <= len(data) and data[i + 2] & 1
            total = 10 + n + 2 + (13 if signed else 0)
        elif stx == 0xFE:
            total = 6 + n + 2
        else:
            break
        if i + total > len(data):
            break
        out.append(data[i : i + total])
        i += total + 8
    return out


def msgid(frame):
    return frame[5] if frame[0] == 0xFE else int.from_bytes(frame[7:10], "little")


def ground_frames():
    try:
        from pymavlink.dialects.v20 import common as m
    except ImportError:
        print("pymavlink not importable: no ground-station seeds", file=sys.stderr)
        return []
    mav = m.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.robust_parsing = True
    msgs = [
        m.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
        m.MAVLink_param_request_list_message(1, 1),
        m.MAVLink_param_request_read_message(1, 1, b"FW_AIRSPD_TRIM", -1),
        m.MAVLink_param_set_message(1, 1, b"FW_AIRSPD_TRIM", 52.0, 9),
        m.MAVLink_param_set_message(1, 1, b"COM_DL_LOSS_T", 10.0, 6),
        m.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
        m.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0),
        m.MAVLink_command_long_message(1, 1, 176, 0, 1, 4, 4, 0, 0, 0, 0),
        m.MAVLink_command_int_message(1, 1, 6, 192, 0, 0, -1, 0, 0, 0, 473977420, 85455940, 120),
        m.MAVLink_set_mode_message(1, 1, 0x30000),
        m.MAVLink_mission_request_list_message(1, 1, 0),
        m.MAVLink_mission_count_message(1, 1, 2, 0),
        m.MAVLink_mission_item_int_message(
            1, 1, 0, 6, 16, 1, 1, 0, 5, 0, float("nan"), 473977420, 85455940, 100, 0
        ),
        m.MAVLink_mission_item_int_message(1, 1, 1, 6, 189, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0),
        m.MAVLink_mission_request_int_message(1, 1, 0, 0),
        m.MAVLink_mission_ack_message(1, 1, 0, 0),
        m.MAVLink_mission_clear_all_message(1, 1, 0),
        m.MAVLink_mission_set_current_message(1, 1, 1),
        m.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, 1, 0xDF8, 10, 20, -100, 0, 0, 0, 0, 0, 0, 0, 0
        ),
        m.MAVLink_ping_message(123, 0, 0, 0),
        m.MAVLink_system_time_message(1700000000000000, 0),
        m.MAVLink_request_data_stream_message(1, 1, 0, 4, 1),
    ]
    out = []
    for msg in msgs:
        out.append(bytes(msg.pack(mav)))
    return out


def write(dirname, name, data):
    os.makedirs(dirname, exist_ok=True)
    with open(os.path.join(dirname, name), "wb") as f:
        f.write(data)


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = sys.argv[2] if len(sys.argv) > 2 else os.path.join(ROOT, "fuzz", "seeds")
    sim = tlog_frames(sys.argv[1])
    by_id = {}
    for f in sim:
        by_id.setdefault(msgid(f), []).append(f)
    ground = ground_frames()
    n = 0
    # datagram: single frames (2 per sim message id), one whole tick packed, each ground frame,
    # and all ground frames in one datagram
    for mid, frames in sorted(by_id.items()):
        for k, f in enumerate(frames[:2]):
            write(os.path.join(out, "datagram"), f"sim_{mid}_{k}", f)
            n += 1
    write(os.path.join(out, "datagram"), "sim_tick", b"".join(sim[:6]))
    n += 1
    for k, f in enumerate(ground):
        write(os.path.join(out, "datagram"), f"gcs_{msgid(f)}_{k}", f)
        n += 1
    if ground:
        write(os.path.join(out, "datagram"), "gcs_all", b"".join(ground))
        n += 1
    # ground_frame: [id lo, id hi, sys, comp, payload]
    for k, f in enumerate(ground + [fs[0] for fs in by_id.values()]):
        if f[0] != 0xFD:
            continue
        mid = msgid(f)
        sel = mid if mid < 512 else (1 << 9) | ((mid - 520) & 0x3F)
        payload = f[10 : 10 + f[1]]
        write(
            os.path.join(out, "ground_frame"),
            f"f{k}_{mid}",
            struct.pack("<HBB", sel, f[5], f[6]) + payload,
        )
        n += 1
    # actuators: trim-like and saturating commands, 16 bytes per command
    acts = [(0.0, 0.0, 0.0, 0.5), (1.0, -1.0, 0.5, 1.0), (-1.0, 1.0, -0.5, 0.0)]
    write(
        os.path.join(out, "actuators"), "cmds", b"".join(struct.pack("<4f", *a) for a in acts) * 4
    )
    n += 1
    # loaders: selector byte + shipped file
    files = [
        (0, "configs/ndscd.toml"),
        (1, "configs/scenarios/helix.toml"),
        (2, "configs/airframes/cessna182.toml"),
        (2, "configs/airframes/aerosonde.toml"),
    ]
    for sel, rel in files:
        with open(os.path.join(ROOT, rel), "rb") as f:
            text = f.read()
        write(os.path.join(out, "loaders"), os.path.basename(rel) + f".{sel}", bytes([sel]) + text)
        n += 1
    params = b"[params]\nFW_AIRSPD_TRIM = 52.0\nCOM_DL_LOSS_T = 10\nNDSC_P = 5\nNDSC_Q = 3\n"
    write(os.path.join(out, "loaders"), "params.3", b"\x03" + params)
    n += 1

    # mission_items: current byte + 32-byte items (command, frame, autocontinue, 4 params, x, y, z)
    def item(cmd, frame, p, x, y, z):
        return struct.pack("<HBB4fiif", cmd, frame, 1, *p, x, y, z)

    nan = float("nan")
    mission = [
        item(22, 6, (0, 0, 0, nan), 473977420, 85455940, 50),
        item(16, 6, (0, 5, 0, nan), 473987420, 85455940, 100),
        item(17, 6, (0, 0, 80, nan), 473987420, 85465940, 100),
        item(177, 2, (1, 2, 0, 0), 0, 0, 0),
        item(20, 2, (0, 0, 0, 0), 0, 0, 0),
    ]
    write(os.path.join(out, "mission_items"), "mission", b"\x00" + b"".join(mission))
    n += 1
    print(f"{n} seeds in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
