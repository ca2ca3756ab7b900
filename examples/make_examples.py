#!/usr/bin/env python3
"""Builds the two tiny hand-made example scenarios under examples/.

Pure standard library (PNG written with zlib). Each scenario is a short
straight-in approach to a fictitious 30 m x 1800 m runway, seen by a 160x120
pinhole camera pitched 3 degrees down, from about 1250 m to 60 m before the
landing point. The script writes camera.json, runway.json, scenario.json,
telemetry.csv, truth.csv (exact, from the same projection that draws the
frames), frames/, refs/ and a hand-made results.csv.

results.csv is NOT the output of glidepath's monitor: it is written by a
fixed rule below (truth box shifted a little, one frame missed, one box badly
placed, one frame left out of the file) so that `glidepath eval` has known
answers to show. Run:  python3 examples/make_examples.py
"""

import json
import math
import os
import struct
import zlib

W, H = 160, 120
FX = FY = 320.0
CX, CY = 80.0, 60.0
PITCH_DEG = 3.0          # camera pitched down; the static point is the image centre
GLIDE_DEG = 3.0
RUNWAY_W, RUNWAY_L = 30.0, 1800.0
LP_FROM_THRESHOLD = 300.0  # landing point beyond the threshold
LAT0, LON0, ALT0 = 51.0, -1.0, 12.0
HEADING = 254.0
R_PAPER = 6378000.0


def write_png(path, rows):
    """rows: list of H bytearrays of W*3 RGB bytes."""
    # Per row, the cheaper of the Sub and Up filters (smaller files).
    raw = bytearray()
    prev = bytes(len(rows[0]))
    for r in rows:
        r = bytes(r)
        sub_f = bytes((r[i] - (r[i - 3] if i >= 3 else 0)) & 255 for i in range(len(r)))
        up_f = bytes((r[i] - prev[i]) & 255 for i in range(len(r)))
        cost = lambda b: sum(min(v, 256 - v) for v in b)
        raw += (b"\x01" + sub_f) if cost(sub_f) <= cost(up_f) else (b"\x02" + up_f)
        prev = r
    raw = bytes(raw)
    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", len(rows[0]) // 3, len(rows), 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9))
    png += chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def camera_basis(yaw_deg):
    """Forward, right, down unit vectors in the runway frame (x along, y left, z up)."""
    p = math.radians(PITCH_DEG)
    y = math.radians(yaw_deg)  # positive yaw turns the nose to the left (+y)
    fwd = (math.cos(p) * math.cos(y), math.cos(p) * math.sin(y), -math.sin(p))
    right = (math.sin(y), -math.cos(y), 0.0)
    down = (-math.sin(p) * math.cos(y), -math.sin(p) * math.sin(y), -math.cos(p))
    return fwd, right, down


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def project_polygon(cam, basis, pts, near=1.0):
    """Clips a 3-D polygon against the near plane and projects it to pixels."""
    fwd, right, down = basis
    rel = [sub(p, cam) for p in pts]
    out = []
    n = len(rel)
    for i in range(n):
        a, b = rel[i], rel[(i + 1) % n]
        da, db = dot(a, fwd) - near, dot(b, fwd) - near
        if da >= 0:
            out.append(a)
        if (da >= 0) != (db >= 0):
            t = da / (da - db)
            out.append(tuple(a[k] + t * (b[k] - a[k]) for k in range(3)))
    px = []
    for q in out:
        z = dot(q, fwd)
        px.append((CX + FX * dot(q, right) / z, CY + FY * dot(q, down) / z))
    return px


def inside(poly, x, y):
    """Even-odd point in polygon."""
    c = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > y) != (y2 > y):
            if x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
                c = not c
    return c


def runway_corners():
    x0, x1 = -LP_FROM_THRESHOLD, RUNWAY_L - LP_FROM_THRESHOLD
    hw = RUNWAY_W / 2
    # near-left, far-left, far-right, near-right
    return [(x0, hw, 0.0), (x1, hw, 0.0), (x1, -hw, 0.0), (x0, -hw, 0.0)]


