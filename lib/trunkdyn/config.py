"""The study's configuration: one frozen, typed model per section of ``params.yaml``.

This module is the only place where a study parameter's default, type, unit, range and
choices are written. Every field is named as the keyword argument of the library function
it feeds (``Preprocess.cutoff_hz`` → ``kinematics.preprocess(cutoff_hz=...)``,
``Stability.horizon_s`` → ``stability.max_lyapunov(horizon_s=...)``), so a section is passed
down as an object and spread into a call with :meth:`Section.kwargs_for` /
:meth:`Section.feed`; library functions called without a configuration take their defaults
from :data:`DEFAULTS`, the same values.

- :func:`load_config` reads ``params.yaml`` (any key or section left out takes its
  default) and checks it once, raising :class:`~trunkdyn.errors.InputError` that names the
  file, the line and the dotted key (``stability.dim``).
- :func:`defaults_yaml` writes the defaults as a commented ``params.yaml`` (the committed
  file is exactly this text; a test checks it).
- :meth:`Config.updated` returns a copy with some values replaced, checked like the file
  (the command line's overrides go through it).

The models are pydantic (v2) models validated in strict JSON mode: a number is never
taken from text, a whole number never from 6.5 or ``true``, and YAML lists become tuples.
Sources of every default are in the field descriptions (they become the comments of
``params.yaml``). This module imports nothing else of trunkdyn but its errors and the
study design, so every layer can take its defaults from here.
"""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .design import CONDITIONS
from .errors import InputError

__all__ = ["Section", "Preprocess", "AMI", "FNN", "Stability", "Sensitivity", "Cohort",
           "Synth", "DiscProperties", "HillParameters", "Model", "CostParameters", "Bounds",
           "BOUND_NAMES", "MuscleForces", "Compute", "Config", "DEFAULTS", "load_config",
           "defaults_yaml", "config_from_dict"]

PositiveInt = Annotated[int, Field(gt=0)]
NonNegativeInt = Annotated[int, Field(ge=0)]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
Six = tuple[float, float, float, float, float, float]


