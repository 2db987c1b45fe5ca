"""Notebook 06's whole-cycle widget: a subject's cycle re-solved with other parameters.

:func:`resolve_cycle` solves the whole cycle by the simultaneous scheme (the study's
``muscle_forces`` stage: :func:`trunkdyn.optimize.schemes.solve_simultaneous`) with the
disc stiffnesses, the Hill gains q and c, the cost coefficients of eq. 5.18
(:data:`~.explore.STEP_OVERRIDES`) and the extensors' strength (``model.strength``, as the
fatigued cycles of notebook 06b) set by the sliders, and returns the group activations and
the S1 loads over the cycle. With the defaults it is the stored cycle (the same problem,
from the machine's cache, to the same optimum, tested). Setups and translated problems of
values seen before come from the machine's cache (:mod:`trunkdyn.optimize.problem`), so
moving a slider back costs the solve alone.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from ..config import DEFAULTS, Config
from ..errors import InputError, SolverError
from .explore import (_controls_box, _load_stored, _with_overrides, parameter_sliders,
                      step_parameters)

__all__ = ["CycleView", "resolve_cycle", "stored_cycle", "plot_cycle", "cycle_controls"]


class CycleView(NamedTuple):
    """What :func:`resolve_cycle` and :func:`stored_cycle` return (arrays over the cycle's
    steps)."""

    subject: int
    status: str                  # Ipopt's status (or why the cycle was not solved)
    solved: bool
    time_s: np.ndarray           # s, the steps' times
    group_activation: dict       # group → f_max-weighted mean activation per step (0-1)
    s1_compression_N: np.ndarray
    s1_shear_N: np.ndarray
    objective_W: float           # W, metabolic power summed over the steps (eq. 5.18)
    max_eom_residual: float      # largest EOM residual, recomputed with NumPy
    parameters: dict             # the values of STEP_OVERRIDES and extensor_strength used
    elapsed_s: float             # wall time of the re-solve (0 for a stored cycle)


def _view(ds, status: str, parameters: dict, elapsed: float) -> CycleView:
    groups = {str(g): np.asarray(ds["group_activation"].sel(group=g).values, float)
              for g in ds["group"].values}
    return CycleView(int(ds.attrs["subject"]), status, True, np.asarray(ds["time"].values),
                     groups, np.asarray(ds["s1_compression_N"].values, float),
                     np.asarray(ds["s1_shear_N"].values, float),
                     float(ds.attrs["objective_W"]),
                     float(np.abs(ds["eom_residual"].values).max()), parameters, elapsed)


def stored_cycle(stored) -> CycleView:
    """A stored ``trunkdyn muscle-forces`` result (Dataset or netCDF path) as a
    :class:`CycleView`, without solving."""
    ds = _load_stored(stored)
    return _view(ds, f"stored ({ds.attrs.get('scheme', '')} scheme)", {}, 0.0)


def resolve_cycle(subject: int = 1, config: Config = DEFAULTS, *, angles=None,
                  extensor_strength: float = 1.0, **overrides) -> CycleView:
    """Re-solve a subject's whole cycle with changed model parameters (module docstring).

    Parameters
    ----------
    subject : int
        Model subject 1-5 (Table 6.1).
    config : trunkdyn.config.Config
        Study configuration; its ``muscle_forces.n_steps`` steps are solved as one closed
        cycle, whatever its ``scheme``.
    angles : path-like, optional
        Angle file (default: the subject's SYNTHETIC cycle).
    extensor_strength : float
        Factor in (0, 1] on the maximal force of ``model.strength.groups`` (the
        extensors): 1 is the fresh trunk, Ch. 3's 0.6424 the fatigued one.
    **overrides
        Any of :data:`~.explore.STEP_OVERRIDES`, in the units of ``params.yaml``.

    Returns
    -------
    CycleView
        A cycle Ipopt cannot solve is returned with ``solved=False``, its reason in
        ``status`` and empty arrays (so a slider can move on).
    """
    from ..optimize import schemes as sc
    from ..optimize.assembly import cycle_kinematics, problem_for, setup_for, strength_setup

    if not isinstance(extensor_strength, (int, float)) or not 0 < extensor_strength <= 1:
        raise InputError(f"extensor_strength must be in (0, 1], got {extensor_strength!r}")
    t0 = time.perf_counter()
    config = _with_overrides(config, overrides).resolved()
    used = {**step_parameters(config), "extensor_strength": float(extensor_strength)}
    kin = cycle_kinematics(subject, config.muscle_forces.n_steps, angles)
    setup = setup_for(subject, config.model, kin)
    if extensor_strength != 1.0:
        setup = strength_setup(setup, config.model.strength.model_copy(
            update={"factor": float(extensor_strength)}))
    problem = problem_for(setup, kin, config.muscle_forces)
    try:
        sol = sc.solve_simultaneous(problem, kin)
    except SolverError as exc:
        empty = np.array([])
        return CycleView(int(subject), str(exc), False, np.asarray(kin["time"].values), {},
                         empty, empty, float("nan"), float("nan"), used,
                         time.perf_counter() - t0)
    ds = sc.to_dataset(problem, sol, kin, synthetic=bool(kin.attrs.get("synthetic", 0)))
    return _view(ds, str(sol.status[0]), used, time.perf_counter() - t0)


def plot_cycle(axes, view: CycleView, *, reference: CycleView | None = None,
               reference_label: str = "reference", groups=None) -> None:
    """Activation per group over the cycle (``axes[0]``) and the S1 loads (``axes[1]``) of
    a :class:`CycleView`, with ``reference`` (e.g. the stored cycle) dashed grey beneath.
    ``groups`` limits the groups drawn (default: all of the view's)."""
    from matplotlib import colormaps

    ax_a, ax_l = axes
    names = list(groups or (view.group_activation or (reference.group_activation
                                                        if reference else {})))
    palette = colormaps["tab20"]
    for i, g in enumerate(names):
        colour = palette((2 * i) % 20 + (2 * i) // 20)
        if reference is not None and reference.solved and g in reference.group_activation:
            ax_a.plot(reference.time_s, 100 * reference.group_activation[g], "--",
                      color=colour, alpha=0.5, lw=1)
        if view.solved and g in view.group_activation:
            ax_a.plot(view.time_s, 100 * view.group_activation[g], color=colour, label=g)
    ax_a.set(xlabel="time (s)", ylabel="activation (%)",
             title=f"subject {view.subject}: {view.status if view.solved else 'not solved'}")
    ax_a.legend(fontsize=7, ncol=2)
    for series, colour, label in (("s1_compression_N", "C1", "compression"),
                                  ("s1_shear_N", "C2", "shear")):
        if reference is not None and reference.solved:
            ax_l.plot(reference.time_s, getattr(reference, series), "--", color="0.6", lw=1)
        if view.solved:
            ax_l.plot(view.time_s, getattr(view, series), color=colour, label=label)
    ax_l.set(xlabel="time (s)", ylabel="load at S1 (N)",
             title=f"S1 loads (dashed: {reference_label})" if reference is not None
             else "S1 loads")
    ax_l.legend(fontsize=8)


def cycle_controls(config: Config, callback):
    """Notebook 06's whole-cycle controls: the sliders of :func:`~.explore.step_controls`
    (disc stiffnesses on a log scale within a factor of 4, q, c, the cost coefficients)
    and the extensors' strength; ``callback(extensor_strength, **overrides)`` is called
    with their values when a slider is released.

    Returns
    -------
    (dict, ipywidgets.VBox)
    """
    import ipywidgets as widgets

    controls = parameter_sliders(config)
    controls["extensor_strength"] = widgets.FloatSlider(
        value=1.0, min=0.3, max=1.0, step=0.01, description="extensor strength")
    return controls, _controls_box(controls, callback)
