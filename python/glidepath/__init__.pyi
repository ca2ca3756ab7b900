"""Type stubs of glidepath (the extension module glidepath._glidepath)."""

import os
from pathlib import Path
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]

__all__ = [
    "GlidepathError",
    "Monitor",
    "evaluate",
    "read_frame",
    "read_telemetry",
    "sim",
]

class GlidepathError(Exception):
    """An error from glidepath's Rust crates (a file that is missing or
    invalid, a bad configuration, unusable references); the message is the
    command line's."""

class Telemetry(TypedDict, total=False):
    """One telemetry sample: the columns of telemetry.csv. ``frame`` is
    accepted and ignored; ``time_s``, ``ground_speed_mps`` and ``track_deg``
    may be left out or None; the others are required."""

    frame: int
    time_s: Optional[float]
    lat_deg: float
    lon_deg: float
    alt_m: float
    roll_deg: float
    pitch_deg: float
    heading_deg: float
    ground_speed_mps: Optional[float]
    track_deg: Optional[float]
    landing_active: Union[bool, int]

class Pose(TypedDict):
    """Position relative to the runway from the detected polygon alone."""

    along_m: float
    lateral_m: float
    height_m: float
    glide_deviation_deg: float

_Point = Tuple[float, float]

class FrameRecord(TypedDict):
    """What :meth:`Monitor.step` returns for one frame."""

    frame: int
    time_s: float
    decision: Literal["LAND", "ABORT", "STANDBY"]
    active: bool
    detected: bool
    bbox: Optional[Tuple[float, float, float, float]]
    corners: Optional[Tuple[_Point, _Point, _Point, _Point]]
    source: Literal["detect", "track", "none"]
    counter: int
    gate_passed: bool
    reference: Optional[int]
    inliers: Optional[int]
    matches: Optional[int]
    confidence: float
    distance_m: Optional[float]
    height_m: Optional[float]
    static_point: _Point
    flight_path_point: Optional[_Point]
    pose: Optional[Pose]
    note: Optional[str]
    ms: float

class Monitor:
    """The monitor for one flight, as ``glidepath run`` builds it.

    ``camera`` is the path of camera.json, ``refs`` the references'
    directory (with references.json), ``runway`` the path of runway.json or
    None (the decision is then advisory), ``config`` the path of a TOML file
    like docs/glidepath.toml, a dict of its tables, or None for the
    defaults. ``fps`` times the frames that have no ``time_s`` of their own.
    """

    def __init__(
        self,
        camera: _Path,
        refs: _Path,
        runway: Optional[_Path] = None,
        config: Union[_Path, Mapping[str, Any], None] = None,
        *,
        fps: float = 30.0,
    ) -> None: ...
    def step(
        self,
        frame: Optional[npt.NDArray[np.uint8]],
        telemetry: Optional[Mapping[str, Any]] = None,
        *,
        time_s: Optional[float] = None,
    ) -> FrameRecord:
        """Processes the next frame (numpy uint8, shape (height, width, 3),
        RGB, the camera's size; None for a frame that could not be read) and
        returns its record."""
        ...
    @property
    def frames(self) -> int:
        """The number of frames stepped so far (the next frame's number)."""
        ...
    @property
    def size(self) -> Tuple[int, int]:
        """The camera's image size as (width, height)."""
        ...

def sim(
    out: _Path,
    *,
    profile: Literal["nominal", "crosswind", "off-track", "turn-onto-final", "go-around"] = "nominal",
    weather: Literal["clear", "haze", "fog", "rain", "dusk", "night"] = "clear",
    seed: int = 1,
    scene_seed: Optional[int] = None,
    frames: int = 200,
    fps: float = 5.0,
    width: int = 1280,
    height: int = 720,
    hfov: float = 56.0,
    runway: Optional[_Path] = None,
    refs: bool = False,
    png: bool = False,
    textures: Optional[str] = None,
) -> Path:
    """Renders a simulated approach into the new or empty directory ``out``,
    as ``glidepath sim``; returns ``out``."""
    ...

def evaluate(
    scenario: _Path,
    results: Union[_Path, Sequence[Mapping[str, Any]], None] = None,
) -> Dict[str, Any]:
    """Scores results (a results.csv path, a list of :meth:`Monitor.step`
    records, or None for SCENARIO/results.csv) against the scenario's
    truth.csv, as ``glidepath eval --json``."""
    ...

def read_frame(path: _Path) -> npt.NDArray[np.uint8]:
    """Reads a PNG or JPEG as a uint8 array of shape (height, width, 3), RGB."""
    ...

def read_telemetry(path: _Path) -> List[Telemetry]:
    """Reads telemetry.csv as a list of dicts that :meth:`Monitor.step` takes."""
    ...
