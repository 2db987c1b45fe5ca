"""netCDF files of the study: written atomically, byte-identical for the same content.

Every stage writes its labelled results through :func:`write_netcdf`: netCDF3
(64-bit offsets) through scipy's writer, whose bytes depend only on the content (no
library version, time stamp or HDF5 bookkeeping), so reruns give identical files and
DVC's hashes are stable. :func:`read_netcdf` reads one back into memory, naming the file
when it is missing or unreadable.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import InputError
from .atomic import atomic_path

__all__ = ["write_netcdf", "read_netcdf"]


def write_netcdf(ds, path: str | os.PathLike) -> None:
    """Write the xarray Dataset ``ds`` to ``path`` atomically (temp file, then rename)."""
    with atomic_path(path, suffix=".nc") as tmp:
        ds.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")


def read_netcdf(path: str | os.PathLike, *, stage: str | None = None):
    """The Dataset of ``path``, loaded into memory (the file is closed on return).

    Raises
    ------
    InputError
        No such file (naming the DVC ``stage`` that writes it, if given), or not a netCDF
        file the scipy engine reads.
    """
    import xarray as xr

    p = Path(path)
    if not p.is_file():
        hint = f" (run `dvc repro {stage}`)" if stage else ""
        raise InputError(f"no such file{hint}", source=str(p))
    try:
        with xr.open_dataset(p, engine="scipy") as ds:
            return ds.load()
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"is not a readable netCDF3 file ({exc})", source=str(p)) from None
