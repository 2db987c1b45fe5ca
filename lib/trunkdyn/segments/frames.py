"""Thorax and pelvis frames from markers, and segment rotations in one axis convention.

Every frame is returned as a segment-to-lab rotation matrix (frame, 3, 3) whose columns
are the segment's axes in the lab, in the convention of the dissertation's sensors
(:mod:`trunkdyn.kinematics`): **x along the trunk pointing up, y anterior, z to the
left**. With that convention the Z-Y'-X'' angles of the thorax relative to the pelvis
are flexion (about the medio-lateral axis, forward positive), lateral bend (about the
anterior axis, to the right positive) and axial rotation (about the long axis, to the
left positive).

Frames from markers
-------------------
- **Pelvis** (Plug-in Gait; Davis et al. 1991): origin midway between the ASIS. The
  medio-lateral axis points from RASI to LASI; the anterior axis is perpendicular to it,
  in the plane of the ASIS and the back point (the midpoint of LPSI and RPSI, or SACR),
  pointing from the back point forward; the long axis completes the right-handed set.
- **Thorax, Plug-in Gait**: the long axis points from the midpoint of STRN and T10 to the
  midpoint of CLAV and C7; the anterior axis is perpendicular to it, in the plane of that
  axis and the line from the midpoint of T10 and C7 to the midpoint of STRN and CLAV; the
  medio-lateral axis completes the set. (Vicon's ``TRX`` segment is this frame with the
  long and lateral axes reversed; the reversal cancels in the angles.)
- **Thorax, ISB** (Wu et al. 2005; IJ = CLAV, PX = STRN): the long axis points from the
  midpoint of PX and T8 to the midpoint of IJ and C7; the medio-lateral axis is
  perpendicular to the plane of IJ, C7 and the PX-T8 midpoint; the anterior axis
  completes the set.
- **A sensor as three markers** ``<label>_O``, ``_X``, ``_Y`` (the layout
  :func:`trunkdyn.io.c3d.write_c3d` writes): x̂ from O to X, ŷ the part of O→Y
  perpendicular to x̂, ẑ = x̂ × ŷ; the sensor's own axes, as the sensor export gives them.

The units of the marker positions play no part: only directions are used.

Segment rotations
-----------------
The 3×3 block of a ROTATION segment is segment-to-lab (its columns are the segment's
axes). The dissertation's sensors (segments ``T10``, ``S1``) are already in the
convention above. Visual3D's segments (``torso``, ``thorax``, ``pelvis``; also those of
Theia3D exports) have x to the right, y anterior and z up, so their columns are reordered
to (z, y, −x) (:data:`VISUAL3D_TO_TRUNK`).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["VISUAL3D_TO_TRUNK", "pelvis_frame", "thorax_pig", "thorax_isb", "sensor_frame",
           "to_trunk_axes"]

#: Column map from Visual3D's segment axes (x right, y anterior, z up) to the trunk
#: convention (x up, y anterior, z left): M_trunk = M_visual3d @ VISUAL3D_TO_TRUNK.
VISUAL3D_TO_TRUNK = np.array([[0.0, 0.0, -1.0],
                              [0.0, 1.0, 0.0],
                              [1.0, 0.0, 0.0]])

#: Relative length below which a vector, or a cross product, defines no axis.
_DEGENERATE = 1e-6


def _unit(v: np.ndarray, scale: np.ndarray, *, what: str, source, frame_number) -> np.ndarray:
    """``v / |v|`` row by row; an InputError naming the first frame where ``|v|`` is
    below ``_DEGENERATE × scale`` (coincident or collinear markers)."""
    n = np.linalg.norm(v, axis=-1)
    bad = ~(n > _DEGENERATE * scale)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(f"{what} ({int(bad.sum())} frame(s) in all)", source=source,
                         where=f"frame {frame_number(k)}")
    return v / n[:, None]


def _span(*points) -> np.ndarray:
    """A length scale per frame: the largest distance of the points from their mean."""
    p = np.stack(points)
    return np.linalg.norm(p - p.mean(axis=0), axis=-1).max(axis=0)


def _frame(up, anterior, left) -> np.ndarray:
    return np.stack([up, anterior, left], axis=-1)


def pelvis_frame(lasi, rasi, back, *, source=None, frame_number=lambda k: k + 1):
    """Pelvis frame from the ASIS and a back point (mid-PSIS or SACR), see module docstring."""
    scale = _span(lasi, rasi, back)
    left = _unit(lasi - rasi, scale, what="LASI and RASI coincide: no pelvis axis",
                 source=source, frame_number=frame_number)
    fwd = 0.5 * (lasi + rasi) - back
    fwd = fwd - np.einsum("fi,fi->f", fwd, left)[:, None] * left
    fwd = _unit(fwd, scale, what="the back point of the pelvis lies on the line of the ASIS",
                source=source, frame_number=frame_number)
    return _frame(np.cross(fwd, left), fwd, left)


def thorax_pig(c7, t10, clav, strn, *, source=None, frame_number=lambda k: k + 1):
    """Plug-in Gait thorax frame from C7, T10, CLAV and STRN, see module docstring."""
    scale = _span(c7, t10, clav, strn)
    up = _unit(0.5 * (clav + c7) - 0.5 * (strn + t10), scale,
               what="the thorax markers CLAV/C7 and STRN/T10 have the same midpoint",
               source=source, frame_number=frame_number)
    ahead = 0.5 * (clav + strn) - 0.5 * (t10 + c7)
    left = _unit(np.cross(up, ahead), scale,
                 what="the thorax markers lie on one line: no anterior direction",
                 source=source, frame_number=frame_number)
    return _frame(up, np.cross(left, up), left)


def thorax_isb(c7, t8, ij, px, *, source=None, frame_number=lambda k: k + 1):
    """ISB thorax frame (Wu et al. 2005) from C7, T8, IJ and PX, see module docstring."""
    scale = _span(c7, t8, ij, px)
    low = 0.5 * (px + t8)
    up = _unit(0.5 * (ij + c7) - low, scale,
               what="the thorax markers IJ/C7 and PX/T8 have the same midpoint",
               source=source, frame_number=frame_number)
    left = _unit(np.cross(ij - c7, low - c7), scale,
                 what="IJ, C7 and the PX-T8 midpoint lie on one line: no thorax plane",
                 source=source, frame_number=frame_number)
    return _frame(up, np.cross(left, up), left)


def sensor_frame(o, x, y, *, name: str, source=None, frame_number=lambda k: k + 1):
    """Sensor axes from markers O, X (on the x axis) and Y (in the x-y plane)."""
    scale = _span(o, x, y)
    what = (f"markers {name}_O, {name}_X, {name}_Y coincide or are collinear, so they "
            "define no sensor axes")
    ex = _unit(x - o, scale, what=what, source=source, frame_number=frame_number)
    vy = y - o
    ey = _unit(vy - np.einsum("fi,fi->f", vy, ex)[:, None] * ex, scale, what=what,
               source=source, frame_number=frame_number)
    return np.stack([ex, ey, np.cross(ex, ey)], axis=-1)


def to_trunk_axes(mats: np.ndarray, convention: str) -> np.ndarray:
    """Segment rotations (frame, 3, 3) in the trunk convention: ``"sensor"`` as they are,
    ``"visual3d"`` with the columns reordered (:data:`VISUAL3D_TO_TRUNK`)."""
    if convention == "sensor":
        return mats
    if convention == "visual3d":
        return mats @ VISUAL3D_TO_TRUNK
    raise ValueError(f"unknown axis convention {convention!r}")