def render(cam, yaw_deg, haze):
    basis = camera_basis(yaw_deg)
    fwd, right, down = basis
    poly = project_polygon(cam, basis, runway_corners())
    centre = project_polygon(cam, basis, [(-LP_FROM_THRESHOLD + 20, 0.6, 0.0), (RUNWAY_L - 320, 0.6, 0.0),
                                          (RUNWAY_L - 320, -0.6, 0.0), (-LP_FROM_THRESHOLD + 20, -0.6, 0.0)])
    bars = []
    for k in range(4):
        yl = 12.0 - k * 3.4
        bars.append(project_polygon(cam, basis, [(-LP_FROM_THRESHOLD + 5, yl, 0.0), (-LP_FROM_THRESHOLD + 35, yl, 0.0),
                                                 (-LP_FROM_THRESHOLD + 35, yl - 1.8, 0.0), (-LP_FROM_THRESHOLD + 5, yl - 1.8, 0.0)]))
        bars.append(project_polygon(cam, basis, [(-LP_FROM_THRESHOLD + 5, -yl + 1.8, 0.0), (-LP_FROM_THRESHOLD + 35, -yl + 1.8, 0.0),
                                                 (-LP_FROM_THRESHOLD + 35, -yl, 0.0), (-LP_FROM_THRESHOLD + 5, -yl, 0.0)]))
    rows = []
    area = 0
    xs, ys = [], []
    for v in range(H):
        row = bytearray()
        for u in range(W):
            x, y = u + 0.5, v + 0.5
            # Ray through the pixel; ground where it points down.
            d = tuple(fwd[k] + (x - CX) / FX * right[k] + (y - CY) / FY * down[k] for k in range(3))
            if d[2] >= -1e-6:
                t = min(1.0, max(0.0, (CY - 40 - y) / 60 + 0.5))
                c = (int(150 + 60 * t), int(180 + 50 * t), 235)
            else:
                s = -cam[2] / d[2]
                gx, gy = cam[0] + s * d[0], cam[1] + s * d[1]
                # Fields of 90 m x 60 m in four colours, dark hedgerows on their
                # edges and a pale farm building in some fields: corners and
                # blobs for feature matching.
                i, j = int(math.floor(gx / 90.0)), int(math.floor(gy / 60.0))
                hsh = (i * 73856093) ^ (j * 19349663)
                c = [(78, 120, 60), (110, 140, 72), (132, 112, 66), (60, 98, 50)][hsh % 4]
                fx_, fy_ = gx - 90.0 * i, gy - 60.0 * j
                if fx_ < 4.0 or fy_ < 4.0:
                    c = (40, 62, 34)
                elif hsh % 3 == 0 and 30.0 < fx_ < 48.0 and 20.0 < fy_ < 34.0:
                    c = (215, 205, 190)
                dist = s
                fog = min(1.0, dist / 6000.0)
                c = tuple(int(c[k] * (1 - fog) + 190 * fog) for k in range(3))
            if poly and inside(poly, x, y):
                area += 1
                xs.append(u)
                ys.append(v)
                c = (88, 88, 92)
                if (centre and inside(centre, x, y)) or any(b and inside(b, x, y) for b in bars):
                    c = (235, 235, 235)
            if haze:
                c = tuple(int(0.75 * c[k] + 0.25 * 200) for k in range(3))
            row += bytes(c)
        rows.append(row)
    bbox = (min(xs), min(ys), max(xs) + 1, max(ys) + 1) if area else None
    # Corners when all four lie in front of the camera.
    corners = None
    rel = [sub(p, cam) for p in runway_corners()]
    if all(dot(q, fwd) > 1.0 for q in rel):
        corners = [(CX + FX * dot(q, right) / dot(q, fwd), CY + FY * dot(q, down) / dot(q, fwd)) for q in rel]
    return rows, area, bbox, corners