class Section(BaseModel):
    """A frozen section of the configuration (strict types, no unknown keys)."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True, allow_inf_nan=False)

    def kwargs_for(self, func, **overrides) -> dict:
        """The fields of this section that are keyword parameters of ``func``, with
        ``overrides`` (which must be parameters of ``func`` too) replacing them."""
        names = inspect.signature(func).parameters
        bad = [k for k in overrides if k not in names]
        if bad:
            raise TypeError(f"{func.__qualname__} has no parameter {', '.join(bad)}")
        kw = {k: getattr(self, k) for k in type(self).model_fields if k in names}
        kw.update(overrides)
        return kw

    def feed(self, func, *args, **overrides):
        """``func(*args, **self.kwargs_for(func, **overrides))``."""
        return func(*args, **self.kwargs_for(func, **overrides))

    def updated(self, changes: dict, *, where: str = ""):
        """A copy with ``changes`` (``{"dim": 5}``; for the whole configuration
        ``{"stability": {"dim": 5}}``) applied and checked, as the file is.

        ``where`` is the section's dotted name, for error messages (``"stability"``).

        Raises
        ------
        InputError
            As :func:`load_config`, naming the dotted key.
        """
        data = _deep_merge(self.model_dump(mode="json"), changes)
        return _validate(type(self), data, prefix=where)


# --------------------------------------------------------------------------- stability study

class Preprocess(Section):
    """Sensor rotations to the series x(t) (Chapter 3, "Analysis"; trunkdyn.kinematics)."""

    cutoff_hz: PositiveFloat = Field(10.0, description="Hz, low-pass cut-off (Ch. 3: 10 Hz Butterworth)")
    order: PositiveInt = Field(2, description="filter order (Ch. 3: 2nd order; Appendix B butter(2, fc/fn))")
    drop_first: NonNegativeInt = Field(5, description="cycles removed at the start (Ch. 3)")
    keep: PositiveInt = Field(20, description='cycles analysed (Ch. 3: "6000 data points per 20 movement cycles")')
    drop_last: NonNegativeInt = Field(5, description="cycles removed at the end (Ch. 3)")
    n_samples: Annotated[int, Field(ge=4)] = Field(6000, description="samples of the kept cycles after resampling (Ch. 3, Appendix B)")
    cycle_period_s: PositiveFloat = Field(2.0, description="s, metronome period for cycle detection (Ch. 3: 30 cycles per minute)")
    angles: Literal["relative", "appendix_b"] = Field(
        "relative", description="relative (T10 in S1 frame) | appendix_b (difference of Euler angles)")


class AMI(Section):
    """Average mutual information and its first minimum (trunkdyn.stability.ami_delay)."""

    bins: Annotated[int, Field(ge=2)] = Field(16, description="histogram partitions of the AMI estimate (TISEAN default)")
    smooth: PositiveInt = Field(9, description="lags of the moving average before the AMI minimum (trunkdyn choice)")


class FNN(Section):
    """False nearest neighbours (Kennel et al. 1992; trunkdyn.stability.fnn_dimension)."""

    max_dim: Annotated[int, Field(ge=2)] = Field(10, description="largest dimension examined by false nearest neighbours")
    rtol: PositiveFloat = Field(15.0, description="criterion 1 threshold (Kennel et al. 1992)")
    atol: PositiveFloat = Field(2.0, description="criterion 2 threshold (Kennel et al. 1992)")
    threshold: Annotated[float, Field(ge=0, lt=1)] = Field(
        0.01, description="fraction of false neighbours counted as zero (trunkdyn choice)")


class Stability(Section):
    """Delay embedding and Rosenstein's λmax (Chapters 2-3; trunkdyn.stability)."""

    dt_s: PositiveFloat = Field(1.0 / 150.0, description="s per resampled sample (Appendix B: time = sample/150)")
    dim: Annotated[int, Field(ge=1)] = Field(6, description="embedding dimension n (Ch. 3: n = 6)")
    delay_samples: PositiveInt = Field(30, description="samples, Td = 200 ms at 1/150 s (Ch. 3)")
    theiler_samples: Optional[NonNegativeInt] = Field(
        None, description="samples; null = mean period of the series (Rosenstein et al. 1993)")
    horizon_s: PositiveFloat = Field(4.0, description="s, length of the divergence curve (Appendix B plots 0-4)")
    fit_s: tuple[NonNegativeFloat, NonNegativeFloat] = Field(
        (0.0, 1.5), description="s, least-squares fit window (Appendix B: time <= 1.5)")
    cycle_period_s: PositiveFloat = Field(2.0, description="s, for lambda per cycle (Ch. 3: 30 cycles per minute)")
    fnn: FNN = FNN()
    ami: AMI = AMI()

    @model_validator(mode="after")
    def _fit_within_horizon(self):
        f0, f1 = self.fit_s
        if not f0 < f1:
            raise ValueError(f"fit_s: the fit window must start before it ends, got {list(self.fit_s)}")
        if f1 > self.horizon_s + 1e-9:
            raise ValueError(f"fit_s: the fit window ends at {f1:g} s, after horizon_s = {self.horizon_s:g} s")
        return self


class Sensitivity(Section):
    """λmax and the fatigue ANOVA for other n, Td and fit windows, one at a time around the
    stability section's values (Ch. 3, Discussion: n = 6 and Td = 200 ms were fixed for
    every trial although each trial's own values varied). trunkdyn.sensitivity."""

    dims: tuple[Annotated[int, Field(ge=2)], ...] = Field(
        (3, 4, 5, 6, 7, 8), min_length=1, description="embedding dimension n (Ch. 3: FNN dimensions 3-7)")
    delays_samples: tuple[PositiveInt, ...] = Field(
        (10, 20, 30, 40, 60, 100), min_length=1, description="samples at 1/150 s = 67-667 ms (Ch. 3: 30 = 200 ms)")
    fit_start_ms: tuple[NonNegativeInt, ...] = Field(
        (0, 250, 500), min_length=1, description="ms, fit window start, with the default end")
    fit_end_ms: tuple[PositiveInt, ...] = Field(
        (500, 1000, 1500, 2000, 3000), min_length=1, description="ms, fit window end, with the default start (<= horizon)")
    grid: bool = Field(True, description="also every dims x delays_samples pair (default fit)")


