"""glidepath from Python: the runway monitor of a fixed-wing approach.

The same monitor, simulator and scoring as the ``glidepath`` command line,
called in-process:

- :class:`Monitor` takes frames (numpy ``uint8`` arrays, height x width x 3,
  RGB) and telemetry dicts one at a time and returns each frame's record as
  a dict (the columns of ``results.csv`` and more);
- :func:`sim` renders a simulated approach scenario, as ``glidepath sim``;
- :func:`evaluate` scores results against a scenario's ``truth.csv``, as
  ``glidepath eval --json``;
- :func:`read_frame` and :func:`read_telemetry` read a scenario's frames and
  ``telemetry.csv`` as the command line does.

Errors from the Rust crates (a missing or invalid file, a bad configuration)
raise :class:`GlidepathError` with the command line's message; a wrong
argument type raises ``TypeError`` and a wrong argument value ``ValueError``.
"""

from ._glidepath import (
    GlidepathError,
    Monitor,
    evaluate,
    read_frame,
    read_telemetry,
    sim,
)

__all__ = [
    "GlidepathError",
    "Monitor",
    "evaluate",
    "read_frame",
    "read_telemetry",
    "sim",
]
