"""Callbacks of the notebooks' interactive widgets (notebooks 03 and 06).

The notebooks only wire ipywidgets sliders to these functions; everything they compute is
the library's own code, so a figure drawn from a slider is the pipeline's result for
those values.

- :func:`divergence_view`: Rosenstein divergence curve and λmax of one series for a
  chosen embedding dimension, delay, fit window and Theiler window (Chapters 2-3).
- :func:`trial_series`: the preprocessed series of a per-trial result of the pipeline.
- :func:`resolve_step`: one time step of the muscle-force problem (Chapters 5-6) re-solved
  with other disc stiffnesses, muscle gains or cost coefficients (the whole cycle:
  :mod:`~.cycle_explore`).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import stability as st
from ..config import DEFAULTS, Config, CostParameters, Stability
from ..errors import InputError, SolverError
from ..optimize.formulation import STATE, metabolic_power

__all__ = ["DivergenceView", "divergence_view", "trial_series", "plot_divergence",
           "StepView", "STEP_OVERRIDES", "step_parameters", "resolve_step", "stored_step", "plot_step",
           "show_widgets", "widgets_enabled", "ENV_WIDGETS", "WIDGETS_NOTE",
           "divergence_controls", "step_controls", "parameter_sliders"]


class DivergenceView(NamedTuple):
    """What :func:`divergence_view` returns (unpacks as ``t, curve, lam, fit_line``)."""

    time: np.ndarray          # s, k·dt for k = 0..horizon
    curve: np.ndarray         # ⟨ln d(k)⟩
    lambda_max: float         # 1/s, slope over the fit window
    fit_line: tuple           # ((t_start, t_end), (y_start, y_end)) of the fitted line


def divergence_view(series, stability: Stability = DEFAULTS.stability,
                    **overrides) -> DivergenceView:
    """Divergence curve, λmax and the fitted line of ``series`` for one choice of parameters.

    Parameters
    ----------
    series : array (N,)
        A preprocessed series x(t) (e.g. :func:`trial_series`).
    stability : trunkdyn.config.Stability
        The settings (default the study's: n = 6, Td = 30 samples, fit 0-1.5 s, ...).
    **overrides
        Keyword arguments of :func:`trunkdyn.stability.max_lyapunov` that replace the
        section's (``dim``, ``delay_samples``, ``fit_s``, ``theiler_samples``, ...).

    Returns
    -------
    DivergenceView
        Exactly :func:`trunkdyn.stability.max_lyapunov`'s curve and λmax.
    """
    r = stability.feed(st.max_lyapunov, series, **overrides)
    ft = (float(r.fit[0]), float(r.fit[1]))
    line = (ft, tuple(float(r.intercept + r.lambda_max * t) for t in ft))
    return DivergenceView(r.time, r.divergence, float(r.lambda_max), line)


def trial_series(path) -> dict:
    """The series and settings stored by ``trunkdyn trials`` for one trial
    (:func:`trunkdyn.io.trials.read_trial_series`), with a ``label`` for plots and
    ``lambda_max`` (1/s, as stored)."""
    from ..io.trials import read_trial_series

    t = read_trial_series(path)
    p = Path(path)
    t["lambda_max"] = t["stored_lambda_max"]
    t["synthetic"] = bool(t["synthetic"])
    t["label"] = (f"{t['subject']} {p.stem}" + (" (SYNTHETIC)" if t["synthetic"] else ""))
    return t


def plot_divergence(ax, view: DivergenceView, *, title: str = "", reference=None) -> None:
    """Draw a :class:`DivergenceView` on a matplotlib axis (curve, fit window, line).

    ``reference`` (another view, e.g. the defaults) is drawn in grey underneath.
    """
    if reference is not None:
        ax.plot(reference.time, reference.curve, color="0.7", lw=1,
                label=f"defaults: λmax = {reference.lambda_max:.3f} /s")
    ax.plot(view.time, view.curve, color="C0", label="⟨ln d(t)⟩")
    ax.axvspan(*view.fit_line[0], color="tab:green", alpha=0.12, label="fit window")
    ax.plot(*view.fit_line, color="tab:red", lw=2,
            label=f"fit: λmax = {view.lambda_max:.3f} /s")
    ax.set(xlabel="time (s)", ylabel="mean log divergence", title=title)
    ax.legend(fontsize=8, loc="lower right")


# --------------------------------------------------------------------------- muscle forces

#: Parameters :func:`resolve_step` can change: name (the configuration field) → (its path
#: in :class:`trunkdyn.config.Config`, unit).
STEP_OVERRIDES = {
    "k_axial_N_m": (("model", "discs"), "N/m"),
    "k_shear_N_m": (("model", "discs"), "N/m"),
    "k_rot_N_m_rad": (("model", "discs"), "N·m/rad"),
    "stiffness_gain": (("model", "hill"), "1 (eq. 5.10 q)"),
    "damping_gain_s": (("model", "hill"), "s (eq. 5.10 c)"),
    "sin_coefficient_W_kg": (("muscle_forces", "cost"), "W/kg (eq. 5.18)"),
    "cos_coefficient_W_kg": (("muscle_forces", "cost"), "W/kg (eq. 5.18)"),
}


def step_parameters(config: Config) -> dict:
    """The values of :data:`STEP_OVERRIDES` in ``config``."""
    out = {}
    for name, (path, _unit) in STEP_OVERRIDES.items():
        node = config
        for part in path:
            node = getattr(node, part)
        out[name] = getattr(node, name)
    return out


def _with_overrides(config: Config, overrides: dict) -> Config:
    unknown = sorted(set(overrides) - set(STEP_OVERRIDES))
    if unknown:
        raise InputError(f"unknown parameter(s) {', '.join(unknown)}; resolve_step changes "
                         f"{', '.join(STEP_OVERRIDES)}")
    changes: dict = {}
    for name, value in overrides.items():
        if value is None:
            continue
        node = changes
        for part in STEP_OVERRIDES[name][0]:
            node = node.setdefault(part, {})
        node[name] = float(value)
    return config.updated(changes) if changes else config


class StepView(NamedTuple):
    """What :func:`resolve_step` returns."""

    subject: int
    step: int
    time_s: float
    status: str                 # Ipopt's status of the step (or why it was not solved)
    solved: bool
    group_activation: dict      # group → f_max-weighted mean activation (0-1)
    s1_compression_N: float
    s1_shear_N: float
    power_W: float              # metabolic power of the step (eq. 5.18)
    max_eom_residual: float     # largest EOM residual of the step, recomputed with NumPy
    parameters: dict            # the values of STEP_OVERRIDES used


#: Variables of a muscle-forces Dataset holding each state of :data:`STATE` (SI).
_STORED = {"y_mm": "y_m", "vy_mm_s": "y_dot_m_s", "ay_mm_s2": "y_ddot_m_s2",
           "z_mm": "z_m", "vz_mm_s": "z_dot_m_s", "az_mm_s2": "z_ddot_m_s2"}


def _load_stored(stored):
    import xarray as xr

    from ..io import read_netcdf

    if stored is None or isinstance(stored, xr.Dataset):
        return stored
    return read_netcdf(stored, stage="muscle_forces")


def _solve_after(problem, kin, step: int, stored):
    """Step ``step`` alone, its previous state taken from the stored solution."""
    from ..optimize import schemes as sc, starts

    pos = problem.pos
    nlp = problem.nlp
    p = np.zeros(len(nlp.params))
    for name in ("theta", "theta_dot", "theta_ddot"):
        p[pos[name]] = np.asarray(kin[name].values[step], float)
    prev = stored.isel(time=step - 1)
    for name in STATE:
        p[pos[f"prev_{name}"]] = 1e3 * np.asarray(prev[_STORED[name]].values, float)
    one = kin.isel(time=[step])
    x0 = starts.initial_guess(problem, one)[0]
    res = nlp.solve(x0, p=p, write_back=False)
    sol = sc.CycleSolution("per-step", res.x[None, :], [res.status],
                           np.array([res.iterations]), np.array([np.nan]), res.objective)
    return res.success, res.status, sol, one


def resolve_step(subject: int = 1, step: int = 0, config: Config = DEFAULTS, *,
                 stored=None, angles=None, **overrides) -> StepView:
    """Re-solve time step ``step`` of a subject's cycle with changed model parameters.

    With ``stored`` (a ``trunkdyn muscle-forces`` result: Dataset or netCDF path), step
    ``step`` is solved on its own, one NLP of the per-step scheme
    (:func:`trunkdyn.optimize.schemes.step_problem`), linked by Newmark's rule to the
    stored state of step ``step − 1``; step 0 is solved alone as the cycle's first step.
    Without it, the whole cycle is solved by the per-step scheme
    (:func:`trunkdyn.optimize.schemes.solve_per_step`) and step ``step`` reported: with
    no overrides this is the step of ``trunkdyn muscle-forces --scheme per-step``.

    Parameters
    ----------
    subject : int
        Model subject 1-5 (Table 6.1).
    step : int
        Time step, 0 .. ``muscle_forces.n_steps`` − 1.
    config : trunkdyn.config.Config
        Study configuration (default: the defaults = ``params.yaml``); its
        ``muscle_forces.n_steps`` must be the stored result's number of steps.
    stored : xarray.Dataset or path-like, optional
        The subject's stored cycle, whose step ``step − 1`` starts the step. The
        per-step NLP is not convex: solved alone from a cold start, a step can reach a
        different (often lower-power) optimum than the warm-started sequence.
    angles : path-like, optional
        Angle file (default: the subject's SYNTHETIC cycle).
    **overrides
        Any of :data:`STEP_OVERRIDES` (disc stiffnesses, the Hill gains q and c, the cost
        coefficients of eq. 5.18), in the units of ``params.yaml``; checked like it.

    Returns
    -------
    StepView
        Activations per muscle group, S1 compression and shear, Ipopt's status. A step
        Ipopt cannot solve is returned with ``solved=False``, its reason in ``status`` and
        NaN loads (so a slider can move on).
    """
    from ..optimize import schemes as sc
    from ..optimize.assembly import cycle_kinematics, problem_for, setup_for

    config = _with_overrides(config, overrides).resolved()
    kin = cycle_kinematics(subject, config.muscle_forces.n_steps, angles)
    n = kin.sizes["time"]
    if isinstance(step, bool) or int(step) != step or not 0 <= step < n:
        raise InputError(f"step must be a whole number in 0..{n - 1}, got {step!r}")
    step = int(step)
    stored = _load_stored(stored)
    if stored is not None:
        if int(stored.attrs.get("subject", subject)) != subject:
            raise InputError(f"the stored result is of subject {stored.attrs['subject']}, "
                             f"not {subject}")
        if stored.sizes["time"] != n or not np.allclose(stored["time"].values,
                                                        kin["time"].values):
            raise InputError(f"the stored result has {stored.sizes['time']} steps; "
                             f"muscle_forces.n_steps gives {n} (use the params it was "
                             "solved with)")
    used = step_parameters(config)
    setup = setup_for(subject, config.model, kin)
    problem = problem_for(setup, kin, config.muscle_forces)
    t_s = float(kin["time"].values[step])
    nan = float("nan")
    failed = StepView(subject, step, t_s, "", False, {}, nan, nan, nan, nan, used)
    if stored is not None and step > 0:
        ok, status, sol, part = _solve_after(problem, kin, step, stored)
        if not ok:
            return failed._replace(status=f"Ipopt says {status}")
        row = 0
    else:
        part = kin.isel(time=[0]) if stored is not None else kin
        row = 0 if stored is not None else step
        try:
            sol = sc.solve_per_step(problem, part)
        except SolverError as exc:
            return failed._replace(status=str(exc))
    ds = sc.to_dataset(problem, sol, part, synthetic=bool(kin.attrs.get("synthetic", 0)))
    last = ds.isel(time=row)
    groups = {str(g): float(last["group_activation"].sel(group=g))
              for g in ds["group"].values}
    return StepView(subject, step, t_s, str(sol.status[row]), True, groups,
                    float(last["s1_compression_N"]), float(last["s1_shear_N"]),
                    metabolic_power(last["activation"].values, setup.mass_kg,
                                    config.muscle_forces.cost),
                    float(np.abs(last["eom_residual"].values).max()), used)


def stored_step(stored, step: int, cost: CostParameters) -> StepView:
    """Step ``step`` of a stored ``trunkdyn muscle-forces`` result as a :class:`StepView`
    (no solve); its power with ``cost`` (``config.muscle_forces.cost``, the coefficients
    the result was solved with)."""
    ds = _load_stored(stored)
    n = ds.sizes["time"]
    if isinstance(step, bool) or int(step) != step or not 0 <= step < n:
        raise InputError(f"step must be a whole number in 0..{n - 1}, got {step!r}")
    s = ds.isel(time=int(step))
    groups = {str(g): float(s["group_activation"].sel(group=g)) for g in ds["group"].values}
    return StepView(int(ds.attrs["subject"]), int(step), float(s["time"]),
                    f"stored ({ds.attrs.get('scheme', '')} scheme)", True, groups,
                    float(s["s1_compression_N"]), float(s["s1_shear_N"]),
                    metabolic_power(s["activation"].values, ds["muscle_mass_kg"].values, cost),
                    float(np.abs(s["eom_residual"].values).max()), {})


def plot_step(axes, view: StepView, *, reference: StepView | None = None,
              reference_label: str = "reference") -> None:
    """Bar charts of a :class:`StepView`: activation per group, and S1 loads.

    ``axes`` is a pair of matplotlib axes; ``reference`` (e.g. the stored step) is drawn
    as grey bars beside the view's, labelled ``reference_label``.
    """
    ax_a, ax_l = axes
    groups = list((reference or view).group_activation) or list(view.group_activation)
    xs = np.arange(len(groups))
    w = 0.4 if reference is not None else 0.8
    if reference is not None and reference.solved:
        ax_a.bar(xs - w / 2, [100 * reference.group_activation[g] for g in groups], w,
                 color="0.7", label=reference_label)
    if view.solved:
        ax_a.bar(xs + (w / 2 if reference is not None else 0),
                 [100 * view.group_activation.get(g, np.nan) for g in groups], w,
                 color="C0", label="this setting")
    ax_a.set_xticks(xs, groups, rotation=45)
    ax_a.set_ylim(0, 105 if ax_a.get_ylim()[1] > 50 else max(5.0, 1.1 * ax_a.get_ylim()[1]))
    ax_a.set(ylabel="activation (%)",
             title=f"subject {view.subject}, step {view.step} (t = {view.time_s:.3f} s): "
                   f"{view.status if view.solved else 'not solved'}")
    ax_a.legend(fontsize=8)
    names = ["compression", "shear"]
    vals = [view.s1_compression_N, view.s1_shear_N]
    xl = np.arange(2)
    if reference is not None and reference.solved:
        ax_l.bar(xl - w / 2, [reference.s1_compression_N, reference.s1_shear_N], w,
                 color="0.7", label=reference_label)
    ax_l.bar(xl + (w / 2 if reference is not None else 0), vals, w, color="C1",
             label="this setting")
    ax_l.set_xticks(xl, names)
    ax_l.set(ylabel="load at S1 (N)", title="S1 loads")
    ax_l.legend(fontsize=8)


#: What an executed notebook (papermill, HTML) shows in place of the widgets.
WIDGETS_NOTE = ("[interactive controls: run this notebook in JupyterLab to use them; the "
                "figure above is the static rendering at the default values]")


#: Environment variable that turns the notebooks' widgets off ("0"); the batch execution
#: of the notebooks (:func:`trunkdyn.notebooks.execute.run_notebook`) sets it for its kernel.
ENV_WIDGETS = "TRUNKDYN_WIDGETS"


def widgets_enabled(environ=None) -> bool:
    """Whether the notebooks should build their ipywidgets controls.

    True unless ``TRUNKDYN_WIDGETS`` is ``0`` in ``environ`` (default ``os.environ``), as it
    is in the kernel of a batch execution (papermill, ``trunkdyn notebook``, ``dvc
    repro``): no frontend shows widgets there, so the notebooks draw their static
    rendering and print :data:`WIDGETS_NOTE` instead of opening widget comms.
    """
    import os

    env = os.environ if environ is None else environ
    return env.get(ENV_WIDGETS, "1").strip() != "0"


def show_widgets(widget, note: str = WIDGETS_NOTE) -> None:
    """Display an ipywidgets widget with ``note`` as its plain-text form (shown where no
    widget frontend runs, e.g. in the executed notebook and its HTML)."""
    from IPython.display import display

    data = dict(widget._repr_mimebundle_())
    data["text/plain"] = note
    display(data, raw=True)


def _controls_box(controls: dict, callback):
    """A column of ``controls`` above the output of ``callback(**values)``, redrawn when a
    control is released (``continuous_update`` off: one solve per change, not per pixel)."""
    import ipywidgets as widgets

    for w in controls.values():
        w.continuous_update = False
        w.style.description_width = "initial"
    return widgets.VBox([*controls.values(), widgets.interactive_output(callback, controls)])


def divergence_controls(trial_files, default_file, settings: dict, callback):
    """Notebook 03's controls: trial, n, Td, fit window and Theiler window.

    Parameters
    ----------
    trial_files : list of path
        Per-trial results to choose from.
    default_file : path
        The trial shown first.
    settings : dict
        Starting values and the fit window's range: ``dim``, ``delay`` (samples), ``fit``
        ((start, end), s), ``theiler`` (samples) and ``horizon`` (s), as returned by
        :func:`trial_series`.
    callback : callable
        ``callback(path, dim, delay_samples, fit_s, theiler_samples)`` (the keyword
        arguments of :func:`trunkdyn.stability.max_lyapunov`), called with the controls'
        values.

    Returns
    -------
    (dict, ipywidgets.VBox)
        The controls by the callback's argument names, and the box to display.
    """
    import ipywidgets as widgets

    controls = {
        "path": widgets.Dropdown(options=[(f"{f.parent.name} {f.stem}", f) for f in trial_files],
                                 value=default_file, description="trial"),
        "dim": widgets.IntSlider(value=settings["dim"], min=2, max=10, description="n"),
        "delay_samples": widgets.IntSlider(value=settings["delay"], min=1, max=120,
                                           description="Td (samples)"),
        "fit_s": widgets.FloatRangeSlider(value=tuple(settings["fit"]), min=0.0,
                                          max=settings["horizon"], step=0.05,
                                          description="fit (s)"),
        "theiler_samples": widgets.IntSlider(value=settings["theiler"], min=0, max=600,
                                             description="Theiler"),
    }
    return controls, _controls_box(controls, callback)


def step_controls(n_steps: int, step: int, config: Config, callback):
    """Notebook 06's controls: time step, disc stiffnesses, muscle gains, cost coefficients.

    The parameters' sliders are :func:`parameter_sliders`.

    Parameters
    ----------
    n_steps : int
        Steps of the stored cycle; ``step`` is the first one shown.
    config : trunkdyn.config.Config
        The study configuration (:func:`trunkdyn.config.load_config`).
    callback : callable
        ``callback(step, **overrides)``, called with the controls' values.

    Returns
    -------
    (dict, ipywidgets.VBox)
    """
    import ipywidgets as widgets

    if not 0 <= step < n_steps:
        raise InputError(f"time step {step} is outside the cycle's 0-{n_steps - 1}")
    controls = {"step": widgets.IntSlider(value=step, min=0, max=n_steps - 1,
                                          description="time step"),
                **parameter_sliders(config)}
    return controls, _controls_box(controls, callback)


def parameter_sliders(config: Config) -> dict:
    """A slider for each of :data:`STEP_OVERRIDES`, starting at its value in ``config``;
    the stiffnesses move on a log scale within a factor of 4 either way."""
    import ipywidgets as widgets

    value = step_parameters(config)

    def log_slider(name, label):
        v = value[name]
        return widgets.FloatLogSlider(value=v, base=10, min=np.log10(v / 4),
                                      max=np.log10(v * 4), description=label)

    return {
        "k_axial_N_m": log_slider("k_axial_N_m", "k axial (N/m)"),
        "k_shear_N_m": log_slider("k_shear_N_m", "k shear (N/m)"),
        "k_rot_N_m_rad": log_slider("k_rot_N_m_rad", "k rot (N·m/rad)"),
        "stiffness_gain": widgets.FloatSlider(value=value["stiffness_gain"], min=0.0, max=30.0,
                                              description="q (eq. 5.10)"),
        "damping_gain_s": widgets.FloatSlider(value=value["damping_gain_s"], min=0.0, max=2.0,
                                              step=0.05, description="c (s, eq. 5.10)"),
        "sin_coefficient_W_kg": widgets.FloatSlider(value=value["sin_coefficient_W_kg"],
                                                    min=0.0, max=80.0,
                                                    description="cost sin (W/kg)"),
        "cos_coefficient_W_kg": widgets.FloatSlider(value=value["cos_coefficient_W_kg"],
                                                    min=0.0, max=120.0,
                                                    description="cost cos (W/kg)"),
    }