class Cohort(Section):
    """The cohort of the stability study (Ch. 3: ten subjects, five men and five women;
    fatigue x task (asymmetry) x pelvis (lower-limb constraint), 2 replicates each)."""

    subjects: tuple[Annotated[str, Field(pattern=r"^S0*[1-9][0-9]*$")], ...] = Field(
        tuple(f"S{k:02d}" for k in range(1, 11)), min_length=1,
        description="names S01..S10 (SYNTHETIC cohort)")
    conditions: tuple[Literal[CONDITIONS], ...] = Field(CONDITIONS, min_length=1)

    @property
    def subject_numbers(self) -> list[int]:
        """``S01`` → 1, for every subject."""
        return [int(name[1:]) for name in self.subjects]


class Synth(Section):
    """SYNTHETIC cohort model (lib/trunkdyn/synth/cohort.py documents every term)."""

    seed: NonNegativeInt = 20080901
    duration_s: PositiveFloat = Field(60.0, description="s per trial (Ch. 3: one minute)")
    fs_hz: PositiveFloat = Field(100.0, description="Hz (Ch. 3)")
    lambda_base: PositiveFloat = Field(0.87, description="1/s, local divergence rate before fatigue (Ch. 3 mean)")
    lambda_subject_cv: NonNegativeFloat = Field(0.1, description="between-subject SD of ln(lambda)")
    fatigue_effect: float = Field(0.6, description="relative increase of the local divergence rate when fatigued")
    task_effect: float = Field(0.0, description="relative change for asymmetric trials (none built in)")
    pelvis_effect: float = Field(0.0, description="relative change for free-pelvis trials (none built in)")
    contraction_per_s: NonNegativeFloat = Field(10.0, description="1/s, contraction at the upright contact (sphere, Ch. 3)")
    contact_width: PositiveFloat = Field(0.6, description="rad, width of the contact phase")
    deviation_deg: tuple[NonNegativeFloat, NonNegativeFloat, NonNegativeFloat] = Field(
        (6.0, 3.0, 3.0), description="deg, variability entering flexion, bend, twist")
    flexion_deg: float = Field(60.0, description="deg (Ch. 3: target at 60 degrees of trunk flexion)")
    flexion_sd_deg: NonNegativeFloat = Field(5.0, description="deg, between subjects")
    period_range_s: tuple[PositiveFloat, PositiveFloat] = Field(
        (1.86, 1.92), description="s, pace slightly ahead of the 2-s metronome")
    amp_cv: NonNegativeFloat = Field(0.0, description="cycle-to-cycle amplitude variation")
    phase_sd: NonNegativeFloat = Field(0.05, description="rad, metronome-tracking phase error")
    phase_tau: PositiveFloat = Field(2.0, description="s, its correlation time")
    asym_bend_deg: float = Field(8.0, description="deg, lateral bend of the one-handed reach")
    asym_twist_deg: float = Field(15.0, description="deg, axial twist of the one-handed reach")
    sym_bend_deg: float = 1.0
    sym_twist_deg: float = 1.0
    pelvis_free_deg: float = Field(25.0, description="deg, pelvic flexion free standing")
    pelvis_fixed_deg: float = Field(3.0, description="deg, pelvic flexion when strapped")
    noise_deg: NonNegativeFloat = Field(0.1, description="deg, sensor orientation noise per axis")

    @model_validator(mode="after")
    def _period_range(self):
        if not self.period_range_s[0] <= self.period_range_s[1]:
            raise ValueError(f"period_range_s: lower {self.period_range_s[0]} is above upper "
                             f"{self.period_range_s[1]}")
        return self


# --------------------------------------------------------------------------- trunk model

class DiscProperties(Section):
    """Stiffness and damping of every disc, the same for all six (Ch. 6, "Model";
    eqs. 5.4-5.6, trunkdyn.model.discs)."""

    k_axial_N_m: PositiveFloat = Field(200000.0, description="N/m, axial spring (Ch. 6: 200 N/mm; Izambert et al. 2003)")
    k_shear_N_m: PositiveFloat = Field(150000.0, description="N/m, shear spring (Ch. 6: 150 N/mm; Costi et al. 2008)")
    k_rot_N_m_rad: PositiveFloat = Field(50.0, description="N·m/rad, rotational spring (Ch. 6; Stokes et al. 2002)")
    c_axial_N_s_m: NonNegativeFloat = Field(2000.0, description="N·s/m, axial damper (Ch. 6: 2 N·s/mm)")
    c_shear_N_s_m: NonNegativeFloat = Field(1500.0, description="N·s/m, shear damper (Ch. 6: 1.5 N·s/mm)")
    c_rot_N_m_s_rad: NonNegativeFloat = Field(0.5, description="N·m·s/rad, rotational damper (Ch. 6)")


