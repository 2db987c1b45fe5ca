"""S1 loads beside literature anchors (notebook 6; ``data/literature/s1_anchors.csv``).

:func:`anchors` reads the cited rows; :func:`wilke_forces` converts Wilke et al.'s (1999)
pressures into axial forces with the cited factor and area
(:func:`trunkdyn.model.statics.disc_force_from_pressure`); :func:`defended_range_bw` is the
range of peak compression notebook 6 defends, in body weights; :func:`anchor_table` sets a
subject's S1 loads beside them. No number is typed in here: all come from the CSV.
"""

from __future__ import annotations

__all__ = ["anchors", "wilke_forces", "defended_range_bw", "anchor_table"]


def anchors(name: str = "s1_anchors.csv") -> dict:
    """The literature rows by key, ``value`` as float."""
    from ..io.literature import literature_rows

    return {r["key"]: {**r, "value": float(r["value"])} for r in literature_rows(name)}


def wilke_forces(rows: dict | None = None, area_cm2: float | None = None) -> dict:
    """Wilke et al.'s standing and flexed L4–L5 pressures as axial forces, N (F = P·A/1.5;
    A from the ``endplate_area`` row unless ``area_cm2`` is given), and their ratio."""
    from ..model.statics import disc_force_from_pressure

    rows = anchors() if rows is None else rows
    area = 1e-4 * (rows["endplate_area"]["value"] if area_cm2 is None else area_cm2)
    f = rows["nachemson_factor"]["value"]
    out = {k: float(disc_force_from_pressure(1e6 * rows[f"wilke_{k}"]["value"], area, f))
           for k in ("standing", "flexed")}
    out["ratio"] = rows["wilke_flexed"]["value"] / rows["wilke_standing"]["value"]
    return out


def defended_range_bw(rows: dict | None = None, gravity_m_s2: float = 9.81) -> tuple:
    """The range of an unloaded flexion's peak lumbar compression, in body weights: from the
    smaller of the musculoskeletal model's 20°-flexion compression and Wilke et al.'s
    flexed pressure converted with the small end-plate area, to that pressure converted
    with the large area; Wilke's forces divided by the weight of his 70-kg volunteer
    (rows ``endplate_area_low``/``_high``, ``wilke_mass``). Body weights, not newtons:
    Wilke's is one volunteer, the model's subjects weigh 57–77 kg (Table 6.1)."""
    rows = anchors() if rows is None else rows
    weight = rows["wilke_mass"]["value"] * gravity_m_s2
    low, high = (wilke_forces(rows, rows[f"endplate_area_{k}"]["value"])["flexed"] / weight
                 for k in ("low", "high"))
    msk = rows["msk_flexion20_compression"]["value"] / 100.0
    return min(low, msk), high


def anchor_table(loads: dict, body_weight_N: dict, rows: dict | None = None):
    """One row per subject: the model's standing, peak-flexion and maximum compression
    (``loads[k]`` with those keys, N), the maximum in body weights and whether it lies in
    :func:`defended_range_bw`, beside Wilke's converted forces and the
    musculoskeletal model's 20°-flexion L4–L5 compression in N for that subject's body
    weight (``body_weight_N[k]``)."""
    import pandas as pd

    rows = anchors() if rows is None else rows
    w = wilke_forces(rows)
    msk = rows["msk_flexion20_compression"]["value"] / 100.0
    low, high = defended_range_bw(rows)
    out = []
    for k, ld in loads.items():
        bw = ld["maximum"] / body_weight_N[k]
        out.append({"subject": k, **{f"model {q} (N)": v for q, v in ld.items()},
                    "model maximum (body weights)": bw,
                    f"within {low:.2f}-{high:.2f} BW": bool(low <= bw <= high),
                    "model peak / standing": ld["at peak flexion"] / ld["standing"],
                    "Wilke standing (N)": w["standing"], "Wilke flexed (N)": w["flexed"],
                    "Wilke flexed / standing": w["ratio"],
                    "MSK model 20 deg flexion (N)": msk * body_weight_N[k]})
    return pd.DataFrame(out).set_index("subject")
