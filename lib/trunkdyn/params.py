"""Study parameters: the dissertation's defaults, overridable from ``params.yaml``.

``params.yaml`` mirrors :data:`DEFAULTS` section by section; :func:`load_params` merges a
file over the defaults and checks every key and type, naming the offending key.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path

import yaml

from . import kinematics as kin
from . import stability as st
from . import sensitivity as _sens
from .errors import InputError
from .optimize.formulation import APPENDIX_B_BOUNDS as _BOUNDS
from .synth.cohort import SynthParams

__all__ = ["DEFAULTS", "load_params", "synth_params", "cohort_subjects", "model_options"]

DEFAULTS: dict = {
    "preprocess": {
        "cutoff_hz": kin.FILTER_CUTOFF_HZ,      # Ch. 3: 10 Hz low-pass
        "order": kin.FILTER_ORDER,              # Ch. 3: 2nd-order Butterworth
        "drop_first": kin.DROP_FIRST,           # Ch. 3: first five cycles removed
        "keep": kin.KEEP_CYCLES,                # Ch. 3: 20 cycles analysed
        "drop_last": kin.DROP_LAST,             # Ch. 3: last five cycles removed
        "resample": kin.RESAMPLE_LENGTH,        # Ch. 3: 6000 samples per 20 cycles
        "angles": "relative",                   # relative | appendix_b
    },
    "stability": {
        "dt_s": st.DT_S,                        # Appendix B: time = sample / 150
        "dim": st.DIM,                          # Ch. 3: n = 6
        "delay_samples": st.DELAY_SAMPLES,      # Ch. 3: Td = 200 ms
        "theiler_samples": None,                # None: mean period (Rosenstein 1993)
        "horizon_s": st.HORIZON_S,              # Appendix B: curve plotted to 4
        "fit_s": list(st.FIT_S),                # Appendix B: fit 0-1.5
        "cycle_period_s": 2.0,                  # Ch. 3: 30 cycles per minute
        "fnn_max_dim": st.FNN_MAX_DIM,
        "fnn_rtol": st.FNN_RTOL,                # Kennel et al. 1992
        "fnn_atol": st.FNN_ATOL,                # Kennel et al. 1992
        "fnn_threshold": st.FNN_THRESHOLD,
        "ami_bins": st.AMI_BINS,
        "ami_smooth": st.AMI_SMOOTH,
    },
    # trunkdyn.sensitivity: λmax and the fatigue ANOVA for other n, Td and fit windows,
    # one at a time around the stability section's defaults (Ch. 3, Discussion:
    # n and Td were fixed for every trial).
    "sensitivity": {
        "dims": list(_sens.DEFAULT_DIMS),                      # n; Ch. 3: FNN range 3-7
        "delays_samples": list(_sens.DEFAULT_DELAYS_SAMPLES),  # samples at 1/150 s
        "fit_start_ms": list(_sens.DEFAULT_FIT_START_MS),      # ms, fit window starts
        "fit_end_ms": list(_sens.DEFAULT_FIT_END_MS),          # ms, fit window ends
        "grid": True,                                          # also every n × Td
    },
    "cohort": {
        # Ch. 3: ten subjects; conditions fatigue × task × pelvis (2 replicates each).
        "subjects": [f"S{k:02d}" for k in range(1, 11)],
        "conditions": [f"{f}_{t}_{p}" for f in ("before", "after")
                       for t in ("symmetric", "asymmetric") for p in ("constrained", "free")],
    },
    "synth": {k: (list(v) if isinstance(v, tuple) else v)
              for k, v in SynthParams().__dict__.items() if k != "n_subjects"},
    # Chapters 5-6: the trunk model (sources in lib/trunkdyn/model and params.yaml).
    "model": {
        "subjects": [1, 2, 3, 4, 5],       # Ch. 6: the five modelled subjects (Table 6.1)
        "gravity_m_s2": 9.81,
        "k_axial_N_m": 200e3,              # Ch. 6: 200 N/mm
        "k_shear_N_m": 150e3,              # Ch. 6: 150 N/mm
        "k_rot_N_m_rad": 50.0,             # Ch. 6: 50 N·m/rad
        "c_axial_N_s_m": 2e3,              # Ch. 6: 2 N·s/mm
        "c_shear_N_s_m": 1.5e3,            # Ch. 6: 1.5 N·s/mm
        "c_rot_N_m_s_rad": 0.5,            # Ch. 6: 0.5 N·m·s/rad
        "muscle_stress_Pa": 46e4,          # eq. 5.10: 46 N/cm²
        "stiffness_gain": 10.0,            # eq. 5.10 q (Cholewicki & McGill 1996)
        "damping_gain_s": 0.5,             # eq. 5.10 c (Hill 1938 slope)
        # per subject 1-5: cycle_start | upright | mean (subject 2's cycle is infeasible
        # with cycle_start; see params.yaml)
        "rest_posture": ["cycle_start", "upright", "cycle_start", "cycle_start", "cycle_start"],
        "project_oblique_force": False,    # scale oblique PCSA by sagittal fraction
    },
    "muscle_forces": {
        "scheme": "simultaneous",          # simultaneous | per-step
        "n_steps": 60,                     # Appendix B: 60 steps per cycle
        "per_step_look_ahead": 8,          # steps; 1 = Appendix B's step-alone scheme
        "cost_sin_coefficient": 37.0,      # eq. 5.18 (Appendix B code: 18.5)
        "cost_cos_coefficient": 55.5,      # eq. 5.18
        **{f"{name}_{side}": list(getattr(_BOUNDS, name)[k])
           for name in ("y_mm", "vy_mm_s", "ay_mm_s2", "z_mm", "vz_mm_s", "az_mm_s2")
           for k, side in enumerate(("lower", "upper"))},
        "ipopt_tol": 1e-8,
    },
    # Where per-trial work runs (trunkdyn.parallel); never changes a result.
    "compute": {
        "scheduler_address": None,         # None: local; else a Dask scheduler, tcp://host:8786
        "workers": 2,                      # local worker processes; 0 or 1: in-process
    },
}

# Keys whose default is None: the type a value must have when one is given.
_NULLABLE = {"stability.theiler_samples": int, "compute.scheduler_address": str}

# Text keys (or lists of text) with a fixed set of values.
_CHOICES = {
    "preprocess.angles": ("relative", "appendix_b"),
    "model.rest_posture": ("cycle_start", "upright", "mean"),
    "muscle_forces.scheme": ("simultaneous", "per-step"),
}


def _check_choice(where: str, value: str) -> None:
    allowed = _CHOICES.get(where)
    if allowed is not None and value not in allowed:
        raise InputError(f"parameter {where!r} must be one of {', '.join(allowed)}, "
                         f"got {value!r}")


def _merge(base: dict, over: dict, path: str) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in base:
            raise InputError(f"unknown parameter {where!r}; known: {', '.join(base)}")
        ref = base[key]
        if isinstance(ref, dict):
            if not isinstance(value, dict):
                got = "it is empty" if value is None else f"got {value!r}"
                raise InputError(f"parameter {where!r} must be a mapping of keys ({got}); "
                                 f"remove it to use the defaults")
            out[key] = _merge(ref, value, where)
            continue
        if value is None:
            if ref is not None:
                raise InputError(f"parameter {where!r} has no value; give one or remove the "
                                 f"line to use the default ({ref!r})")
            out[key] = None
            continue
        if ref is None:
            kind = _NULLABLE.get(where)
            if kind is None:  # pragma: no cover - every None default is in _NULLABLE
                raise AssertionError(f"no type known for parameter {where!r}")
            if isinstance(value, bool) or not isinstance(value, kind):
                name = {"int": "a whole number", "str": "text"}[kind.__name__]
                raise InputError(f"parameter {where!r} must be {name} or null, got {value!r}")
            out[key] = value
            continue
        if isinstance(ref, bool) != isinstance(value, bool):
            raise InputError(f"parameter {where!r} must be {type(ref).__name__}, got {value!r}")
        if isinstance(ref, (int, float)) and not isinstance(ref, bool):
            if not isinstance(value, (int, float)):
                raise InputError(f"parameter {where!r} must be a number, got {value!r}")
            if isinstance(ref, int) and not float(value).is_integer():
                raise InputError(f"parameter {where!r} must be a whole number, got {value!r}")
            out[key] = type(ref)(value)
        elif isinstance(ref, list) and ref and isinstance(ref[0], str):
            if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
                raise InputError(f"parameter {where!r} must be a non-empty list of names, "
                                 f"got {value!r}")
            for v in value:
                _check_choice(where, v)
            out[key] = list(value)
        elif isinstance(ref, list) and ref and isinstance(ref[0], int):
            if (not isinstance(value, list) or not value
                    or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
                raise InputError(f"parameter {where!r} must be a non-empty list of whole "
                                 f"numbers, got {value!r}")
            out[key] = list(value)
        elif isinstance(ref, list):
            if not isinstance(value, list) or len(value) != len(ref):
                got = f"{len(value)} values" if isinstance(value, list) else repr(value)
                raise InputError(f"parameter {where!r} must be a list of {len(ref)} values, "
                                 f"got {got}")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                raise InputError(f"parameter {where!r} must hold numbers, got {value!r}")
            out[key] = [float(v) for v in value]
        elif isinstance(ref, str):
            if not isinstance(value, str):
                raise InputError(f"parameter {where!r} must be text, got {value!r}")
            _check_choice(where, value)
            out[key] = value
        else:  # pragma: no cover
            out[key] = value
    return out


def load_params(path: str | Path | None = None) -> dict:
    """Defaults merged with ``path`` (a ``params.yaml``), every key checked.

    A section or key left out takes its default. Everything given is checked against the
    default's type: an unknown key, a value of the wrong type, a list of the wrong length,
    a text value outside its choices, or a key written with no value (YAML null) where
    the default is not null raises :class:`~trunkdyn.errors.InputError` naming the file,
    the line and the dotted key (``stability.dim``); so does invalid YAML (with its line).
    """
    if path is None:
        return copy.deepcopy(DEFAULTS)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such parameter file", source=str(path)) from None
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise InputError(f"is not valid YAML ({getattr(exc, 'problem', exc)})",
                         source=str(path), where=where) from None
    if not isinstance(data, dict):
        raise InputError("must hold a mapping of sections", source=str(path))
    try:
        return _merge(DEFAULTS, data, "")
    except InputError as exc:
        key = re.search(r"parameter '([^']+)'", exc.problem)
        line = None if key is None else _key_line(text, key.group(1))
        raise InputError(exc.problem, source=str(path),
                         where=None if line is None else f"line {line}") from None


def _key_line(text: str, dotted: str) -> int | None:
    """1-based line of the key ``section.key`` in the YAML ``text`` (None if absent)."""
    try:
        node = yaml.compose(text)
    except yaml.YAMLError:  # pragma: no cover - text was parsed before
        return None
    line = None
    for part in dotted.split("."):
        if not isinstance(node, yaml.MappingNode):
            return line
        for k, v in node.value:
            if k.value == part:
                line, node = k.start_mark.line + 1, v
                break
        else:
            return line
    return line


def cohort_subjects(params: dict) -> list[int]:
    """Subject numbers of ``cohort.subjects`` (``S01`` → 1), checked."""
    out = []
    for name in params["cohort"]["subjects"]:
        if not (len(name) >= 2 and name[0] == "S" and name[1:].isdigit() and int(name[1:]) > 0):
            raise InputError(f"parameter 'cohort.subjects': {name!r} is not of the form S01")
        out.append(int(name[1:]))
    return out


def synth_params(params: dict) -> SynthParams:
    """The ``synth`` section as :class:`SynthParams` (subjects from ``cohort.subjects``)."""
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in params["synth"].items()}
    return SynthParams(n_subjects=max(cohort_subjects(params)), **kw)


def model_options(params: dict) -> dict:
    """The ``model`` and ``muscle_forces`` sections as library objects (checked)."""
    from .model.actuation import HillParameters
    from .model.discs import DiscProperties
    from .optimize.formulation import Bounds, CostParameters

    m, f = params["model"], params["muscle_forces"]
    for k, posture in enumerate(m["rest_posture"], start=1):
        if posture not in ("cycle_start", "upright", "mean"):
            raise InputError(f"parameter 'model.rest_posture' (subject {k}) must be "
                             f"cycle_start, upright or mean, got {posture!r}")
    if len(m["rest_posture"]) != 5:
        raise InputError("parameter 'model.rest_posture' needs one posture for each of the "
                         "five subjects of Table 6.1")
    if f["scheme"] not in ("simultaneous", "per-step"):
        raise InputError(f"parameter 'muscle_forces.scheme' must be simultaneous or "
                         f"per-step, got {f['scheme']!r}")
    if not f["per_step_look_ahead"] >= 1:
        raise InputError(f"parameter 'muscle_forces.per_step_look_ahead' must be at least 1 "
                         f"step, got {f['per_step_look_ahead']}")
    if f["n_steps"] < 2:
        raise InputError(f"parameter 'muscle_forces.n_steps' must be at least 2, "
                         f"got {f['n_steps']}")
    for key in ("k_axial_N_m", "k_shear_N_m", "k_rot_N_m_rad", "muscle_stress_Pa",
                "gravity_m_s2"):
        if not m[key] > 0:
            raise InputError(f"parameter 'model.{key}' must be positive, got {m[key]}")
    bounds = Bounds(**{name: (tuple(f[f"{name}_lower"]), tuple(f[f"{name}_upper"]))
                       for name in ("y_mm", "vy_mm_s", "ay_mm_s2", "z_mm", "vz_mm_s",
                                    "az_mm_s2")})
    try:
        bounds.check()
    except InputError as exc:
        raise InputError(f"parameters 'muscle_forces': {exc.problem}") from None
    return {
        "props": DiscProperties(k_axial=m["k_axial_N_m"], k_shear=m["k_shear_N_m"],
                                k_rot=m["k_rot_N_m_rad"], c_axial=m["c_axial_N_s_m"],
                                c_shear=m["c_shear_N_s_m"], c_rot=m["c_rot_N_m_s_rad"]),
        "hill": HillParameters(stress_Pa=m["muscle_stress_Pa"],
                               stiffness_gain=m["stiffness_gain"],
                               damping_gain_s=m["damping_gain_s"]),
        "gravity": m["gravity_m_s2"],
        "rest_posture": list(m["rest_posture"]),
        "project_force": bool(m["project_oblique_force"]),
        "bounds": bounds,
        "cost": CostParameters(sin_coefficient=f["cost_sin_coefficient"],
                               cos_coefficient=f["cost_cos_coefficient"]),
        "scheme": f["scheme"],
        "n_steps": int(f["n_steps"]),
        "look_ahead": int(f["per_step_look_ahead"]),
        "ipopt": {"ipopt.tol": f["ipopt_tol"]},
    }
