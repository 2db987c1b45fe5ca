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
files byte for byte — on any machine, not only on this one. The written numbers are made
from IEEE-754 operations that are correctly rounded by definition (+, −, ×, ÷, √, floor,
ldexp) and from the bit generator's integers, never from a function whose last bit depends
on the CPU: numpy's ``sin``/``cos``/``exp`` and glibc's ``libm`` (which Python's ``math``
calls) pick SIMD or FMA code paths per processor and differ in the last bit of about one
result in a thousand. So the few transcendental functions are computed here (:func:`_exp`,
:func:`_log`, :func:`_sincos`: range reduction and fixed polynomials, about 1e-16), the
normal draws are Box–Muller transforms of ``Generator.random`` (numpy's ziggurat calls
``libm`` in its tails), rotations are multiplied element by element in a fixed order (no
BLAS, no ``scipy.spatial.transform``), and the values are printed with Python's correctly
rounded formatting. ``tests/test_synth.py`` checks the files are byte-identical with numpy's
CPU dispatch, glibc's and OpenBLAS's kernels switched to older instruction sets.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..config import DEFAULTS, Synth
from ..design import LEVELS, REPLICATES, cells, subject_name, trial_name
from ..io.sensor_export import write_sensor_export

__all__ = ["Synth", "subject_parameters", "simulate_trial", "trial_rotations",
           "write_cohort", "true_lambda"]

FATIGUE, TASK, PELVIS = LEVELS["fatigue"], LEVELS["task"], LEVELS["pelvis"]


def _code(fatigue, task, pelvis, replicate) -> int:
    return (FATIGUE.index(fatigue) * 8 + TASK.index(task) * 4 + PELVIS.index(pelvis) * 2
            + REPLICATES.index(replicate))


# ---------------------------------------------------------------- CPU-independent arithmetic
# Every function below uses only correctly rounded IEEE-754 operations in a fixed order, so
# its result is the same bits whatever SIMD, FMA or BLAS kernel the machine would choose.

_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # fdlibm split
_PIO2 = (1.57079632673412561417e+00, 6.07710050630396597660e-11,
         2.02226624871116645580e-21)                  # pi/2 in three parts (fdlibm)
_EXP_C = [1.0 / math.factorial(k) for k in range(14)]            # |r| <= ln2/2: < 1e-17
_SIN_C = [(-1) ** k / math.factorial(2 * k + 1) for k in range(9)]   # |r| <= pi/4
_COS_C = [(-1) ** k / math.factorial(2 * k) for k in range(10)]
_ATANH_C = [1.0 / (2 * k + 1) for k in range(11)]                  # |s| <= 0.172


def _horner(coef, z):
    acc = np.full_like(z, coef[-1])
    for c in coef[-2::-1]:
        acc = acc * z + c
    return acc


def _exp(x):
    """exp(x), elementwise, from + − × and ldexp (about 1 ulp; the same bits everywhere)."""
    x = np.asarray(x, dtype=float)
    k = np.rint(x * (1.0 / _LN2_HI))
    r = (x - k * _LN2_HI) - k * _LN2_LO
    return np.ldexp(_horner(_EXP_C, r), k.astype(int))


def _log(x):
    """Natural logarithm of x > 0, elementwise, as 2 atanh((m − 1)/(m + 1)) + e ln 2."""
    m, e = np.frexp(np.asarray(x, dtype=float))
    low = m < 0.7071067811865476
    m = np.where(low, 2.0 * m, m)
    e = (e - low).astype(float)
    f = m - 1.0
    s = f / (2.0 + f)
    return e * _LN2_HI + (2.0 * s * _horner(_ATANH_C, s * s) + e * _LN2_LO)


def _sincos(x):
    """(sin x, cos x), elementwise: reduction by pi/2 in three parts, then Taylor
    polynomials on [−pi/4, pi/4] (about 1e-16 for the |x| < 1e5 used here)."""
    x = np.asarray(x, dtype=float)
    k = np.rint(x * (2.0 / math.pi))
    r = x - k * _PIO2[0] - k * _PIO2[1] - k * _PIO2[2]
    z = r * r
    s = r * _horner(_SIN_C, z)
    c = _horner(_COS_C, z)
    q = np.mod(k.astype(np.int64), 4)
    sin = np.select([q == 0, q == 1, q == 2], [s, c, -s], -c)
    cos = np.select([q == 0, q == 1, q == 2], [c, -s, -c], s)
    return sin, cos


def _normal(rng, size):
    """Standard normal draws of the given size: Box–Muller on ``rng.random`` (whose
    doubles are the bit generator's integers times 2**-53, exact on every machine)."""
    count = int(np.prod(size))
    half = (count + 1) // 2
    u = rng.random((2, half))
    radius = np.sqrt(-2.0 * _log(1.0 - u[0]))
    sin, cos = _sincos(2.0 * math.pi * u[1])
    return np.concatenate([radius * cos, radius * sin])[:count].reshape(size)


def _radians(deg):
    return np.asarray(deg, dtype=float) * (math.pi / 180.0)


