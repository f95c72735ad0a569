#!/usr/bin/env python3
"""Floods a ground-link port with MAVLink traffic, valid and invalid, for a bounded time
(tools/bench.sh, docs/PERFORMANCE.md: the real-time loop under ground-link load).

    python3 tools/bench/flood.py --target 127.0.0.1:18570 --rate 10000 --seconds 20

Per cycle of ten datagrams: 4 valid MAVLink 2 frames (HEARTBEAT from a GCS, a PARAM_REQUEST_READ
of an unknown name, a COMMAND_LONG of an unsupported command, a REQUEST_DATA_STREAM... kept cheap:
messages the daemon parses and answers or ignores), and 6 invalid ones (random bytes, a frame
with a bad CRC, a truncated frame, a MAVLink 1 frame of an unknown id, an empty datagram, a
frame claiming a longer payload than it has). Paced in bursts every millisecond. Replies from
the daemon are drained and counted. Standard library only. Prints one JSON object at the end.
"""

import argparse
import json
import os
import random
import socket
import struct
import time


def x25(data: bytes, crc: int = 0xFFFF) -> int:
    """MAVLink's CRC-16/MCRF4XX (X.25) over `data`."""
    for b in data:
        tmp = b ^ (crc & 0xFF)
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def v2_frame(
    seq: int, msgid: int, payload: bytes, crc_extra: int, sysid: int = 255, compid: int = 190
) -> bytes:
    """A MAVLink 2 frame (unsigned). crc_extra from the common dialect's XML."""
    hdr = struct.pack(
        "<BBBBBBBHB",
        0xFD,
        len(payload),
        0,
        0,
        seq & 0xFF,
        sysid,
        compid,
        msgid & 0xFFFF,
        msgid >> 16,
    )
    crc = x25(hdr[1:] + payload)
    crc = x25(bytes([crc_extra]), crc)
    return hdr + payload + struct.pack("<H", crc)


def valid_frames(seq: int) -> list:
    # HEARTBEAT (id 0, CRC_EXTRA 50): type GCS (6), autopilot INVALID (8).
    hb = struct.pack("<IBBBBB", 0, 6, 8, 0, 0, 3)
    # PARAM_REQUEST_READ (id 20, CRC_EXTRA 214): param_index -1, target 1/1, an unknown name.
    prr = struct.pack("<hBB16s", -1, 1, 1, b"NO_SUCH_PARAM")
    # COMMAND_LONG (id 76, CRC_EXTRA 152): command 31000 (not in the dialect), target 1/1.
    cl = struct.pack("<7fHBBB", *([0.0] * 7), 31000, 1, 1, 0)
    # PARAM_REQUEST_LIST is avoided (it starts a long answer); MISSION_REQUEST_LIST (id 43,
    # CRC_EXTRA 132) targets 1/1, type mission.
    mrl = struct.pack("<BBB", 1, 1, 0)
    return [
        v2_frame(seq, 0, hb, 50),
        v2_frame(seq + 1, 20, prr, 214),
        v2_frame(seq + 2, 76, cl, 152),
        v2_frame(seq + 3, 43, mrl, 132),
    ]


def invalid_frames(seq: int, rng: random.Random) -> list:
    hb = struct.pack("<IBBBBB", 0, 6, 8, 0, 0, 3)
    good = v2_frame(seq, 0, hb, 50)
    bad_crc = good[:-2] + bytes([good[-2] ^ 0xFF, good[-1]])
    truncated = good[: len(good) // 2]
    v1_unknown = bytes([0xFE, 3, seq & 0xFF, 255, 190, 250]) + b"abc" + b"\x00\x00"
    too_long = bytes([0xFD, 200]) + good[2:]
    return [rng.randbytes(rng.randint(1, 280)), bad_crc, truncated, v1_unknown, b"", too_long]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", required=True, help="host:port of the ground link")
    ap.add_argument("--rate", type=float, default=10000.0, help="datagrams per second")
    ap.add_argument("--seconds", type=float, default=20.0, help="how long [s] (bounded)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--burst-ms", type=float, default=1.0, help="datagrams leave in bursts this far apart [ms]"
    )
    args = ap.parse_args()
    host, port = args.target.rsplit(":", 1)
    dst = (host, int(port))
    rng = random.Random(args.seed)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    sent = valid = invalid = replies = errors = 0
    burst_period = max(args.burst_ms, 0.01) * 1e-3
    per_burst = max(1, round(args.rate * burst_period))
    t0 = time.monotonic()
    next_t = t0
    end = t0 + min(args.seconds, 3600.0)
    pool_valid = [valid_frames(s) for s in range(0, 256, 4)]
    pool_invalid = [invalid_frames(s, rng) for s in range(64)]
    k = 0
    while True:
        now = time.monotonic()
        if now >= end:
            break
        if now < next_t:
            time.sleep(next_t - now)
        next_t += burst_period
        for _ in range(per_burst):
            i = k % 10
            if i < 4:
                d = pool_valid[(k // 10) % len(pool_valid)][i]
                valid += 1
            else:
                d = pool_invalid[(k // 10) % len(pool_invalid)][i - 4]
                invalid += 1
            k += 1
            try:
                sock.sendto(d, dst)
                sent += 1
            except OSError:
                errors += 1  # e.g. ECONNREFUSED from an earlier ICMP, or a full buffer
        while True:
            try:
                sock.recv(4096)
                replies += 1
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                errors += 1
                break
    wall = time.monotonic() - t0
    print(
        json.dumps(
            {
                "target": args.target,
                "sent": sent,
                "valid": valid,
                "invalid": invalid,
                "send_errors": errors,
                "replies": replies,
                "wall_s": round(wall, 3),
                "rate_per_s": round(sent / wall, 1),
                "pid": os.getpid(),
            }
        )
    )


if __name__ == "__main__":
    main()
