"""SYNTHETIC cohort of the stability study (Chapter 3 design) with known ground truth.

The dissertation's recordings are not public. This module generates a cohort with the
same design — 10 subjects × fatigue (before, after) × task (symmetric, asymmetric) ×
pelvis (constrained, free) × 2 replicates = 160 trials of 60 s at 100 Hz — and writes each
trial in the sensor-export format of Appendix B, with ``synthetic 1`` in its header.
Every file, table and dataset made from it says it is synthetic.

The generating model
--------------------
Metronome-paced flexion. The movement phase advances at the subject's pace,
``φ(t) = 2π t / T + φ0 + e(t)``, where ``e`` is an Ornstein-Uhlenbeck phase error
(metronome tracking; SD ``phase_sd``, time constant ``phase_tau``). Subjects pace a little
ahead of the 2-s metronome (T = 1.86-1.92 s) so that 60 s always hold at least the 30
complete cycles the analysis needs (5 dropped + 20 kept + 5 dropped, Chapter 3).

Reference trajectory. Lumbar flexion ``A_k g(φ)`` with ``g(φ) = (1 − cos φ)/2`` (upright
at φ = 0, full flexion at φ = π), ``A`` ≈ 60° (the target is reached "by means of 60° of
trunk flexion", Chapter 3) and a per-cycle amplitude ``A_k = A (1 + amp_cv ξ_k)``. The
asymmetric (one-handed) reach adds lateral bend and axial twist in phase with flexion
("simultaneous torso flexion and axial rotation", Chapter 3); the free pelvis adds pelvic
flexion (lumbo-pelvic rhythm), which both sensors see and the relative rotation removes.

Local stability. The lumbar angles deviate from the reference by ``δ(t)`` (3 angles),
a linear stochastic system whose rate depends on the movement phase,

    dδ = r(φ) δ dt + σ √b(φ) dW,    r(φ) = λ_local − (λ_local + K) b(φ),

with ``b(φ) = exp((cos φ − 1)/w²)`` a bump at the upright posture. In the unsupported
movement deviations grow at the *local divergence rate* ``λ_local`` (1/s); at the upright
instant the thorax touches the suspended sphere of the protocol (Chapter 3) and deviations
contract at rate ``K`` while new variability ``σ`` enters. Over a whole cycle the orbit is
stable (the Floquet exponent ``λ_local (1 − f) − K f`` is negative, f the bump's mean), but
nearby trajectories diverge at ``λ_local`` during the movement: ``λ_local`` is the
stability parameter. It is the subject's base rate times ``1 + fatigue_effect`` when
fatigued (and ``1 + task_effect``, ``1 + pelvis_effect`` for asymmetric and free trials), so
fatigue lowers stability by a known amount. The Rosenstein estimate on x(t) is a biased,
monotone and much flatter function of ``λ_local`` (neighbour selection and noise add a
baseline), which is why the default effect is large; the tests check that the pipeline
recovers its direction and significance, and notebook 03 shows the calibration curve.

Sensor noise. Each sensor's matrix is rotated by an independent small random rotation per
frame (SD ``noise_deg`` about each axis) and printed to 6 decimals.

Determinism. Each trial draws from ``numpy.random.default_rng([seed, subject, code])``,
so a trial is identical whatever else is generated, and the same seed gives the same
files byte for byte.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..config import DEFAULTS, Synth
from ..design import LEVELS, REPLICATES, cells, subject_name, trial_name
from ..io.sensor_export import write_sensor_export

__all__ = ["Synth", "subject_parameters", "simulate_trial", "trial_rotations",
           "write_cohort", "true_lambda"]

FATIGUE, TASK, PELVIS = LEVELS["fatigue"], LEVELS["task"], LEVELS["pelvis"]


def _code(fatigue, task, pelvis, replicate) -> int:
    return (FATIGUE.index(fatigue) * 8 + TASK.index(task) * 4 + PELVIS.index(pelvis) * 2
            + REPLICATES.index(replicate))


def subject_parameters(p: Synth, subject: int) -> dict:
    """Per-subject draws: pace, flexion amplitude, base exponent (deterministic)."""
    rng = np.random.default_rng([p.seed, subject, 999])
    return {
        "period_s": float(rng.uniform(*p.period_range_s)),
        "flexion_deg": float(p.flexion_deg + p.flexion_sd_deg * rng.standard_normal()),
        "lambda_subject": float(p.lambda_base * np.exp(p.lambda_subject_cv * rng.standard_normal())),
    }


def true_lambda(p: Synth, subject: int, fatigue: str, task: str, pelvis: str) -> float:
    """Local divergence rate λ_local of the generating dynamics, 1/s (the ground truth)."""
    lam = subject_parameters(p, subject)["lambda_subject"]
    lam *= 1.0 + (p.fatigue_effect if fatigue == "after" else 0.0)
    lam *= 1.0 + (p.task_effect if task == "asymmetric" else 0.0)
    lam *= 1.0 + (p.pelvis_effect if pelvis == "free" else 0.0)
    return float(lam)


def _ou(rng, n: int, dt: float, sd: float, tau: float) -> np.ndarray:
    a = np.exp(-dt / tau)
    e = np.empty(n)
    e[0] = sd * rng.standard_normal()
    w = sd * np.sqrt(1 - a * a) * rng.standard_normal(n)
    for k in range(1, n):
        e[k] = a * e[k - 1] + w[k]
    return e


def simulate_trial(p: Synth, subject: int, fatigue: str, task: str, pelvis: str,
                   replicate: int) -> dict:
    """Lumbar and pelvic angles (rad) of one synthetic trial, before sensor noise.

    Returns a dict with ``time`` (s), ``lumbar`` (frame, 3: flexion, bend, twist),
    ``pelvis`` (frame, 3) and ``lambda_true`` (1/s).
    """
    sub = subject_parameters(p, subject)
    rng = np.random.default_rng([p.seed, subject, _code(fatigue, task, pelvis, replicate)])
    n = int(round(p.duration_s * p.fs_hz))
    t = np.arange(n) / p.fs_hz
    lam = true_lambda(p, subject, fatigue, task, pelvis)
    period = sub["period_s"]
    phi0 = 0.0  # each trial starts upright, on a metronome beat
    phase = 2 * np.pi * t / period + phi0 + _ou(rng, n, 1 / p.fs_hz, p.phase_sd, p.phase_tau)
    g = 0.5 * (1.0 - np.cos(phase))
    cycle = np.floor(phase / (2 * np.pi)).astype(int)
    amp = 1.0 + p.amp_cv * rng.standard_normal(cycle.max() - cycle.min() + 1)
    a_k = amp[cycle - cycle.min()]
    bump = np.exp((np.cos(phase) - 1.0) / p.contact_width**2)
    rate = lam - (lam + p.contraction_per_s) * bump
    kick = (np.radians(p.deviation_deg) * np.sqrt(1.0 / p.fs_hz)
            * np.sqrt(bump)[:, None] * rng.standard_normal((n, 3)))
    dev = np.zeros((n, 3))
    growth = 1.0 + rate / p.fs_hz
    for k in range(1, n):
        dev[k] = dev[k - 1] * growth[k - 1] + kick[k]
    asym = task == "asymmetric"
    bend = p.asym_bend_deg if asym else p.sym_bend_deg
    twist = p.asym_twist_deg if asym else p.sym_twist_deg
    lumbar = np.column_stack([
        np.radians(sub["flexion_deg"]) * a_k * g,
        np.radians(bend) * a_k * g,
        np.radians(twist) * a_k * g,
    ]) + dev
    pel = np.radians(p.pelvis_free_deg if pelvis == "free" else p.pelvis_fixed_deg)
    pelvis_angles = np.column_stack([pel * g, np.zeros(n), (0.2 * pel if asym else 0.0) * g])
    return {"time": t, "lumbar": lumbar, "pelvis": pelvis_angles, "lambda_true": lam,
            "rng": rng}


def trial_rotations(p: Synth, sim: dict) -> tuple[np.ndarray, np.ndarray]:
    """Sensor-to-lab matrices (T10, S1) of a simulated trial, with sensor noise."""
    rng = sim["rng"]
    n = sim["time"].size
    mount = Rotation.from_euler("ZYX", rng.normal(0, np.radians(5), 3))  # S1 sensor in lab
    kyphosis = Rotation.from_euler("Z", -np.radians(15))  # T10 sensor vs S1 when upright
    pelvis = Rotation.from_euler("ZYX", sim["pelvis"])
    lumbar = Rotation.from_euler("ZYX", sim["lumbar"])
    s1 = mount * pelvis
    t10 = s1 * kyphosis * lumbar
    noise = np.radians(p.noise_deg)
    s1 = s1 * Rotation.from_rotvec(noise * rng.standard_normal((n, 3)))
    t10 = t10 * Rotation.from_rotvec(noise * rng.standard_normal((n, 3)))
    return t10.as_matrix(), s1.as_matrix()


def write_cohort(out_dir: str | os.PathLike, p: Synth = DEFAULTS.synth,
                 subjects=None, trials=None) -> list[dict]:
    """Write the SYNTHETIC cohort as sensor exports ``<out>/<subject>/<trial>.exp``.

    Parameters
    ----------
    out_dir : path-like
        Output directory.
    p : trunkdyn.config.Synth
        Model parameters and seed (the ``synth`` section of ``params.yaml``).
    subjects : iterable of int, optional
        Subjects to write (default: those of the ``cohort`` section's defaults, 1..10).
    trials : iterable of (fatigue, task, pelvis, replicate), optional
        Trials to write (default all 16).

    Returns
    -------
    list of dict
        One row per trial: subject, fatigue, task, pelvis, replicate, path, lambda_true,
        and the subject parameters (the ground-truth table).
    """
    out = Path(out_dir)
    rows = []
    subjects = DEFAULTS.cohort.subject_numbers if subjects is None else subjects
    for s in subjects:
        sub = subject_parameters(p, s)
        for f, tk, pv, r in (cells() if trials is None else trials):
            sim = simulate_trial(p, s, f, tk, pv, r)
            t10, s1 = trial_rotations(p, sim)
            path = out / subject_name(s) / f"{trial_name(f, tk, pv, r)}.exp"
            write_sensor_export(path, sim["time"], t10, s1, header={
                "synthetic": 1,
                "note": "SYNTHETIC DATA generated by trunkdyn.synth (not a recording)",
                "subject": subject_name(s),
                "condition": trial_name(f, tk, pv, r),
                "sampling_rate_hz": f"{p.fs_hz:g}",
                "seed": p.seed,
                "lambda_true_per_s": f"{sim['lambda_true']:.6f}",
            })
            rows.append({"subject": subject_name(s), "fatigue": f, "task": tk, "pelvis": pv,
                         "replicate": r, "path": str(path.relative_to(out)),
                         "lambda_true": sim["lambda_true"], **sub, "synthetic": 1})
    return rows