class HillParameters(Section):
    """The Hill-type muscle of eq. 5.10 (trunkdyn.model.actuation)."""

    stress_Pa: PositiveFloat = Field(460000.0, description="Pa, maximal muscle stress (eq. 5.10: 46 N/cm^2; Gardner-Morse et al. 1995)")
    stiffness_gain: NonNegativeFloat = Field(10.0, description="eq. 5.10 q, dimensionless (Cholewicki & McGill 1996)")
    damping_gain_s: NonNegativeFloat = Field(0.5, description="s, eq. 5.10 c (slope of Hill's 1938 force-velocity curve)")


RestPosture = Literal["cycle_start", "upright", "mean"]


class Model(Section):
    """The 18-DOF sagittal trunk model (Chapters 5-6; lib/trunkdyn/model documents every term)."""

    subjects: tuple[Annotated[int, Field(ge=1, le=5)], ...] = Field(
        (1, 2, 3, 4, 5), min_length=1, description="the dissertation's five modelled subjects (Table 6.1)")
    gravity_m_s2: PositiveFloat = Field(9.81, description="m/s^2 (reproduces Appendix C's standing compression)")
    discs: DiscProperties = DiscProperties()
    hill: HillParameters = HillParameters()
    rest_posture: tuple[RestPosture, RestPosture, RestPosture, RestPosture, RestPosture] = Field(
        ("cycle_start", "upright", "cycle_start", "cycle_start", "cycle_start"),
        description="posture at which the disc springs are unloaded (rest lengths, eqs. "
                    "5.7-5.9), per subject 1-5: cycle_start (the cycle's first posture), "
                    "upright (Appendix C's) or mean (the cycle's mean posture). With upright, "
                    "subjects 1 and 3 are infeasible at the start of the cycle (their lumbar "
                    "spine starts 12-16 deg more flexed than the thorax, which the T12-L1 disc "
                    "spring resists beyond what the muscles on L1 can balance); with "
                    "cycle_start, subject 2 is infeasible near the onset of flexion. Ipopt "
                    "reports both.")
    project_oblique_force: bool = Field(False, description="scale oblique PCSAs by their sagittal fraction (trunkdyn option)")


class CostParameters(Section):
    """Coefficients of the metabolic power of eq. 5.18 (Anderson & Pandy 1999)."""

    sin_coefficient_W_kg: float = Field(37.0, description="W/kg, eq. 5.18 (Appendix B's code has 74/4 = 18.5)")
    cos_coefficient_W_kg: float = Field(55.5, description="W/kg, eq. 5.18 (Appendix B: 111/2)")


#: The translational unknowns with bounds, each with a lower and an upper bound per body.
BOUND_NAMES: tuple[str, ...] = ("y_mm", "vy_mm_s", "ay_mm_s2", "z_mm", "vz_mm_s", "az_mm_s2")


class Bounds(Section):
    """Bounds per body (thorax, L1..L5): Appendix B's LB/UB (indices 46-81 of its unknown
    vector; the physiological ranges of Sun et al. 2004), mm-based units."""

    y_mm_lower: Six = (-2.0, -3.3, -3.8, -2.9, -1.4, -0.6)
    y_mm_upper: Six = (6.0,) * 6
    vy_mm_s_lower: Six = (-9.0,) * 6
    vy_mm_s_upper: Six = (20.0,) * 6
    ay_mm_s2_lower: Six = (-700.0,) * 6
    ay_mm_s2_upper: Six = (700.0,) * 6
    z_mm_lower: Six = (5.0, 6.0, 7.0, 6.5, 7.0, 5.5)
    z_mm_upper: Six = (20.0,) * 6
    vz_mm_s_lower: Six = (-5.0,) * 6
    vz_mm_s_upper: Six = (5.0,) * 6
    az_mm_s2_lower: Six = (-100.0,) * 6
    az_mm_s2_upper: Six = (100.0,) * 6

    def pair(self, name: str) -> tuple[Six, Six]:
        """(lower, upper) of one unknown of :data:`BOUND_NAMES`."""
        return getattr(self, f"{name}_lower"), getattr(self, f"{name}_upper")

    @model_validator(mode="after")
    def _lower_below_upper(self):
        bodies = ("thorax", "L1", "L2", "L3", "L4", "L5")
        for name in BOUND_NAMES:
            lo, hi = self.pair(name)
            for b, (a, c) in enumerate(zip(lo, hi)):
                if not a <= c:
                    raise ValueError(f"{name}_lower: for {bodies[b]} the lower bound {a} is "
                                     f"above the upper bound {c}")
        return self