def _matmul(a, b):
    """Products of stacks of 3 × 3 matrices, each element a·b summed left to right."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    out = np.empty(a.shape)
    for i in range(3):
        for j in range(3):
            out[..., i, j] = (a[..., i, 0] * b[..., 0, j] + a[..., i, 1] * b[..., 1, j]
                              + a[..., i, 2] * b[..., 2, j])
    return out


def _euler_zyx(angles):
    """Matrices of intrinsic Z-Y'-X'' rotations (angles rad, (..., 3)): Rz Ry Rx, as
    ``scipy.spatial.transform.Rotation.from_euler("ZYX", ...)``."""
    (sa, sb, sc), (ca, cb, cc) = _sincos(np.moveaxis(np.asarray(angles, float), -1, 0))
    return np.stack([
        np.stack([ca * cb, ca * sb * sc - sa * cc, ca * sb * cc + sa * sc], -1),
        np.stack([sa * cb, sa * sb * sc + ca * cc, sa * sb * cc - ca * sc], -1),
        np.stack([-sb, cb * sc, cb * cc], -1),
    ], -2)


def _rotvec(v):
    """Matrices of rotation vectors (rad, (..., 3)) by Rodrigues' formula,
    I + (sin θ/θ) K + ((1 − cos θ)/θ²) K², with 1 − cos θ = 2 sin²(θ/2)."""
    v = np.asarray(v, float)
    theta = np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2])
    safe = np.where(theta > 0.0, theta, 1.0)
    sin, _ = _sincos(theta)
    half, _ = _sincos(0.5 * theta)
    a = np.where(theta > 0.0, sin / safe, 1.0)
    b = np.where(theta > 0.0, 2.0 * (half / safe) * (half / safe), 0.5)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    zero = np.zeros_like(x)
    k = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                  np.stack([-y, x, zero], -1)], -2)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * _matmul(k, k)


# ---------------------------------------------------------------- the generating model

def subject_parameters(p: Synth, subject: int) -> dict:
    """Per-subject draws: pace, flexion amplitude, base exponent (deterministic)."""
    rng = np.random.default_rng([p.seed, subject, 999])
    period = float(rng.uniform(*p.period_range_s))
    z = _normal(rng, 2)
    return {
        "period_s": period,
        "flexion_deg": float(p.flexion_deg + p.flexion_sd_deg * z[0]),
        "lambda_subject": float(p.lambda_base * _exp(p.lambda_subject_cv * z[1])),
    }


def true_lambda(p: Synth, subject: int, fatigue: str, task: str, pelvis: str) -> float:
    """Local divergence rate λ_local of the generating dynamics, 1/s (the ground truth)."""
    lam = subject_parameters(p, subject)["lambda_subject"]
    lam *= 1.0 + (p.fatigue_effect if fatigue == "after" else 0.0)
    lam *= 1.0 + (p.task_effect if task == "asymmetric" else 0.0)
    lam *= 1.0 + (p.pelvis_effect if pelvis == "free" else 0.0)
    return float(lam)


def _ou(rng, n: int, dt: float, sd: float, tau: float) -> np.ndarray:
    a = float(_exp(-dt / tau))
    w = (sd * math.sqrt(1 - a * a) * _normal(rng, n)).tolist()
    e = [sd * float(_normal(rng, 1)[0])]
    for k in range(1, n):
        e.append(a * e[-1] + w[k])
    return np.array(e)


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
    phase = 2 * math.pi * t / period + phi0 + _ou(rng, n, 1 / p.fs_hz, p.phase_sd, p.phase_tau)
    _, cos_phase = _sincos(phase)
    g = 0.5 * (1.0 - cos_phase)
    cycle = np.floor(phase / (2 * math.pi)).astype(int)
    amp = 1.0 + p.amp_cv * _normal(rng, cycle.max() - cycle.min() + 1)
    a_k = amp[cycle - cycle.min()]
    bump = _exp((cos_phase - 1.0) / p.contact_width**2)
    rate = lam - (lam + p.contraction_per_s) * bump
    kick = (_radians(p.deviation_deg) * math.sqrt(1.0 / p.fs_hz)
            * np.sqrt(bump)[:, None] * _normal(rng, (n, 3)))
    growth = (1.0 + rate / p.fs_hz).tolist()
    dev = np.zeros((n, 3))
    for j in range(3):                  # d[k] = d[k-1] g[k-1] + kick[k], in Python floats
        d, kj, col = 0.0, kick[:, j].tolist(), [0.0]
        for k in range(1, n):
            d = d * growth[k - 1] + kj[k]
            col.append(d)
        dev[:, j] = col
    asym = task == "asymmetric"
    bend = p.asym_bend_deg if asym else p.sym_bend_deg
    twist = p.asym_twist_deg if asym else p.sym_twist_deg
    lumbar = np.column_stack([
        _radians(sub["flexion_deg"]) * a_k * g,
        _radians(bend) * a_k * g,
        _radians(twist) * a_k * g,
    ]) + dev
    pel = _radians(p.pelvis_free_deg if pelvis == "free" else p.pelvis_fixed_deg)
    pelvis_angles = np.column_stack([pel * g, np.zeros(n), (0.2 * pel if asym else 0.0) * g])
    return {"time": t, "lumbar": lumbar, "pelvis": pelvis_angles, "lambda_true": lam,
            "rng": rng}


def trial_rotations(p: Synth, sim: dict) -> tuple[np.ndarray, np.ndarray]:
    """Sensor-to-lab matrices (T10, S1) of a simulated trial, with sensor noise."""
    rng = sim["rng"]
    n = sim["time"].size
    mount = _euler_zyx(_radians(5.0) * _normal(rng, 3))               # S1 sensor in lab
    kyphosis = _euler_zyx([-_radians(15.0), 0.0, 0.0])  # T10 sensor vs S1 when upright
    s1 = _matmul(mount, _euler_zyx(sim["pelvis"]))
    t10 = _matmul(_matmul(s1, kyphosis), _euler_zyx(sim["lumbar"]))
    noise = _radians(p.noise_deg)
    s1 = _matmul(s1, _rotvec(noise * _normal(rng, (n, 3))))
    t10 = _matmul(t10, _rotvec(noise * _normal(rng, (n, 3))))
    return t10, s1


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

