"""Tests of the Python package: the monitor, sim and evaluate from Python give
what the command line gives, and wrong input raises the right exception.

The comparisons with the ``glidepath`` binary need it built: set
GLIDEPATH_BIN, or build it (``cargo build -p glidepath-cli``; ``cargo test
--workspace`` builds it too). Without it they are skipped, except under CI
(CI=true), where a missing binary fails them.
"""

import csv
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import glidepath

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def glidepath_bin():
    """The glidepath binary, or None (skip; under CI, fail)."""
    candidates = [os.environ.get("GLIDEPATH_BIN")]
    candidates += [str(ROOT / "target" / p / "glidepath") for p in ("debug", "release")]
    found = [Path(c) for c in candidates if c and Path(c).is_file()]
    if found:
        # The newest build: a stale binary would compare against old behaviour.
        return max(found, key=lambda p: p.stat().st_mtime)
    if os.environ.get("CI"):
        pytest.fail("no glidepath binary (target/debug/glidepath, or GLIDEPATH_BIN) under CI")
    pytest.skip("no glidepath binary: set GLIDEPATH_BIN or cargo build -p glidepath-cli")


def cli(*args):
    """Runs the binary; returns (exit code, stdout, stderr)."""
    p = subprocess.run([str(glidepath_bin()), *map(str, args)], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def run_monitor(scenario, config=None):
    """The scenario's frames and telemetry through Monitor.step, as records."""
    scenario = Path(scenario)
    runway = scenario / "runway.json"
    monitor = glidepath.Monitor(
        scenario / "camera.json",
        scenario / "refs",
        runway if runway.is_file() else None,
        config,
    )
    telemetry = glidepath.read_telemetry(scenario / "telemetry.csv")
    frames = sorted((scenario / "frames").iterdir())
    assert len(frames) == len(telemetry)
    return [monitor.step(glidepath.read_frame(f), t) for f, t in zip(frames, telemetry)]


@pytest.fixture(scope="module")
def nominal(tmp_path_factory):
    """A simulated nominal approach with references (small, for speed)."""
    out = tmp_path_factory.mktemp("sim") / "nominal"
    got = glidepath.sim(out, frames=60, fps=2.0, width=480, height=270, refs=True, seed=3)
    assert got == out
    return out


@pytest.fixture(scope="module")
def nominal_records(nominal):
    return run_monitor(nominal, {"threads": 1})


# --- sim ---------------------------------------------------------------------


def test_sim_writes_a_scenario(nominal):
    for name in ("camera.json", "runway.json", "telemetry.csv", "truth.csv", "scenario.json"):
        assert (nominal / name).is_file(), name
    assert len(list((nominal / "frames").iterdir())) == 60
    assert (nominal / "refs" / "references.json").is_file()
    frame = glidepath.read_frame(next((nominal / "frames").iterdir()))
    assert frame.shape == (270, 480, 3) and frame.dtype == np.uint8


def test_sim_is_the_cli_sim(tmp_path):
    args = dict(frames=3, fps=0.1, width=160, height=120, seed=7, png=True)
    glidepath.sim(tmp_path / "py", **args)
    code, _, err = cli(
        "sim", tmp_path / "cli", "--frames", 3, "--fps", 0.1, "--size", "160x120",
        "--seed", 7, "--png", "-q",
    )
    assert code == 0, err
    for name in ("telemetry.csv", "truth.csv", "camera.json", "runway.json"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    for f in sorted((tmp_path / "cli" / "frames").iterdir()):
        a = glidepath.read_frame(f)
        b = glidepath.read_frame(tmp_path / "py" / "frames" / f.name)
        assert np.array_equal(a, b), f.name


def test_sim_refuses(tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    with pytest.raises(glidepath.GlidepathError, match="not empty"):
        glidepath.sim(tmp_path, frames=3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    with pytest.raises(ValueError, match="profile banana"):
        glidepath.sim(tmp_path / "a", profile="banana")
    with pytest.raises(glidepath.GlidepathError, match="frames 1 out of range"):
        glidepath.sim(tmp_path / "b", frames=1)


# --- Monitor -----------------------------------------------------------------


def test_nominal_approach_lands(nominal, nominal_records):
    recs = nominal_records
    assert [r["frame"] for r in recs] == list(range(60))
    detected = sum(r["detected"] for r in recs)
    assert detected >= 40, f"runway reported on only {detected} of 60 frames"
    assert recs[-1]["decision"] == "LAND"
    assert recs[0]["decision"] == "STANDBY"
    # Times are the telemetry's.
    tel = glidepath.read_telemetry(nominal / "telemetry.csv")
    assert [r["time_s"] for r in recs] == [t["time_s"] for t in tel]
    r = next(r for r in recs if r["source"] == "detect")
    x0, y0, x1, y1 = r["bbox"]
    assert 0 <= x0 < x1 <= 480 and 0 <= y0 < y1 <= 270
    assert r["inliers"] > 0 and r["reference"] is not None
    assert r["pose"] is not None and set(r["pose"]) == {
        "along_m", "lateral_m", "height_m", "glide_deviation_deg",
    }
    assert r["distance_m"] > 0


def test_monitor_is_glidepath_run(tmp_path, nominal, nominal_records):
    """Frame by frame, the same boxes, sources, counters and decisions as
    `glidepath run` on the same scenario."""
    out = tmp_path / "results.csv"
    code, _, err = cli("run", nominal, "--out", out, "--quiet", "--threads", 1)
    assert code == 0, err
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(nominal_records)
    for row, rec in zip(rows, nominal_records):
        assert int(row["frame"]) == rec["frame"]
        assert row["decision"] == rec["decision"], row["frame"]
        assert row["source"] == rec["source"], row["frame"]
        assert int(row["counter"]) == rec["counter"], row["frame"]
        assert (row["detected"] == "1") == rec["detected"], row["frame"]
        if rec["bbox"] is None:
            assert row["x0"] in ("", "-1"), row
        else:
            csv_box = [float(row[k]) for k in ("x0", "y0", "x1", "y1")]
            assert np.allclose(csv_box, rec["bbox"], atol=0.01), (csv_box, rec["bbox"])
    # And the same scores, the processing times aside.
    py = glidepath.evaluate(nominal, nominal_records)
    from_csv = glidepath.evaluate(nominal, out)
    for rep in (py, from_csv):
        rep.pop("ms_mean")
        rep.pop("ms_p95")
    assert py == from_csv


def test_step_without_telemetry_and_with_missing_frame(nominal):
    m = glidepath.Monitor(nominal / "camera.json", nominal / "refs", fps=2.0)
    assert m.size == (480, 270) and m.frames == 0
    frame = glidepath.read_frame(sorted((nominal / "frames").iterdir())[0])
    a = m.step(frame, None)
    b = m.step(None)
    assert m.frames == 2
    assert (a["frame"], b["frame"]) == (0, 1)
    assert (a["time_s"], b["time_s"]) == (0.0, 0.5)
    assert a["distance_m"] is None and a["height_m"] is None
    assert not b["detected"] and b["bbox"] is None
    # A frame's own time wins.
    assert m.step(None, time_s=7.25)["time_s"] == 7.25


def test_frame_layout_does_not_matter(nominal):
    """A non-contiguous view gives the same record as a contiguous copy."""
    f = glidepath.read_frame(sorted((nominal / "frames").iterdir())[30])
    padded = np.zeros((270, 480, 4), np.uint8)
    padded[:, :, :3] = f
    tel = glidepath.read_telemetry(nominal / "telemetry.csv")[30]
    recs = []
    for frame in (f, padded[:, :, :3]):
        m = glidepath.Monitor(nominal / "camera.json", nominal / "refs", nominal / "runway.json")
        recs.append(m.step(frame, tel))
    for r in recs:
        r.pop("ms")
    assert recs[0] == recs[1]
    assert recs[0]["detected"]


def test_frame_errors(nominal):
    m = glidepath.Monitor(nominal / "camera.json", nominal / "refs")
    with pytest.raises(ValueError, match=r"the image is 100x50 but the camera is 480x270"):
        m.step(np.zeros((50, 100, 3), np.uint8))
    with pytest.raises(ValueError, match=r"expected shape \(height, width, 3\)"):
        m.step(np.zeros((270, 480), np.uint8))
    with pytest.raises(TypeError, match="expected dtype uint8, got float32"):
        m.step(np.zeros((270, 480, 3), np.float32))
    with pytest.raises(TypeError, match="expected a numpy uint8 array"):
        m.step([[1, 2, 3]])
    assert m.frames == 0, "a refused frame is not a frame"


def test_telemetry_errors(nominal):
    m = glidepath.Monitor(nominal / "camera.json", nominal / "refs")
    t = dict(glidepath.read_telemetry(nominal / "telemetry.csv")[0])
    bad = dict(t, speed=3)
    with pytest.raises(ValueError, match="unknown key 'speed'"):
        m.step(None, bad)
    missing = {k: v for k, v in t.items() if k != "alt_m"}
    with pytest.raises(ValueError, match="missing key 'alt_m'"):
        m.step(None, missing)
    with pytest.raises(TypeError, match=r"telemetry\['lat_deg'\]: expected a number, got str"):
        m.step(None, dict(t, lat_deg="51"))
    with pytest.raises(TypeError, match="expected a dict or None, got list"):
        m.step(None, [1, 2])
    # An unknown track (None, NaN or left out) places no flight-path point; an
    # unknown ground speed does not stop the track from placing it.
    no_track = {k: v for k, v in t.items() if k != "track_deg"}
    for unknown in (dict(t, track_deg=None), dict(t, track_deg=math.nan), no_track):
        assert m.step(None, unknown)["flight_path_point"] is None
    known = m.step(None, t)["flight_path_point"]
    assert known is not None
    assert m.step(None, dict(t, ground_speed_mps=None))["flight_path_point"] == known


def test_config(nominal, tmp_path):
    cam, refs = nominal / "camera.json", nominal / "refs"
    glidepath.Monitor(cam, refs, config=ROOT / "docs" / "glidepath.toml")
    glidepath.Monitor(cam, refs, config={"threads": 1, "decision": {"mode": "paper"}})
    with pytest.raises(glidepath.GlidepathError, match="thredas"):
        glidepath.Monitor(cam, refs, config={"thredas": 1})
    with pytest.raises(glidepath.GlidepathError, match=r"config \(a dict\): key `threads`: must be"):
        glidepath.Monitor(cam, refs, config={"threads": 0})
    with pytest.raises(ValueError, match=r"config\['sift'\]: None has no TOML form"):
        glidepath.Monitor(cam, refs, config={"sift": None})
    with pytest.raises(TypeError, match="config: expected a path to a TOML file, a dict or None"):
        glidepath.Monitor(cam, refs, config=3)
    toml = tmp_path / "bad.toml"
    toml.write_text("threads = 'many'\n")
    with pytest.raises(glidepath.GlidepathError, match="bad.toml"):
        glidepath.Monitor(cam, refs, config=toml)


def test_errors_carry_the_cli_message(tmp_path, nominal):
    """A Rust error is a GlidepathError with the command line's message."""
    cam = tmp_path / "camera.json"
    cam.write_text('{"width": 480, "height": 270, "fx": -1, "fy": 400, "cx": 240, "cy": 135}')
    with pytest.raises(glidepath.GlidepathError) as e:
        glidepath.Monitor(cam, nominal / "refs")
    message = str(e.value)
    assert "camera.json" in message and "fx" in message, message
    code, _, err = cli("run", "--camera", cam, "--refs", nominal / "refs", "--video",
                       tmp_path / "none.mp4", "--out", tmp_path / "r.csv", "-q")
    assert code != 0
    assert message in err, (message, err)

    with pytest.raises(glidepath.GlidepathError) as e:
        glidepath.Monitor(nominal / "camera.json", tmp_path / "no_refs")
    message = str(e.value)
    assert "references.json" in message, message
    code, _, err = cli("run", "--camera", nominal / "camera.json", "--refs",
                       tmp_path / "no_refs", "--out", tmp_path / "r.csv", "-q")
    assert code != 0
    assert message in err, (message, err)


# --- evaluate ----------------------------------------------------------------


def test_evaluate_known_answers():
    """The hand-made example's answers (examples/README.md)."""
    rep = glidepath.evaluate(EXAMPLES / "tiny_clear")
    assert rep["name"] == "tiny_clear" and rep["label"] == "clear"
    counts = [
        (b["class_correct"], b["located_correct"], b["frames"])
        for b in rep["bins"]
    ]
    assert counts == [(3, 3, 3), (1, 1, 2), (2, 1, 3), (2, 2, 2)]
    assert rep["missing_frames"] == [5]
    assert rep["ms_p95"] == 41.5
    assert rep["final_decision"]["frame"] == 9
    assert rep["final_decision"]["correct"] is True
    rep = glidepath.evaluate(EXAMPLES / "tiny_crosswind")
    assert rep["false_positive_rate"] == 1.0


def test_evaluate_is_glidepath_eval():
    code, out, err = cli("eval", EXAMPLES / "tiny_clear", "--json")
    assert code == 0, err
    assert glidepath.evaluate(EXAMPLES / "tiny_clear") == json.loads(out)["scenarios"][0]


def test_evaluate_records_and_csv_agree(tmp_path):
    """A list of records scores as the results.csv holding them."""
    src = EXAMPLES / "tiny_clear" / "results.csv"
    with open(src, newline="") as f:
        rows = list(csv.DictReader(f))
    records = []
    for r in rows:
        box = tuple(float(r[k]) for k in ("x0", "y0", "x1", "y1"))
        records.append({
            "frame": int(r["frame"]),
            "detected": r["detected"] == "1",
            "bbox": box if r["detected"] == "1" else None,
            "source": r["source"],
            "ms": float(r["ms"]),
            "counter": int(r["counter"]),
            "decision": r["decision"],
        })
    assert glidepath.evaluate(EXAMPLES / "tiny_clear", records) == glidepath.evaluate(
        EXAMPLES / "tiny_clear", src
    )
    with pytest.raises(ValueError, match=r"results\[0\]: missing key 'decision'"):
        glidepath.evaluate(EXAMPLES / "tiny_clear", [{"frame": 0, "detected": True}])


def test_evaluate_errors(tmp_path):
    with pytest.raises(glidepath.GlidepathError, match="truth.csv"):
        glidepath.evaluate(tmp_path)
    shutil.copytree(EXAMPLES / "tiny_clear", tmp_path / "s")
    (tmp_path / "s" / "results.csv").write_text("frame,detected\n0,1\n")
    with pytest.raises(glidepath.GlidepathError, match="results.csv"):
        glidepath.evaluate(tmp_path / "s")
    with pytest.raises(TypeError, match="results: expected a path to results.csv"):
        glidepath.evaluate(tmp_path / "s", 3)


def test_read_telemetry():
    rows = glidepath.read_telemetry(EXAMPLES / "tiny_clear" / "telemetry.csv")
    assert len(rows) == 10
    assert rows[1]["frame"] == 1 and rows[1]["time_s"] == 4.333
    assert rows[0]["landing_active"] is True
    with pytest.raises(glidepath.GlidepathError, match="nothing.csv"):
        glidepath.read_telemetry(EXAMPLES / "nothing.csv")