class MuscleForces(Section):
    """Muscle activations minimising metabolic power (eq. 5.18) subject to the equations of
    motion (Pyomo + Ipopt; trunkdyn.optimize)."""

    scheme: Literal["simultaneous", "per-step"] = Field(
        "simultaneous", description="simultaneous | per-step (the dissertation's)")
    n_steps: Annotated[int, Field(ge=2)] = Field(60, description="time steps per 2-s cycle (Appendix B)")
    look_ahead_steps: PositiveInt = Field(
        8, description="steps each per-step solve looks ahead (trunkdyn choice). 1 is "
                       "Appendix B's scheme, each step alone: linked by Newmark's rule under "
                       "the rate bounds below it is infeasible within a few steps (subject 1: "
                       "step 5); subject 1 also fails with 2, subject 5 with 3, 4 and 6. A "
                       "step whose window fails is retried with the look-ahead doubled (up to 16).")
    cost: CostParameters = CostParameters()
    bounds: Bounds = Bounds()
    ipopt_tol: PositiveFloat = Field(1e-8, description="Ipopt convergence tolerance (Ipopt's default)")


class Compute(Section):
    """Where per-trial work runs (trunkdyn.parallel); results are identical either way."""

    scheduler_address: Optional[Annotated[str, Field(min_length=1)]] = Field(
        None, description="null: on this machine; else a running Dask scheduler, e.g. "
                          "tcp://host:8786 (the environment variable TRUNKDYN_SCHEDULER overrides)")
    workers: NonNegativeInt = Field(2, description="worker processes of the local Dask cluster (1 thread each); 0 or 1: in-process")


# --------------------------------------------------------------------------- the whole

class Config(Section):
    """Every section of ``params.yaml``."""

    cohort: Cohort = Cohort()
    preprocess: Preprocess = Preprocess()
    stability: Stability = Stability()
    sensitivity: Sensitivity = Sensitivity()
    synth: Synth = Synth()
    model: Model = Model()
    muscle_forces: MuscleForces = MuscleForces()
    compute: Compute = Compute()

    @model_validator(mode="after")
    def _sensitivity_within_stability(self):
        f0, f1 = self.stability.fit_s
        horizon = self.stability.horizon_s
        for ms in self.sensitivity.fit_start_ms:
            if not ms / 1000 < f1:
                raise ValueError(f"sensitivity.fit_start_ms: {ms} ms is not before the default "
                                 f"fit end stability.fit_s[1] = {f1:g} s")
        for ms in self.sensitivity.fit_end_ms:
            if not f0 < ms / 1000 <= horizon + 1e-9:
                raise ValueError(f"sensitivity.fit_end_ms: {ms} ms is outside ({f0:g} s, "
                                 f"{horizon:g} s] (after the default start stability.fit_s[0], "
                                 f"within stability.horizon_s)")
        return self

def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _deep_merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


#: The dissertation's choices: what every library function takes when given no config.
DEFAULTS = Config()


# --------------------------------------------------------------------------- reading

def _loc_default(loc: tuple) -> Any:
    """The default value at a location of the configuration (None if not a field)."""
    node: Any = DEFAULTS
    for part in loc:
        if isinstance(node, BaseModel) and isinstance(part, str) and part in type(node).model_fields:
            node = getattr(node, part)
        elif isinstance(node, tuple) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            return None
    return node


def _kind(default) -> str:
    if isinstance(default, bool):
        return "true or false"
    if isinstance(default, int):
        return "a whole number"
    if isinstance(default, float):
        return "a number"
    if isinstance(default, str):
        return "text"
    return "a value"


