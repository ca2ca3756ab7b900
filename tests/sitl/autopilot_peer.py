#!/usr/bin/env python3
"""A pymavlink stand-in for ArduPlane in glidepath's SITL test.

It plays the autopilot on loopback UDP: heartbeat at 1 Hz, a mission with a
landing (answered through the mission protocol), then positions and attitudes
along the approach read from a scenario's telemetry.csv, with MISSION_CURRENT
moving onto the NAV_LAND item when the row says landing_active. On the way it
injects bad input: a frame with a broken CRC, a frame with an unknown message
id, a position from the past, and a position from another system.

It records what glidepath sends back (STATUSTEXT, NAMED_VALUE_FLOAT,
COMMAND_LONG MAV_CMD_DO_GO_AROUND), acknowledges the go-around (optionally
only from the Nth attempt, to exercise the resend), and writes a JSON report.

Usage: autopilot_peer.py --port P --telemetry telemetry.csv --report out.json
       [--rate 10] [--ack-from 2] [--linger 3] [--timeout 60]
"""
import argparse
import csv
import json
import math
import os
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
try:
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import ardupilotmega as mav
except ImportError as e:  # fail loudly: the Rust test checks the exit code
    print(f"autopilot_peer: pymavlink is missing ({e}); run .ci/setup.d/link.sh", file=sys.stderr)
    sys.exit(3)

MISSION = [
    # (command, lat_off_deg, lon_off_deg, alt)
    (mav.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 0.0),      # 0 home
    (mav.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 60.0),      # 1
    (mav.MAV_CMD_NAV_WAYPOINT, 0.01, 0.01, 120.0),  # 2 downwind
    (mav.MAV_CMD_DO_LAND_START, 0.0, 0.0, 0.0),     # 3
    (mav.MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0),          # 4
]
APPROACH_SEQ = 2
LAND_SEQ = 4