def runway_to_geo(x, y, z):
    """Small-offset runway frame -> WGS84 (good to centimetres over 2 km)."""
    h = math.radians(HEADING)
    e = math.sin(h) * x - math.cos(h) * y
    n = math.cos(h) * x + math.sin(h) * y
    a, e2 = 6378137.0, 6.69437999014e-3
    s = math.sin(math.radians(LAT0))
    rm = a * (1 - e2) / (1 - e2 * s * s) ** 1.5
    rn = a / math.sqrt(1 - e2 * s * s)
    return LAT0 + math.degrees(n / rm), LON0 + math.degrees(e / (rn * math.cos(math.radians(LAT0)))), ALT0 + z


def haversine(lat1, lon1, lat2, lon2):
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dl = math.sin((p2 - p1) / 2) ** 2
    do = math.sin(math.radians(lon2 - lon1) / 2) ** 2
    return 2 * R_PAPER * math.asin(math.sqrt(min(1.0, dl + math.cos(p1) * math.cos(p2) * do)))


def fmt(v, nd=3):
    return ("%.*f" % (nd, v)).rstrip("0").rstrip(".") if isinstance(v, float) else str(v)


def build(out, label, distances, lateral, yaw, results_rule, haze=False):
    os.makedirs(os.path.join(out, "frames"), exist_ok=True)
    os.makedirs(os.path.join(out, "refs"), exist_ok=True)
    json.dump({"width": W, "height": H, "fx": FX, "fy": FY, "cx": CX, "cy": CY,
               "static_point": [CX, CY]}, open(os.path.join(out, "camera.json"), "w"), indent=1)
    thr = runway_to_geo(-LP_FROM_THRESHOLD, 0, 0)
    end = runway_to_geo(RUNWAY_L - LP_FROM_THRESHOLD, 0, 0)
    lp = runway_to_geo(0, 0, 0)
    g = lambda p: {"lat": round(p[0], 9), "lon": round(p[1], 9), "alt_m": round(p[2], 3)}
    json.dump({"name": "EXAMPLE 25", "threshold": g(thr), "end": g(end), "landing_point": g(lp),
               "width_m": RUNWAY_W, "length_m": RUNWAY_L, "heading_deg": HEADING},
              open(os.path.join(out, "runway.json"), "w"), indent=1)
    json.dump({"label": label, "profile": "straight-in 3 deg", "weather": "haze" if haze else "clear",
               "seed": 0}, open(os.path.join(out, "scenario.json"), "w"), indent=1)

    refs = []
    for k, d in enumerate([1100.0, 450.0]):
        cam = (-d, 0.0, d * math.tan(math.radians(GLIDE_DEG)) + 2.0)
        rows, _, _, corners = render(cam, 0.0, False)
        name = "ref_%02d.png" % k
        write_png(os.path.join(out, "refs", name), rows)
        refs.append({"file": name, "distance_m": d, "corners": [[round(c, 2) for c in p] for p in corners]})
    json.dump({"references": refs}, open(os.path.join(out, "refs", "references.json"), "w"), indent=1)

    tel = ["frame,time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg,ground_speed_mps,track_deg,landing_active"]
    tru = ["frame,distance_m,visible,area_px,x0,y0,x1,y1,lateral_m,on_track,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v"]
    res = ["frame,detected,x0,y0,x1,y1,source,ms,counter,decision"]
    speed = 30.0
    for f, d in enumerate(distances):
        lat_m = lateral[f]
        cam = (-d, lat_m, d * math.tan(math.radians(GLIDE_DEG)) + 2.0)
        rows, area, bbox, corners = render(cam, yaw[f], haze)
        write_png(os.path.join(out, "frames", "%06d.png" % f), rows)
        la, lo, al = runway_to_geo(*cam)
        dist = haversine(la, lo, lp[0], lp[1])
        t_s = (distances[0] - d) / speed
        track = HEADING
        tel.append(",".join([str(f), fmt(t_s, 3), fmt(la, 9), fmt(lo, 9), fmt(al, 2), "0", fmt(-PITCH_DEG),
                             fmt((HEADING - yaw[f]) % 360, 2), fmt(speed), fmt(track), "1"]))
        visible = area >= 40
        on_track = abs(lat_m) <= 10.0 and abs(yaw[f]) <= 8.0
        b = bbox if visible else None
        cs = [c for p in corners for c in p] if corners else [-1] * 8
        tru.append(",".join([str(f), fmt(round(dist, 2), 2), str(int(visible)), str(area)]
                            + ([str(v) for v in b] if b else ["-1"] * 4)
                            + [fmt(round(lat_m, 2), 2), str(int(on_track))] + [fmt(round(c, 2), 2) for c in cs]))
        row = results_rule(f, len(distances), b, on_track)
        if row is not None:
            res.append(row)
    open(os.path.join(out, "telemetry.csv"), "w").write("\n".join(tel) + "\n")
    open(os.path.join(out, "truth.csv"), "w").write("\n".join(tru) + "\n")
    open(os.path.join(out, "results.csv"), "w").write("\n".join(res) + "\n")