def _given(data, loc: tuple):
    """The value at ``loc`` in the input ``data`` (None if absent)."""
    node = data
    for part in loc:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def _describe(error: dict, data=None) -> tuple[str, str]:
    """(dotted key, problem) of one pydantic error on the input ``data``."""
    loc = tuple(error["loc"])
    keys = [p for p in loc if isinstance(p, str)]
    where = ".".join(keys)
    index = next((p for p in loc if isinstance(p, int)), None)
    got = error.get("input")
    kind = error["type"]
    default = _loc_default(tuple(p for p in loc if isinstance(p, str)))
    item = "" if index is None else f" (item {index + 1})"
    shown = json.dumps(got, ensure_ascii=False) if not isinstance(got, str) else repr(got)
    if kind == "extra_forbidden":
        parent = _loc_default(tuple(keys[:-1]))
        known = ", ".join(type(parent).model_fields) if isinstance(parent, BaseModel) else ""
        return where, f"unknown parameter {where!r}; known: {known}"
    if kind == "value_error" and not keys:
        msg = str(error.get("ctx", {}).get("error", error["msg"]))
        key, _, rest = msg.partition(": ")
        return key, f"parameter {key!r}: {rest}"
    if kind == "value_error":
        msg = str(error.get("ctx", {}).get("error", error["msg"]))
        sub, _, rest = msg.partition(": ")
        full = f"{where}.{sub}" if rest and re.fullmatch(r"[a-z_0-9]+", sub) else where
        return full, f"parameter {full!r}: {rest or msg}"
    if kind == "missing" and index is not None and isinstance(default, tuple):
        given = _given(data, tuple(keys))
        count = len(given) if isinstance(given, list) else "?"
        return where, f"parameter {where!r} must be a list of {len(default)} values, got {count} values"
    if got is None and index is None:
        if isinstance(default, BaseModel):
            return where, (f"parameter {where!r} must be a mapping of keys (it is empty); "
                           f"remove it to use the defaults")
        return where, (f"parameter {where!r} has no value; give one or remove the line to "
                       f"use the default ({json.dumps(default)})")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return where, f"parameter {where!r} must be a mapping of keys, got {shown}"
    if kind in ("int_type", "int_from_float", "int_parsing"):
        want = "a whole number" + (" or null" if default is None and index is None else "")
        return where, f"parameter {where!r}{item} must be {want}, got {shown}"
    if kind in ("float_type", "float_parsing", "finite_number"):
        finite = " finite" if kind == "finite_number" else ""
        return where, f"parameter {where!r}{item} must be a{finite} number, got {shown}"
    if kind in ("bool_type", "bool_parsing"):
        return where, f"parameter {where!r} must be true or false, got {shown}"
    if kind in ("string_type",):
        want = "text" + (" or null" if default is None else "")
        return where, f"parameter {where!r}{item} must be {want}, got {shown}"
    if kind == "literal_error":
        allowed = ", ".join(re.findall(r"'([^']*)'", error["ctx"]["expected"]))
        return where, f"parameter {where!r}{item} must be one of {allowed}, got {shown}"
    if kind in ("tuple_type", "list_type"):
        return where, f"parameter {where!r} must be a list, got {shown}"
    if kind in ("too_long", "too_short"):
        ctx = error.get("ctx", {})
        if kind == "too_short" and ctx.get("min_length") == 1 and got == []:
            return where, f"parameter {where!r} must be a non-empty list, got []"
        n = len(default) if isinstance(default, tuple) else None
        if n is not None and n == ctx.get("max_length", ctx.get("min_length")):
            count = len(got) if isinstance(got, list) else shown
            return where, f"parameter {where!r} must be a list of {n} values, got {count} values"
        return where, f"parameter {where!r} has the wrong number of values ({error['msg']})"
    if kind == "string_pattern_mismatch":
        return where, f"parameter {where!r}{item}: {shown} is not of the form S01"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        bound = {"greater_than": "greater than", "greater_than_equal": "at least",
                 "less_than": "less than", "less_than_equal": "at most"}[kind]
        limit = next(iter(error["ctx"].values()))
        limit = f"{limit:g}" if isinstance(limit, (int, float)) else limit
        return where, f"parameter {where!r}{item} must be {bound} {limit}, got {shown}"
    return where, f"parameter {where!r}{item}: {error['msg']}"


