"""The thorax and the pelvis of a recording: from sensors, segment rotations or markers.

The stability pipeline (:mod:`trunkdyn.kinematics`) takes two orientations per frame, the
dissertation's T10 and S1 sensors. This package gets them from what other labs record:

- :mod:`~trunkdyn.segments.labels`: the anatomical roles (C7, T10, CLAV, STRN, LASI, ...)
  and how a file's labels are matched to them (aliases, subject prefixes, a marker map);
- :mod:`~trunkdyn.segments.frames`: the Plug-in Gait and ISB thorax and the pelvis from
  markers, and segment rotations (sensor or Visual3D axes) in one axis convention;
- :mod:`~trunkdyn.segments.gaps`: trimming missing frames at the ends and filling short
  gaps by cubic splines;
- :mod:`~trunkdyn.segments.recording`: a C3D file's content as the two-segment recording.

:func:`read_recording` reads any supported file: a sensor export (Appendix B) as it is, a
C3D file through :func:`trunkdyn.io.c3d.read_c3d` and
:func:`~trunkdyn.segments.recording.c3d_recording`. Either way the result is the Dataset
of :func:`trunkdyn.io.validate.sensor_dataset`: ``rotation`` (sensor, time, row, col),
sensor ``T10`` the thorax and ``S1`` the pelvis.
"""

from __future__ import annotations

import os

from ..config import DEFAULTS
from ..errors import InputError
from .labels import MAP_ROLES, MARKER_ROLES, SEGMENT_ROLES
from .recording import SEGMENT_PAIRS, c3d_recording

__all__ = ["MAP_ROLES", "MARKER_ROLES", "SEGMENT_ROLES", "SEGMENT_PAIRS", "c3d_recording",
           "read_marker_map", "read_recording"]


def read_marker_map(path) -> dict[str, str]:
    """The ``{ROLE: label}`` map of a ``--markers`` file (roles :data:`MAP_ROLES`)."""
    from ..io.marker_map import read_marker_map as _read

    return _read(path, roles=MAP_ROLES)


def read_recording(path: str | os.PathLike, *, markers=None, fs: float | None = None,
                   max_gap_s: float = DEFAULTS.preprocess.max_gap_s,
                   rigid_tolerance_mm: float = DEFAULTS.preprocess.rigid_tolerance_mm):
    """Read a recording's thorax and pelvis: a ``.c3d`` file or a sensor export.

    Parameters
    ----------
    path : path-like
        ``.c3d`` (any case), else a sensor export (:func:`trunkdyn.io.read_sensor_export`).
    markers : path-like or dict, optional
        C3D only: a marker map file (``ROLE: label`` lines) or the mapping itself.
    fs : float, optional
        Expected sampling rate, Hz: checked against the file's, and used where the file
        gives none (a sensor export without a ``sampling_rate_hz`` header line is taken
        as 100 Hz otherwise, Chapter 3).
    max_gap_s : float
        C3D only: longest gap filled, s (:class:`trunkdyn.config.Preprocess`).
    rigid_tolerance_mm : float
        C3D markers only: frames in which a segment's markers are not rigid to this
        tolerance are gaps (:mod:`trunkdyn.segments.rigidity`).

    Raises
    ------
    InputError
        As the readers; a marker map given for a sensor export.
    """
    if str(path).lower().endswith(".c3d"):
        from ..io.c3d import read_c3d

        mapping = (read_marker_map(markers) if isinstance(markers, (str, os.PathLike))
                   else markers)
        return c3d_recording(read_c3d(path), markers=mapping, fs=fs, max_gap_s=max_gap_s,
                             rigid_tolerance_mm=rigid_tolerance_mm)
    if markers is not None:
        raise InputError("a marker map (--markers) applies to C3D files only", source=str(path))
    from ..io import read_sensor_export

    return read_sensor_export(path, fs=fs)
