"""Intervertebral discs as axial, shear and rotational springs and dampers (eqs. 5.4–5.6).

For the disc between a lower body i (or the pelvis) and the upper body j, the vector
LU from the centre of the lower body's upper end plate to the upper body's origin is,
in the lower body's frame, exactly the upper body's translation (y_j, z_j) (eq. 5.3).
The disc axes bisect the angle A = θ_j − θ_i between the two end plates (Figure 5.4):
X_d = R(A/2)·(1, 0) along the mid-plane, Y_d = R(A/2)·(0, 1) normal to it, so

    shear  l_x = LU · X_d = y cos(A/2) − z sin(A/2)
    axial  l_y = LU · Y_d = y sin(A/2) + z cos(A/2)

This is eq. 5.5 (l_y = |LU| sin q, l_x = |LU| cos q with q = π − (A/2 + b), b the angle
between LU and the upper body's y axis) written without the inverse cosine, which loses
the sign of b; the two agree wherever the arccos form is defined (tested). The
rotational deformation is A − θ_r (eq. 5.6); for the L5–S1 disc θ_i = 0.

Units: SI. The dissertation's values (Chapter 6, "Model") are 200 N/mm, 150 N/mm,
50 N·m/rad and 2 N·s/mm, 1.5 N·s/mm, 0.5 N·m·s/rad.
"""

from __future__ import annotations

import numpy as np

from ..config import DEFAULTS, DiscProperties
from .geometry import N_BODIES, theta_index, y_index, z_index

__all__ = ["DiscProperties", "DISC_PROPERTIES", "deformation", "deformations",
           "disc_energy", "disc_dissipation"]

#: The study's disc properties (``model.discs`` of params.yaml, :class:`trunkdyn.config.
#: DiscProperties`: 200 N/mm, 150 N/mm, 50 N·m/rad; 2 N·s/mm, 1.5 N·s/mm, 0.5 N·m·s/rad).
#: Any object with the six attributes serves (the symbolic derivation passes symbols).
DISC_PROPERTIES: DiscProperties = DEFAULTS.model.discs


def deformation(theta_lower, theta_upper, y, z, ops=np):
    """(l_x shear, l_y axial, A rotation) of one disc (eq. 5.5); lengths in m, A in rad."""
    a = theta_upper - theta_lower
    c, s = ops.cos(a / 2), ops.sin(a / 2)
    return (y * c - z * s, y * s + z * c, a)


def deformations(q, ops=np) -> list[tuple]:
    """Deformations of the six discs, in body order (the disc below each body)."""
    out = []
    for j in range(N_BODIES):
        lower = q[theta_index(j + 1)] if j + 1 < N_BODIES else 0.0
        out.append(deformation(lower, q[theta_index(j)], q[y_index(j)], q[z_index(j)], ops))
    return out


def disc_energy(defs, rest, props: DiscProperties = DISC_PROPERTIES):
    """Spring energy Σ ½k(l − l_r)² of all discs (eq. 5.6, V_ivd), J.

    ``rest[j]`` = (l_xr, l_yr, θ_r) of the disc below body j.
    """
    e = 0.0
    for (lx, ly, a), (rx, ry, ra) in zip(defs, rest):
        e = e + props.k_shear_N_m * (lx - rx) ** 2 / 2 + props.k_axial_N_m * (ly - ry) ** 2 / 2 \
            + props.k_rot_N_m_rad * (a - ra) ** 2 / 2
    return e


def disc_dissipation(rates, props: DiscProperties = DISC_PROPERTIES):
    """Rayleigh dissipation Σ ½c·l̇² of all discs (eq. 5.6, C_ivd), W.

    ``rates[j]`` = (l̇_x, l̇_y, Ȧ) of the disc below body j.
    """
    d = 0.0
    for lxd, lyd, ad in rates:
        d = d + props.c_shear_N_s_m * lxd ** 2 / 2 + props.c_axial_N_s_m * lyd ** 2 / 2 \
            + props.c_rot_N_m_s_rad * ad ** 2 / 2
    return d
