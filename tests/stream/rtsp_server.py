#!/usr/bin/env python3
"""A tiny RTSP server for glidepath's stream tests (loopback only).

Serves one pre-encoded H.264 elementary stream (Annex B, e.g. from
`ffmpeg ... -c:v libx264 -f h264 out.h264`) to one client at a time, with RTP
over the RTSP TCP connection (RFC 2326 section 10.12, "interleaved"):
OPTIONS, DESCRIBE (SDP with sprop-parameter-sets), SETUP (TCP transport only;
UDP gets 461), PLAY (RTP-Info), GET_PARAMETER, TEARDOWN. Access units are sent
at --fps in real time, packetized per RFC 6184: SPS+PPS in one STAP-A, NAL
units up to --mtu bytes as single NAL unit packets, larger ones as FU-A. After
the last access unit the connection is closed.

--mode garbage sends RTP packets whose payloads are random bytes instead.

Prints "PORT <n>" on stdout once listening, then a JSON summary at exit.
Standard library only.
"""
import argparse
import base64
import json
import os
import random
import socket
import struct
import sys
import threading
import time


def split_nals(data):
    """NAL units of an Annex B byte stream."""
    nals = []
    i = 0
    n = len(data)
    starts = []
    while i + 3 <= n:
        if data[i] == 0 and data[i + 1] == 0 and data[i + 2] == 1:
            starts.append(i + 3)
            i += 3
        else:
            i += 1
    for k, s in enumerate(starts):
        e = starts[k + 1] - 3 if k + 1 < len(starts) else n
        nal = data[s:e]
        while nal.endswith(b"\x00"):
            nal = nal[:-1]  # the leading zero of a 4-byte start code
        if nal:
            nals.append(nal)
    return nals


def access_units(nals):
    """Groups NAL units into pictures (a new one starts at AUD/SPS/PPS/SEI or a first slice)."""
    aus = []
    cur = []
    has_slice = False
    for nal in nals:
        t = nal[0] & 0x1F
        first_slice = t in (1, 5) and len(nal) > 1 and nal[1] & 0x80
        starts_new = has_slice and (t in (6, 7, 8, 9) or first_slice)
        if starts_new:
            aus.append(cur)
            cur = []
            has_slice = False
        cur.append(nal)
        if t in (1, 5):
            has_slice = True
    if cur and has_slice:
        aus.append(cur)
    return aus


class Packetizer:
    def __init__(self, mtu, ssrc, seq, pt=96):
        self.mtu = mtu
        self.ssrc = ssrc
        self.seq = seq
        self.pt = pt

    def packet(self, ts, marker, payload):
        hdr = struct.pack(
            "!BBHII", 0x80, self.pt | (0x80 if marker else 0), self.seq & 0xFFFF, ts & 0xFFFFFFFF, self.ssrc
        )
        self.seq += 1
        return hdr + payload

    def access_unit(self, nals, ts):
        payloads = []
        rest = list(nals)
        # SPS and PPS together in one STAP-A.
        if len(rest) >= 2 and rest[0][0] & 0x1F == 7 and rest[1][0] & 0x1F == 8:
            sps, pps = rest[0], rest[1]
            nri = max(sps[0] & 0x60, pps[0] & 0x60)
            payloads.append(
                bytes([nri | 24]) + struct.pack("!H", len(sps)) + sps + struct.pack("!H", len(pps)) + pps
            )
            rest = rest[2:]
        for nal in rest:
            if len(nal) <= self.mtu:
                payloads.append(nal)
                continue
            head = nal[0]
            body = nal[1:]
            chunk = self.mtu - 2
            parts = [body[i : i + chunk] for i in range(0, len(body), chunk)]
            for k, p in enumerate(parts):
                fu = head & 0x1F
                if k == 0:
                    fu |= 0x80
                if k == len(parts) - 1:
                    fu |= 0x40
                payloads.append(bytes([(head & 0xE0) | 28, fu]) + p)
        return [self.packet(ts, k == len(payloads) - 1, p) for k, p in enumerate(payloads)]


def read_request(f):
    line = f.readline()
    if not line:
        return None
    line = line.decode("latin-1").strip()
    while line == "":
        line = f.readline()
        if not line:
            return None
        line = line.decode("latin-1").strip()
    headers = {}
    while True:
        h = f.readline()
        if not h:
            return None
        h = h.decode("latin-1").strip()
        if h == "":
            break
        k, _, v = h.partition(":")
        headers[k.strip().lower()] = v.strip()
    body = b""
    n = int(headers.get("content-length", "0") or 0)
    if n:
        body = f.read(n)
    parts = line.split(" ")
    return parts[0], parts[1] if len(parts) > 1 else "", headers, body


