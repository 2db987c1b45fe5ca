"""Stage ``tables_6``: Tables 6.4 (maximum activation per group) and 6.5 (maximum S1
compression and shear) from the per-subject muscle-force results, beside the
dissertation's."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import read_netcdf, write_text_atomic
from ..io.published import published_rows

__all__ = ["tables_6", "result_paths"]

_HEADER = ["table", "subject", "quantity", "trunkdyn", "dissertation", "synthetic_kinematics"]


def result_paths(results_dir, subjects) -> list[Path]:
    """``<results_dir>/sub<k>.nc`` of every subject, each of which must exist."""
    paths = [Path(results_dir) / f"sub{k}.nc" for k in subjects]
    missing = [str(p) for p in paths if not p.exists()]
    if missing:
        raise InputError(f"no muscle-force result for {', '.join(missing)}; run "
                         f"`trunkdyn muscle-forces` (or `dvc repro`) first")
    return paths


def tables_6(result_files, out_csv) -> list[dict]:
    """Tables 6.4 (maximum activation per group, %) and 6.5 (maximum compression and shear,
    N): the compendium's value beside the dissertation's for every subject."""
    t64 = {int(r["subject"]): r for r in published_rows("table_6_4.csv")}
    t65 = {int(r["subject"]): r for r in published_rows("table_6_5.csv")}
    rows = []
    for path in result_files:
        ds = read_netcdf(path, stage="muscle_forces")
        sid = int(ds.attrs["subject"])
        syn = int(ds.attrs["synthetic"])
        for g in [str(v) for v in ds["group"].values]:
            printed = t64.get(sid, {}).get(f"{g}_pct")
            rows.append({"table": "6.4", "subject": sid, "quantity": f"{g} max activation %",
                         "trunkdyn": round(100 * float(ds["group_activation"].sel(group=g)
                                                       .max()), 2),
                         "dissertation": "" if printed in (None, "") else float(printed),
                         "synthetic_kinematics": syn})
        present = {str(v) for v in ds["group"].values}
        for col in t64.get(sid, {}):
            g = col[:-4] if col.endswith("_pct") else None
            if g and g not in present:
                rows.append({"table": "6.4", "subject": sid, "quantity": f"{g} max activation %",
                             "trunkdyn": "absent from the muscle geometry",
                             "dissertation": float(t64[sid][col]),
                             "synthetic_kinematics": syn})
        for name, var, col in (("max compression N", "s1_compression_N",
                                "max_compression_N"),
                               ("max shear N", "s1_shear_N", "max_shear_N")):
            val = float(np.abs(ds[var]).max())
            rows.append({"table": "6.5", "subject": sid, "quantity": name,
                         "trunkdyn": round(val, 2),
                         "dissertation": float(t65[sid][col]) if sid in t65 else "",
                         "synthetic_kinematics": syn})
    lines = ["# Tables 6.4 and 6.5: trunkdyn (SYNTHETIC kinematics unless stated) beside "
             "the dissertation", ",".join(_HEADER)]
    lines += [",".join(str(r[h]) for h in _HEADER) for r in rows]
    write_text_atomic(out_csv, "\n".join(lines) + "\n")
    return rows