def read_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path}: no telemetry rows")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--telemetry", required=True)
    ap.add_argument("--report", required=True)
    ap.add_argument("--rate", type=float, default=10.0, help="position messages per second")
    ap.add_argument("--ack-from", type=int, default=2, help="acknowledge the go-around from this attempt on")
    ap.add_argument("--linger", type=float, default=3.0, help="seconds to listen after the last row")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--silent-from", type=float, default=None,
                    help="fraction of the approach after which the peer stops sending (keeps listening)")
    a = ap.parse_args()

    rows = read_rows(a.telemetry)
    lat0, lon0 = float(rows[-1]["lat_deg"]), float(rows[-1]["lon_deg"])
    m = mavutil.mavlink_connection(f"udpout:127.0.0.1:{a.port}", source_system=1, source_component=1)
    conn = m.mav
    report = {
        "statustext": [], "named_values": {}, "go_around_attempts": [], "acks_sent": 0,
        "mission_requests": 0, "mission_acked": False, "other_commands": [],
        "rows_sent": 0, "errors": [],
    }
    start = time.time()
    deadline = start + a.timeout
    last_hb = 0.0
    playback_t0 = None
    end_t = None
    injected = False
    boot0 = time.time()

    def boot_ms():
        return int((time.time() - boot0) * 1000) & 0xFFFFFFFF

    silent = [False]

    def heartbeat():
        if silent[0]:
            return
        conn.heartbeat_send(mav.MAV_TYPE_FIXED_WING, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                            mav.MAV_MODE_FLAG_AUTO_ENABLED | mav.MAV_MODE_FLAG_SAFETY_ARMED, 10,
                            mav.MAV_STATE_ACTIVE)

    def raw(b):
        m.write(b)

    def send_row(r, seq):
        t = boot_ms()
        lat, lon, alt = float(r["lat_deg"]), float(r["lon_deg"]), float(r["alt_m"])
        gs = float(r.get("ground_speed_mps") or 0.0)
        trk = math.radians(float(r.get("track_deg") or r["heading_deg"]))
        conn.global_position_int_send(t, int(lat * 1e7), int(lon * 1e7), int(alt * 1000), int(alt * 1000),
                                      int(gs * math.cos(trk) * 100), int(gs * math.sin(trk) * 100), 0,
                                      int((float(r["heading_deg"]) % 360) * 100))
        conn.attitude_send(t, math.radians(float(r["roll_deg"])), math.radians(float(r["pitch_deg"])),
                           math.radians(float(r["heading_deg"])), 0, 0, 0)
        conn.vfr_hud_send(gs, gs, int(float(r["heading_deg"]) % 360), 50, alt, 0.0)
        conn.mission_current_send(seq)

    def inject_bad(r):
        # 1. A valid frame with a broken CRC.
        msg = mav.MAVLink_global_position_int_message(boot_ms(), 0, 0, 0, 0, 0, 0, 0, 0)
        b = bytearray(msg.pack(conn))
        b[-1] ^= 0xFF
        raw(bytes(b))
        # 2. A well-formed MAVLink 2 frame with an id no dialect has.
        raw(bytes([0xFD, 4, 0, 0, 9, 1, 1, 0xDE, 0xBC, 0x0A, 1, 2, 3, 4, 0x12, 0x34]))
        # 3. Plain junk.
        raw(bytes(range(0, 250, 3)))
        # 4. A position from the past (older boot time): must be ignored.
        conn.global_position_int_send(max(boot_ms() - 5000, 0), int(10 * 1e7), int(10 * 1e7), 0, 0, 0, 0, 0, 0)
        # 5. Another system claiming a position: must be ignored.
        #    (same socket, so glidepath's replies keep coming here)
        conn.srcSystem = 42
        conn.global_position_int_send(boot_ms(), int(-10 * 1e7), int(-10 * 1e7), 0, 0, 0, 0, 0, 0)
        conn.srcSystem = 1

    while time.time() < deadline:
        now = time.time()
        if now - last_hb >= 1.0:
            heartbeat()
            last_hb = now
        # Playback of the approach.
        if playback_t0 is not None and end_t is None:
            k = int((now - playback_t0) * a.rate)
            t_rel = now - playback_t0
            # Row whose time is the latest <= t_rel (rows are per frame).
            t_first = float(rows[0]["time_s"])
            idx = 0
            while idx + 1 < len(rows) and float(rows[idx + 1]["time_s"]) - t_first <= t_rel:
                idx += 1
            if a.silent_from is not None and idx >= a.silent_from * len(rows) and not silent[0]:
                silent[0] = True
                report["went_silent_at_row"] = idx
            if k >= report["rows_sent"] and not silent[0]:
                r = rows[idx]
                seq = LAND_SEQ if r.get("landing_active", "0").strip() in ("1", "true") else APPROACH_SEQ
                send_row(r, seq)
                report["rows_sent"] = k + 1
                if not injected and idx >= len(rows) // 3:
                    inject_bad(r)
                    injected = True
            if idx == len(rows) - 1 and t_rel > float(rows[-1]["time_s"]) - t_first + 1.0 / a.rate:
                end_t = now
        if end_t is not None and now - end_t > a.linger:
            break
        msg = m.recv_match(blocking=True, timeout=0.01)
        if msg is None:
            continue
        typ = msg.get_type()
        if typ == "BAD_DATA":
            continue
        if typ == "MISSION_REQUEST_LIST":
            conn.mission_count_send(msg.get_srcSystem(), msg.get_srcComponent(), len(MISSION), 0)
        elif typ in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            report["mission_requests"] += 1
            s = msg.seq
            if 0 <= s < len(MISSION):
                c, dlat, dlon, alt = MISSION[s]
                conn.mission_item_int_send(msg.get_srcSystem(), msg.get_srcComponent(), s,
                                           mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, c, 0, 1, 0, 0, 0, 0,
                                           int((lat0 + dlat) * 1e7), int((lon0 + dlon) * 1e7), alt, 0)
        elif typ == "MISSION_ACK":
            report["mission_acked"] = True
            if playback_t0 is None:
                playback_t0 = time.time()
        elif typ == "STATUSTEXT":
            report["statustext"].append({"t": round(time.time() - start, 3), "severity": msg.severity,
                                         "text": msg.text})
        elif typ == "NAMED_VALUE_FLOAT":
            name = msg.name if isinstance(msg.name, str) else msg.name.decode()
            report["named_values"].setdefault(name, []).append(msg.value)
        elif typ == "COMMAND_LONG":
            if msg.command == mav.MAV_CMD_DO_GO_AROUND:
                report["go_around_attempts"].append({"t": round(time.time() - start, 3),
                                                     "confirmation": msg.confirmation,
                                                     "target": [msg.target_system, msg.target_component]})
                if len(report["go_around_attempts"]) >= a.ack_from:
                    conn.command_ack_send(mav.MAV_CMD_DO_GO_AROUND, mav.MAV_RESULT_ACCEPTED)
                    report["acks_sent"] += 1
            else:
                report["other_commands"].append(msg.command)
    else:
        report["errors"].append("timeout")
    report["elapsed_s"] = round(time.time() - start, 3)
    report["playback_started"] = playback_t0 is not None
    report["injected_bad_input"] = injected
    with open(a.report, "w") as f:
        json.dump(report, f, indent=1)
    print(f"autopilot_peer: {len(report['statustext'])} STATUSTEXT, "
          f"{len(report['go_around_attempts'])} go-around commands, {report['acks_sent']} acks", file=sys.stderr)


if __name__ == "__main__":
    main()