def shifted(b, dx, dy):
    return [b[0] + dx, b[1] + dy, b[2] + dx, b[3] + dy]


def clear_rule(f, n, b, on_track):
    """Hand-made results: frame 5 left out, frame 3 missed, frame 7's box misplaced."""
    if f == 5:
        return None
    ms = [41.5, 38.0, 12.5, 39.0, 11.0, 0, 10.5, 40.5, 12.0, 11.5][f % 10]
    counter = min(f, 6)
    decision = "LAND" if f >= 4 else "STANDBY"
    if b is None or f == 3:
        return f"{f},0,-1,-1,-1,-1,none,{ms},{counter},{decision}"
    box = shifted(b, 2, 1) if f != 7 else shifted(b, (b[2] - b[0]) + 3, 0)
    src = "detect" if f % 3 == 0 else "track"
    return f"{f},1," + ",".join(str(v) for v in box) + f",{src},{ms},{counter},{decision}"


def crosswind_rule(f, n, b, on_track):
    """Hand-made results: one false alarm on frame 0, ABORT at the end."""
    ms = [44.0, 13.0, 12.0, 45.5, 12.5, 13.5, 42.0, 12.0, 11.0, 43.0][f % 10]
    decision = "STANDBY" if f < 3 else ("LAND" if on_track else "ABORT")
    if f == 0:
        return f"0,1,70,50,90,60,detect,{ms},0,{decision}"
    if b is None:
        return f"{f},0,-1,-1,-1,-1,none,{ms},0,{decision}"
    src = "detect" if f % 3 == 0 else "track"
    return f"{f},1," + ",".join(str(v) for v in shifted(b, -1, 1)) + f",{src},{ms},{f},{decision}"


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    dists = [1250.0, 1120.0, 1010.0, 940.0, 820.0, 690.0, 520.0, 330.0, 180.0, 60.0]
    build(os.path.join(here, "tiny_clear"), "clear", dists, [0.0] * 10, [0.0] * 10, clear_rule)
    dists_x = [2600.0, 1180.0, 1040.0, 900.0, 760.0, 600.0, 420.0, 250.0, 150.0, 70.0]
    lateral = [0.0, 2.0, 4.0, 6.0, 8.0, 9.0, 11.0, 14.0, 17.0, 20.0]
    yaw = [6.0, 6.0, 6.5, 7.0, 7.0, 7.5, 8.0, 9.0, 9.5, 10.0]
    build(os.path.join(here, "tiny_crosswind"), "crosswind", dists_x, lateral, yaw, crosswind_rule, haze=True)
