"""The sections of the configuration: their fields, defaults (with units and sources),
types, ranges and choices, and :data:`DEFAULTS`, the dissertation's choices."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field, model_validator

from ..design import CONDITIONS
from .base import NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt, Section, Six
from .movement import Lift, Recordings

__all__ = ["Section", "Preprocess", "AMI", "FNN", "Stability", "Sensitivity", "Cohort",
           "Synth", "DiscProperties", "HillParameters", "Strength", "AnatomicalProfile", "Model",
           "CostParameters", "Bounds",
           "BOUND_NAMES", "MuscleForces", "Reflex", "Recordings", "Lift", "Compute", "Config",
           "DEFAULTS"]

# --------------------------------------------------------------------------- stability study

class Preprocess(Section):
    """Sensor rotations to the series x(t) (Chapter 3, "Analysis"; trunkdyn.kinematics)."""

    cutoff_hz: PositiveFloat = Field(10.0, description="Hz, low-pass cut-off (Ch. 3: 10 Hz Butterworth)")
    order: PositiveInt = Field(2, description="filter order (Ch. 3: 2nd order; Appendix B butter(2, fc/fn))")
    drop_first: NonNegativeInt = Field(5, description="cycles removed at the start (Ch. 3)")
    keep: PositiveInt = Field(20, description='cycles analysed (Ch. 3: "6000 data points per 20 movement cycles")')
    drop_last: NonNegativeInt = Field(5, description="cycles removed at the end (Ch. 3)")
    n_samples: Annotated[int, Field(ge=4)] = Field(6000, description="samples of the kept cycles after resampling (Ch. 3, Appendix B)")
    cycle_period_s: Optional[PositiveFloat] = Field(
        None, description="s, cycle period for cycle detection; null = detected from the flexion "
                          "angle (autocorrelation); the dissertation's metronome: 2.0 (Ch. 3: 30 cycles per minute)")
    angles: Literal["relative", "appendix_b"] = Field(
        "relative", description="relative (T10 in S1 frame) | appendix_b (difference of Euler angles)")
    max_gap_s: NonNegativeFloat = Field(
        0.1, description="s, longest gap (missing frames x sampling interval) filled by a cubic "
                         "spline in C3D marker trajectories or segment angles (trunkdyn choice)")
    rigid_tolerance_mm: PositiveFloat = Field(
        30.0, description="mm, largest change of a distance between two markers of one segment "
                          "(thorax, pelvis, sensor) from its median over the recording; a frame "
                          "beyond it is a gap (trunkdyn.segments.rigidity; trunkdyn choice: "
                          "about 9x the largest change in the shared real recordings, 3.3 mm, "
                          "docs/decisions.md, \"Marker quality\")")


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
    neighbours: Literal["all", "followable"] = Field(
        "all", description="nearest-neighbour pool: all = every delay vector, each step averaging the "
                           "pairs still in the series (Rosenstein et al. 1993); followable = only vectors "
                           "followable for the whole horizon (nolds, neurokit2)")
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
    horizons_s: tuple[PositiveFloat, ...] = Field(
        (1.5, 2.0, 4.0, 6.0), min_length=1, description="s, horizon of the divergence curve, with the "
                                                          "default n, Td and fit (>= its end)")
    neighbour_pools: tuple[Literal["all", "followable"], ...] = Field(
        ("all", "followable"), min_length=1, description="stability.neighbours compared at every horizon")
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
    slack_width: NonNegativeFloat = Field(0.01, description="width w of the smooth clamp g+ = (g + sqrt(g^2 + w^2))/2 of eq. 5.10's factor g = 1 + q*strain + c*rate, so that no muscle pushes (trunkdyn fix; 0: eq. 5.10 as printed, negative tension below 10 % shortening)")
    force_length: Literal["linear", "active_floor"] = Field(
        "active_floor", description="length term of eq. 5.10's factor: linear (1 + q*strain, as "
                                    "printed: a fascicle 10 % shorter than its rest length has no "
                                    "force) or active_floor (default; trunkdyn fix: the smooth "
                                    "maximum of 1 + q*strain and the active force-length curve "
                                    "exp(-strain^2/gamma) of Thelen 2003, eq. 3, with L_o as "
                                    "optimal length), with which every model subject's cycle "
                                    "solves (docs/decisions.md, 'Active force-length floor')")
    active_shape: PositiveFloat = Field(0.45, description="gamma of the active force-length curve exp(-(L/L_o - 1)^2/gamma) (Thelen 2003, eq. 3: 0.45)")


class Strength(Section):
    """Maximal force of chosen muscle groups scaled by a factor: the fatigued trunk of
    notebook 06b (trunkdyn.model.fatigue)."""

    groups: tuple[Annotated[str, Field(min_length=1)], ...] = Field(
        ("ES", "LTpL", "ILpL", "MF"), min_length=1,
        description="muscle groups whose maximal force is scaled: the extensors of Ch. 3's "
                    "fatigue protocol (ES = longissimus LTpT and iliocostalis ILpT pars "
                    "thoracis; LTpL, ILpL pars lumborum; MF multifidus; trunkdyn.model."
                    "muscles.GROUPS)")
    factor: Annotated[float, Field(gt=0, le=1)] = Field(
        1.0, description="dimensionless, in (0, 1]: 1 is the unfatigued model of Ch. 6 (the "
                         "default, so that muscle_forces keeps the dissertation's results); "
                         "fatigued_factor and recovered_factor are Ch. 3's measurements")
    fatigued_factor: Annotated[float, Field(gt=0, le=1)] = Field(
        0.6424, description="extensor strength after the fatigue protocol, fraction of "
                            "unfatigued (Ch. 3: 64.24 +- 3.92 %); the spine-stability stages' "
                            "matrix entry")
    recovered_factor: Annotated[float, Field(gt=0, le=1)] = Field(
        0.7501, description="extensor strength after recovery, fraction of unfatigued (Ch. 3: "
                            "75.01 %); the spine-stability stages' matrix entry")


RestPosture = Literal["standing", "cycle_start", "upright", "mean"]


class AnatomicalProfile(Section):
    """The values the anatomical profile sets (``model.profile: anatomical``): the model
    of the dissertation with the anatomy it leaves out, each value from a cited source."""

    sacral_slope_deg: Annotated[float, Field(ge=0.0, le=70.0)] = Field(
        41.0, description="deg, incline of the S1 end plate: 41 +- 8.4 deg, mean of 300 "
                          "asymptomatic adults (Vialle et al. 2005, J Bone Joint Surg Am 87: "
                          "260-267)")
    head_arms: bool = Field(
        True, description="head-neck and both arms on the thorax (de Leva 1996, J Biomech 29: "
                          "1223-1230, Table 4, males)")
    passive_tissues: bool = Field(
        True, description="posterior ligaments (Pintar et al. 1992, J Biomech 25: 1351) and "
                          "the muscles' passive force-length (Thelen 2003)")
    k_axial_N_m: PositiveFloat = Field(
        1.5e6, description="N/m, axial disc spring: in-vitro lumbar discs 0.19-3.66 MN/m "
                           "(Izambert et al. 2003, Eur Spine J 12: 562-566, dynamic tests "
                           "after preload); the stiffnesses of lumbar segments about double "
                           "from 0 to 500 N preload (Gardner-Morse & Stokes 2004, J Biomech 37: "
                           "205-212), the range the discs carry in this task")
    k_shear_N_m: PositiveFloat = Field(
        1.0e5, description="N/m, shear disc spring: 53-140 N/mm for 14 lumbar segments under "
                           "anterior-posterior shear (Miller et al. 1986, J Biomech 19: 79-84); "
                           "the lower part of the range, since the posterior elements the "
                           "segments included are modelled apart (passive_tissues)")
    jerk_weight: NonNegativeFloat = Field(
        1.0, description="W s^6/m^2, muscle_forces.jerk_weight for this profile: at the "
                         "dissertation profile's 0.1 the accelerations of subjects 3 and 5 "
                         "still alternate at 33 and 40 % of the steps, at 1.0 those of all "
                         "five at 13-27 % for 1.7-4.8 % more metabolic power (trunkdyn "
                         "choice, measured: docs/decisions.md, 'The anatomical profile')")


class Model(Section):
    """The 18-DOF sagittal trunk model (Chapters 5-6; lib/trunkdyn/model documents every term)."""

    profile: Literal["dissertation", "anatomical"] = Field(
        "dissertation", description="dissertation: the model of Chapters 5-6 with the values "
                                    "below; anatomical: the same with the fields of "
                                    "model.anatomical in place of head_arms, passive_tissues, "
                                    "sacral_slope_deg, the disc springs (Model.resolved) and "
                                    "muscle_forces.jerk_weight (Config.resolved)")
    anatomical: AnatomicalProfile = AnatomicalProfile()

    subjects: tuple[Annotated[int, Field(ge=1, le=5)], ...] = Field(
        (1, 2, 3, 4, 5), min_length=1,
        description="modelled subjects of the dissertation's five (Table 6.1; default all "
                    "five, each of which solves in both schemes with the default model: "
                    "notebook 6, docs/decisions.md)")
    gravity_m_s2: PositiveFloat = Field(9.81, description="m/s^2 (reproduces Appendix C's standing compression)")
    discs: DiscProperties = DiscProperties()
    hill: HillParameters = HillParameters()
    rest_posture: RestPosture = Field(
        "standing", description="posture at which the disc springs are unloaded (rest lengths, "
                                "eqs. 5.7-5.9), one rule for every subject: standing (the "
                                "subject's own standing posture: the first posture of a "
                                "cycle, which starts from the upright stance of Chapter 3's "
                                "protocol; a drive's reference, its standing trial), "
                                "cycle_start (the cycle's first posture), upright (every angle "
                                "zero, Appendix C's) or mean (the cycle's mean posture). "
                                "Trunkdyn choice with reserves at every disc "
                                "(muscle_forces.reserves): docs/decisions.md, 'One rest "
                                "posture for every subject'")
    project_oblique_force: bool = Field(False, description="scale oblique PCSAs by their sagittal fraction (trunkdyn option)")
    abdominal_wall: Literal["straight", "myotorso"] = Field(
        "straight", description="oblique aponeurosis points: straight (rib cage or iliac crest "
                                "to the linea alba's end on the other body, riding on both; "
                                "trunkdyn fix) or myotorso (fixed on one body: EO1 and IO1 "
                                "turn into extensors in flexion)")
    strength: Strength = Strength()
    stability_margin: NonNegativeFloat = Field(
        0.0, description="N*m/rad, smallest eigenvalue of the condensed rotational stiffness "
                         "(trunkdyn.model.stiffness; Cholewicki & McGill 1996) that the "
                         "stability-constrained recruitment keeps at every step; 0: stable "
                         "(at least neutrally)")
    head_arms: bool = Field(
        False, description="add head-neck and both arms to the thorax (trunkdyn option beyond "
                           "the dissertation): masses 6.94 % and 2 x 4.94 % of body mass, head "
                           "CoM 50.02 % of its length below the vertex (de Leva 1996, males), "
                           "arms as point masses at the shoulders (trunkdyn.model.anthropometry."
                           "with_head_arms); a drive with their centres of mass moves them "
                           "instead (trunkdyn.optimize.assembly.prescribed_head_arms)")
    passive_tissues: bool = Field(
        False, description="posterior ligaments at every level (linear tension-only springs, "
                           "Pintar et al. 1992 stiffnesses) and the muscles' passive "
                           "force-length (Thelen 2003) as generalised forces (trunkdyn option "
                           "beyond the dissertation; trunkdyn.model.passive)")
    passive_ligaments: bool = Field(
        True, description="with passive_tissues: the posterior ligaments too (true) or only "
                          "the muscles' passive force-length (false)")
    sacral_slope_deg: Annotated[float, Field(ge=0.0, le=70.0)] = Field(
        0.0, description="deg, incline of the S1 end plate in which S1 compression and shear "
                         "are reported: the L5-S1 disc frame of eq. 5.5 turned by it (0: the "
                         "dissertation's horizontal S1; trunkdyn option; 41 deg: mean sacral "
                         "slope of 300 adults, Vialle et al. 2005)")

    def resolved(self) -> "Model":
        """The model the solves use: itself for the dissertation's profile; for the
        anatomical one, with the fields of :attr:`anatomical` in place of its own
        (``head_arms``, ``passive_tissues``, ``sacral_slope_deg``, the disc springs)."""
        if self.profile == "dissertation":
            return self
        a = self.anatomical
        return self.updated({"head_arms": a.head_arms, "passive_tissues": a.passive_tissues,
                             "sacral_slope_deg": a.sacral_slope_deg,
                             "discs": {"k_axial_N_m": a.k_axial_N_m,
                                       "k_shear_N_m": a.k_shear_N_m}}, where="model")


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


#: Relaxed bounds (``muscle_forces.bound_set: relaxed``; trunkdyn choice): five times
#: Appendix B's ranges of every translation, velocity and acceleration, and the axial
#: translation down to 1 mm. Why: Appendix B's ranges are Sun et al.'s (2004) physiological
#: disc motions, but the model's discs are softer than real ones (200 N/mm; in vitro
#: lumbar segments are stiffer above ~500 N, e.g. 1–2 kN/mm, Izambert et al. 2003), so
#: physiological loads need larger model deformations than physiological motions:
#: z ≥ 5.5 mm caps the L5–S1 axial force at 200 N/mm × (10.23 − 5.5) mm ≈ 946 N, and
#: |ż| ≤ 5 mm/s caps its rate at 1000 N/s; z ≥ 1 mm allows 1850 N.
RELAXED_BOUNDS = dict(
    y_mm_lower=(-10.0, -16.5, -19.0, -14.5, -7.0, -3.0), y_mm_upper=(30.0,) * 6,
    vy_mm_s_lower=(-45.0,) * 6, vy_mm_s_upper=(100.0,) * 6,
    ay_mm_s2_lower=(-3500.0,) * 6, ay_mm_s2_upper=(3500.0,) * 6,
    z_mm_lower=(1.0,) * 6, z_mm_upper=(20.0,) * 6,
    vz_mm_s_lower=(-25.0,) * 6, vz_mm_s_upper=(25.0,) * 6,
    az_mm_s2_lower=(-500.0,) * 6, az_mm_s2_upper=(500.0,) * 6)


class MuscleForces(Section):
    """Muscle activations minimising metabolic power (eq. 5.18) subject to the equations of
    motion (Pyomo + Ipopt; trunkdyn.optimize)."""

    scheme: Literal["simultaneous", "per-step"] = Field(
        "simultaneous", description="simultaneous | per-step (the dissertation's)")
    n_steps: Annotated[int, Field(ge=2)] = Field(60, description="time steps per 2-s cycle (Appendix B)")
    look_ahead_steps: PositiveInt = Field(
        8, description="steps each per-step solve looks ahead (receding horizon; 1 is "
                       "Appendix B's scheme, each step alone). Default 8, trunkdyn choice: "
                       "each step alone, linked by Newmark's rule under the rate bounds below, "
                       "is infeasible within a few steps, and shorter windows fail too "
                       "(docs/decisions.md, 'Per-step look-ahead'). A step whose window fails "
                       "is retried with the look-ahead doubled (up to 16).")
    cost: CostParameters = CostParameters()
    bounds: Bounds = Bounds()
    bound_set: Literal["appendix_b", "relaxed"] = Field(
        "relaxed", description="appendix_b: the bounds above (Appendix B); relaxed (default, "
                               "trunkdyn choice): trunkdyn.config.RELAXED_BOUNDS (5x every "
                               "range, z >= 1 mm). Appendix B's z >= 5.5 mm at L5-S1 caps its "
                               "axial force at 200 N/mm x (10.23 - 5.5) mm = 946 N and "
                               "|vz| <= 5 mm/s its rate at 1000 N/s, less than the corrected "
                               "model's cycles need (docs/decisions.md, 'Relaxed bounds')")
    ipopt_tol: PositiveFloat = Field(1e-8, description="Ipopt convergence tolerance (Ipopt's default)")
    max_iter: PositiveInt = Field(
        3000, description="Ipopt's iteration limit of a cycle (Ipopt's default; the study's "
                          "cycles take 40-300 iterations, the anatomical profile's subject 3 "
                          "about 850: docs/decisions.md, 'The anatomical profile')")
    reserves: bool = Field(
        True, description="a reserve torque at each disc (OpenSim's reserve actuators), "
                          "heavily weighted, so that every cycle solves and says how much "
                          "the muscles lack (reserve_share_peak); false: the muscles alone. "
                          "Trunkdyn choice: docs/decisions.md, 'One rest posture for every "
                          "subject'")
    reserve_torque_N_m: PositiveFloat = Field(
        0.1, description="N*m, the reserves' optimal torque: a reserve torque tau costs as "
                         "the most expensive fascicle at full activation (eq. 5.18) times "
                         "(tau / reserve_torque_N_m)^2 (OpenSim's optimal force of a reserve "
                         "actuator). 0.1, trunkdyn choice, measured: the metabolic power of "
                         "the cycles that solve without reserves moves by at most 5e-4 (at 1 "
                         "N*m by up to 3.6 %), subject 2's is within 0.12 % of its limit: "
                         "docs/decisions.md, 'One rest posture for every subject'")
    jerk_weight: NonNegativeFloat = Field(
        0.1, description="W s^6/m^2, weight of the translational jerk in the objective: "
                          "w (da/dt)^2 per body, direction and step, added to eq. 5.18's "
                          "metabolic power, so the translations' accelerations follow the "
                          "movement instead of alternating from step to step (the 33-ms "
                          "steps cannot resolve the stiff translational modes, and the "
                          "average-acceleration rule leaves a step-to-step alternation free); "
                          "0: no penalty. Trunkdyn choice, measured: docs/decisions.md, "
                          "'Smooth translations'; the anatomical profile uses "
                          "model.anatomical.jerk_weight. The reported objective is the "
                          "metabolic power alone")


class Reflex(Section):
    """Delayed reflex feedback about each solved cycle and its Floquet multipliers (the
    model's own dynamic stability, notebook 06b; trunkdyn.model.reflex,
    trunkdyn.stability.floquet)."""

    latency_s: NonNegativeFloat = Field(
        0.06, description="s, the reflex loop's delay for the fresh trunk: paraspinal reflex "
                          "latency after sudden trunk flexion, 60 ms in males (Miller et al. "
                          "2010, Clin Biomech 25: 541; 63-69 ms in Radebold et al. 2000, 2001 "
                          "and Granata et al. 2005 as cited there); electromechanical delay not "
                          "included")
    delays_s: tuple[NonNegativeFloat, ...] = Field(
        (0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12), min_length=1,
        description="s, loop delays at which every cycle's multipliers are computed: 0-120 "
                    "ms, over the monosynaptic (30-50 ms) and polysynaptic (50-80 ms) "
                    "stretch-reflex latencies (Miller et al. 2010, after Matthews 1991) and "
                    "beyond, since fatigue lengthens the myoelectric and electromechanical "
                    "delay (Ch. 3 Introduction; Hagbarth et al. 1995, Hortobagyi et al. 1991)")
    stiffness_ratio: NonNegativeFloat = Field(
        0.7241, description="reflex over intrinsic stiffness of every muscle, dimensionless: "
                            "reflexes supply 42 % of the total stabilising trunk stiffness "
                            "(Moorhouse & Granata 2007, J Biomech 40: 1058), 0.42/0.58")
    sub_steps: PositiveInt = Field(
        10, description="semi-discretisation steps per cycle step (3.3 ms at 60 steps over 2 "
                        "s; every delay must be a whole number of them; trunkdyn choice: "
                        "subject 1's largest exponent at 60 and 100 ms changes by < 0.1 % "
                        "from 10 to 40; the cycle's own 33-ms step limits it more, "
                        "tools/floquet_resolution.py)")


class Compute(Section):
    """Where per-trial work runs (trunkdyn.runtime.parallel); results are identical either way."""

    scheduler_address: Optional[Annotated[str, Field(min_length=1)]] = Field(
        None, description="null: locally (a local cluster of compute.workers); else a running Dask scheduler, e.g. "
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
    reflex: Reflex = Reflex()
    recordings: Recordings = Recordings()
    lift: Lift = Lift()
    compute: Compute = Compute()

    def resolved(self) -> "Config":
        """The configuration the solves use: itself for the dissertation's profile; for
        the anatomical one, its model resolved (:meth:`Model.resolved`) and its
        ``jerk_weight`` in place of ``muscle_forces.jerk_weight``."""
        if self.model.profile == "dissertation":
            return self
        return self.updated({"model": self.model.resolved().model_dump(mode="json"),
                             "muscle_forces": {"jerk_weight": self.model.anatomical.jerk_weight}})

    def for_recordings(self) -> "Config":
        """The configuration of a measured movement: :attr:`recordings` in place of
        ``model.profile``, ``model.hill.stress_Pa``, ``model.anatomical.sacral_slope_deg``
        and ``muscle_forces.n_steps`` (not yet resolved: :meth:`resolved` follows)."""
        r = self.recordings
        return self.updated({"model": {"profile": r.profile, "hill": {"stress_Pa": r.stress_Pa},
                                       "anatomical": {"sacral_slope_deg": r.sacral_slope_deg}},
                             "muscle_forces": {"n_steps": r.n_steps}})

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
        for h in self.sensitivity.horizons_s:
            if h < f1 - 1e-9:
                raise ValueError(f"sensitivity.horizons_s: {h:g} s ends before the default fit "
                                 f"window stability.fit_s = [{f0:g}, {f1:g}] s")
        return self


#: The dissertation's choices: what every library function takes when given no config.
DEFAULTS = Config()