def _as_json(data) -> str:
    try:
        return json.dumps(data, allow_nan=True)
    except TypeError:                                    # e.g. a YAML date
        return json.dumps(data, default=str, allow_nan=True)


def _validate(cls, data: dict, *, text: str | None = None, source: str | None = None,
              prefix: str = ""):
    """``cls`` (a :class:`Section`) from a mapping, checked; errors as InputError naming
    the dotted key (``prefix`` + key) and, with ``text``, its line in ``source``."""
    if not isinstance(data, dict):
        raise InputError("must hold a mapping of sections", source=source)
    try:
        return cls.model_validate_json(_as_json(data))
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        if prefix:
            first = {**first, "loc": (*prefix.split("."), *first["loc"])}
            data = _nest(prefix, data)
        key, problem = _describe(first, data)
        line = None if text is None or not key else _key_line(text, key)
        raise InputError(problem, source=source,
                         where=None if line is None else f"line {line}") from None


def _nest(prefix: str, data: dict) -> dict:
    for part in reversed(prefix.split(".")):
        data = {part: data}
    return data


def config_from_dict(data: dict, *, text: str | None = None, source: str | None = None) -> Config:
    """A :class:`Config` from a mapping of sections (as read from YAML), checked.

    Raises
    ------
    InputError
        Naming the dotted key (and, with ``text``, its line in ``source``).
    """
    return _validate(Config, data, text=text, source=source)


def load_config(path: str | Path | None = None) -> Config:
    """The configuration of ``path`` (a ``params.yaml``); :data:`DEFAULTS` without one.

    A section or key left out takes its default. Everything given is checked: an unknown
    key, a value of the wrong type, a list of the wrong length, a text value outside its
    choices, a value out of range, or a key written with no value (YAML null) where the
    default is not null raises :class:`~trunkdyn.errors.InputError` naming the file, the
    line and the dotted key (``stability.dim``); so does invalid YAML (with its line).
    """
    if path is None:
        return DEFAULTS
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such parameter file", source=str(path)) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a parameter file", source=str(path)) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise InputError(f"is not valid YAML ({getattr(exc, 'problem', exc)})",
                         source=str(path), where=where) from None
    return config_from_dict({} if data is None else data, text=text, source=str(path))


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


# --------------------------------------------------------------------------- writing

_HEADER = """\
# trunkdyn study parameters. Defaults are the dissertation's choices; each line says its
# unit and source. DVC tracks these sections, so changing one value reruns only the
# stages that depend on it. Remove a key to fall back to the library default.
# Every key is a keyword argument of the library function it feeds; the one definition of
# the defaults, types and ranges is lib/trunkdyn/config.py (`trunkdyn params` prints this file).
"""


def _scalar(value) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=1000).strip().removesuffix("\n...").removesuffix("...").strip()


def _comment(text: str, indent: str, width: int = 92) -> list[str]:
    import textwrap

    return [f"{indent}# {line}" for line in textwrap.wrap(" ".join(text.split()),
                                                          width - len(indent) - 2)]


def _emit(model: BaseModel, indent: str) -> list[str]:
    lines: list[str] = []
    for name, field in type(model).model_fields.items():
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            lines += _comment(type(value).__doc__ or "", indent)
            lines.append(f"{indent}{name}:")
            lines += _emit(value, indent + "  ")
            continue
        rendered = _scalar(list(value) if isinstance(value, tuple) else value)
        entry = f"{indent}{name}: {rendered}"
        desc = field.description or ""
        if desc and len(entry) + len(desc) + 3 <= 110:
            lines.append(f"{entry:<{max(len(entry), len(indent) + 24)}} # {desc}")
        else:
            lines += _comment(desc, indent) if desc else []
            lines.append(entry)
    return lines


def defaults_yaml(config: Config = DEFAULTS) -> str:
    """``config`` as a commented ``params.yaml`` (sources and units from the descriptions)."""
    out = [_HEADER.rstrip("\n")]
    for name in type(config).model_fields:
        section = getattr(config, name)
        out.append("")
        out += _comment(type(section).__doc__ or "", "")
        out.append(f"{name}:")
        out += _emit(section, "  ")
    text = "\n".join(out) + "\n"
    assert config_from_dict(yaml.safe_load(text)) == config    # the file reads back as written
    return text