def serve(conn, args, aus, sprop, summary):
    f = conn.makefile("rb")
    lock = threading.Lock()
    session = "%08X" % random.randrange(1 << 32)
    host, port = conn.getsockname()[:2]
    base = "rtsp://%s:%d/test/" % (host, port)
    seq0 = random.randrange(1 << 16)
    ts0 = random.randrange(1 << 32)
    pk = Packetizer(args.mtu, random.randrange(1 << 32), seq0)
    playing = threading.Event()
    done = threading.Event()

    def send(b):
        with lock:
            conn.sendall(b)

    def reply(cseq, code="200 OK", extra=None, body=b""):
        lines = ["RTSP/1.0 " + code, "CSeq: " + cseq, "Server: glidepath-test"]
        for k, v in (extra or {}).items():
            lines.append("%s: %s" % (k, v))
        if body:
            lines.append("Content-Length: %d" % len(body))
        send(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body)

    def stream():
        frame_s = 1.0 / args.fps
        start = time.monotonic()
        rng = random.Random(7)
        for k, au in enumerate(aus):
            due = start + k * frame_s
            now = time.monotonic()
            if due > now:
                time.sleep(due - now)
            ts = ts0 + round(k * 90000 / args.fps)
            if args.mode == "garbage":
                pkts = [
                    pk.packet(ts, True, bytes([0x65]) + bytes(rng.randrange(256) for _ in range(300)))
                ]
            else:
                pkts = pk.access_unit(au, ts)
            try:
                for p in pkts:
                    send(b"$" + bytes([0]) + struct.pack("!H", len(p)) + p)
                    summary["packets"] += 1
            except OSError:
                break
            summary["access_units"] += 1
        done.set()
        time.sleep(0.3)
        try:
            conn.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    while not done.is_set():
        try:
            req = read_request(f)
        except (OSError, ValueError):
            break
        if req is None:
            break
        method, url, h, _ = req
        cseq = h.get("cseq", "0")
        summary["requests"].append(method)
        if method == "OPTIONS":
            reply(cseq, extra={"Public": "OPTIONS, DESCRIBE, SETUP, PLAY, TEARDOWN, GET_PARAMETER"})
        elif method == "DESCRIBE":
            sdp = (
                "v=0\r\no=- 0 0 IN IP4 %s\r\ns=glidepath test\r\nc=IN IP4 0.0.0.0\r\nt=0 0\r\n"
                "a=control:*\r\nm=video 0 RTP/AVP 96\r\na=rtpmap:96 H264/90000\r\n"
                "a=fmtp:96 packetization-mode=1;sprop-parameter-sets=%s\r\n"
                "a=control:trackID=0\r\n" % (host, sprop)
            ).encode()
            reply(cseq, extra={"Content-Type": "application/sdp", "Content-Base": base}, body=sdp)
        elif method == "SETUP":
            t = h.get("transport", "")
            if "TCP" not in t.upper():
                reply(cseq, "461 Unsupported Transport")
                continue
            reply(
                cseq,
                extra={
                    "Transport": "RTP/AVP/TCP;unicast;interleaved=0-1",
                    "Session": session + ";timeout=60",
                },
            )
        elif method == "PLAY":
            reply(
                cseq,
                extra={
                    "Session": session,
                    "Range": "npt=0.000-",
                    "RTP-Info": "url=%strackID=0;seq=%d;rtptime=%d" % (base, seq0, ts0),
                },
            )
            if not playing.is_set():
                playing.set()
                threading.Thread(target=stream, daemon=True).start()
        elif method == "TEARDOWN":
            reply(cseq, extra={"Session": session})
            break
        else:
            reply(cseq, extra={"Session": session})
    if playing.is_set():
        done.wait(timeout=args.timeout)
    try:
        conn.close()
    except OSError:
        pass


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--h264", required=True, help="Annex B H.264 elementary stream")
    ap.add_argument("--fps", type=float, default=10.0)
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--mtu", type=int, default=1200)
    ap.add_argument("--mode", choices=["good", "garbage"], default="good")
    ap.add_argument("--sessions", type=int, default=1, help="clients to serve before exiting")
    ap.add_argument("--timeout", type=float, default=60.0, help="exit after this long in any case")
    args = ap.parse_args()

    with open(args.h264, "rb") as fh:
        aus = access_units(split_nals(fh.read()))
    sps = next((n for au in aus for n in au if n[0] & 0x1F == 7), None)
    pps = next((n for au in aus for n in au if n[0] & 0x1F == 8), None)
    if not aus or sps is None or pps is None:
        sys.exit("%s: no H.264 pictures with SPS and PPS" % args.h264)
    sprop = base64.b64encode(sps).decode() + "," + base64.b64encode(pps).decode()

    srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(("127.0.0.1", args.port))
    srv.listen(1)
    srv.settimeout(args.timeout)
    print("PORT %d" % srv.getsockname()[1], flush=True)
    summary = {"access_units_in_file": len(aus), "access_units": 0, "packets": 0, "requests": []}
    deadline = time.monotonic() + args.timeout
    served = 0
    while served < args.sessions and time.monotonic() < deadline:
        try:
            conn, _ = srv.accept()
        except socket.timeout:
            break
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        serve(conn, args, aus, sprop, summary)
        served += 1
    srv.close()
    print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
