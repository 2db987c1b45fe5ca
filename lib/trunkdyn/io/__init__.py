"""Readers and writers. Each format's validation lives next to its reader.

- :func:`read_sensor_export` / :func:`write_sensor_export`: the sensor export of Appendix B.
- :func:`read_c3d`: C3D files (via ``ezc3d``), see :mod:`trunkdyn.io.c3d` for the content read.
- :func:`read_recording`: either of the above, chosen by file suffix.
- :func:`read_series`: a one-column CSV, ``-`` (stdin) or ``.npy`` series.
- :func:`write_netcdf` / :func:`read_netcdf`: the study's labelled results.
"""

from .atomic import atomic_path, write_text_atomic
from .netcdf import read_netcdf, write_netcdf
from .sensor_export import read_sensor_export, write_sensor_export
from .series import read_series

__all__ = ["atomic_path", "write_text_atomic", "read_sensor_export", "write_sensor_export",
           "read_series", "read_c3d", "read_recording", "write_netcdf", "read_netcdf"]


def read_c3d(path, **kwargs):
    """Read a two-sensor recording from C3D; see :func:`trunkdyn.io.c3d.read_c3d`."""
    from .c3d import read_c3d as _read_c3d  # ezc3d is imported only when needed

    return _read_c3d(path, **kwargs)


def read_recording(path, **kwargs):
    """Read a two-sensor recording: ``.c3d`` through :func:`read_c3d`, anything else as a
    sensor export (:func:`read_sensor_export`)."""
    if str(path).lower().endswith(".c3d"):
        return read_c3d(path, **kwargs)
    return read_sensor_export(path, **kwargs)
