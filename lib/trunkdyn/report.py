"""The study map (Chapter 1) and the published-vs-reproduced comparisons (Chapter 7).

Everything here reads what the pipeline wrote — ``dvc.yaml``, ``params.yaml``, the
``results/`` files of its stages and the tables transcribed under ``data/published/`` — and
returns :class:`pandas.DataFrame` tables or matplotlib figures for notebooks 01 and 07. No
number of the study is typed in here: the only declarations are which chapter each stage
belongs to (:data:`STAGE_CHAPTERS`), the short reasons a reproduced value differs
(:data:`REASONS`), the list of the dissertation's figures and tables and where the
compendium reproduces them (:data:`PUBLISHED_ITEMS`), and the dissertation's conclusions
(:data:`CONCLUSIONS`), whose verdicts are computed from the files.

Paths are parameters; their defaults are relative to the repository root (the working
directory of the notebooks and of ``dvc repro``). A missing pipeline output raises
:class:`~trunkdyn.errors.InputError` naming the file and the DVC stage that makes it.

Every table built from the SYNTHETIC cohort or from SYNTHETIC kinematics says so in a
column (``data``) or in its reason.
"""

from __future__ import annotations

import fnmatch
import itertools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from .errors import InputError
from .stats import ALPHA, matches_printed

__all__ = ["CHAPTER_TITLES", "STAGE_CHAPTERS", "SYNTHETIC_STAGES", "REASONS", "PUBLISHED_ITEMS", "CONCLUSIONS",
           "Stage", "read_stages", "stage_edges", "study_map", "chapter_overview", "plot_study_map",
           "table_3_2_comparison", "chapter3_text_comparison", "synthetic_anova_comparison",
           "rest_length_comparison", "tables_6_comparison", "published_items", "conclusions",
           "plot_published_vs_reproduced", "plot_fatigue_means"]

# --------------------------------------------------------------------------- declarations

#: Chapter titles of the dissertation (its table of contents).
CHAPTER_TITLES = {
    1: "Significance",
    2: "Muscle fatigue and spinal stability",
    3: "Fatigue influences the dynamic stability of the torso",
    4: "Biomechanical modeling",
    5: "Methods of the simulation study",
    6: "Dynamic muscle forces during flexion and extension",
    7: "Conclusions and future work",
}

#: The chapter each DVC stage (or stage family of a ``foreach``/``matrix``) belongs to. A
#: stage missing here is shown without a chapter (and fails tests/test_report.py).
STAGE_CHAPTERS = {
    "synth": 3,             # the SYNTHETIC cohort in Chapter 3's design
    "trials": 3,            # λmax per trial (Ch. 3 "Analysis")
    "aggregate": 3,
    "stats_synthetic": 3,   # Table 3.2's ANOVA of the SYNTHETIC cohort
    "stats_published": 3,   # Table 3.2 from Appendix C
    "sensitivity": 3,       # λmax vs. n, Td and fit window (Ch. 3 Discussion, future work)
    "model_cycles": 6,      # SYNTHETIC cycles matched to Tables 6.2-6.3
    "rest_lengths": 5,      # disc rest lengths (Ch. 5, Appendix C)
    "muscle_forces": 6,
    "tables_6": 6,          # Tables 6.4-6.5
    "notebook_01": 1,
    "notebook_02": 2,
    "notebook_03": 3,
    "notebook_04": 4,
    "notebook_05": 5,
    "notebook_06": 6,
    "notebook_07": 7,
    "book": 1,              # the HTML book of every chapter: the compendium's front matter
    "verify": 1,            # the key figures beside the committed reference
}

#: The stages that write SYNTHETIC data (their dependants are marked in the study map).
SYNTHETIC_STAGES = ("synth", "model_cycles")

#: Why a reproduced value differs from (or equals) the published one: short and factual.
REASONS = {
    "same": "same data, same method",
    "not_published": "per-trial values not published: cannot be recomputed",
    "synthetic_cohort": "SYNTHETIC cohort (the recordings are not public)",
    "fatigue_only": "SYNTHETIC generator has a fatigue effect only",
    "generator_dimension": "SYNTHETIC dimension is the generator's, not the trunk's",
    "synthetic_kinematics": "SYNTHETIC kinematics (measured cycles not public)",
    "muscle_set": "different muscle set (MyoTorso, no LD)",
    "absent_group": "group absent from the MyoTorso geometry",
    "not_in_table": "group not reported in Table 6.4",
    "exact_eom": "equations of motion exact (dissertation: penalty term)",
    "posture": "Appendix C's standing posture and solver not reported",
    "photograph": "photograph or schematic: no data to reproduce",
    "demographics": "description of the participants: nothing to compute",
    "generated_series": "same system, series generated here",
    "matched_input": "input: SYNTHETIC cycles matched to the printed extremes",
}

#: The dissertation's figures and tables, where the compendium shows each (notebook and
#: the caption it uses there), on which data, and the reason(s) it differs.
PUBLISHED_ITEMS = (
    {"item": "Figure 2.1", "title": "Lorenz attractor", "notebook": "02_stability_background",
     "shown_as": "Figure 2.1", "data": "Lorenz system integrated by scipy (DOP853)",
     "reasons": ("generated_series",)},
    {"item": "Figure 2.2", "title": "AMI vs. time lag", "notebook": "02_stability_background",
     "shown_as": "Figure 2.2", "data": "x(t) of the Lorenz system",
     "reasons": ("generated_series",)},
    {"item": "Figure 2.3", "title": "false nearest neighbours vs. dimension",
     "notebook": "02_stability_background", "shown_as": "Figure 2.3",
     "data": "x(t) of the Lorenz system", "reasons": ("generated_series",)},
    {"item": "Figure 2.4", "title": "reconstructed Lorenz dynamics",
     "notebook": "02_stability_background", "shown_as": "Figure 2.4",
     "data": "x(t) of the Lorenz system", "reasons": ("generated_series",)},
    {"item": "Figure 2.5", "title": "mean log divergence vs. time",
     "notebook": "02_stability_background", "shown_as": "Figure 2.5",
     "data": "x(t) of the Lorenz system", "reasons": ("generated_series",)},
    {"item": "Table 3.1", "title": "subject demographics", "notebook": None, "shown_as": None,
     "data": None, "reasons": ("demographics",)},
    {"item": "Figure 3.1", "title": "stability assessment protocol", "notebook": None,
     "shown_as": None, "data": None, "reasons": ("photograph",)},
    {"item": "Figure 3.2", "title": "fatigue protocol", "notebook": None, "shown_as": None,
     "data": None, "reasons": ("photograph",)},
    {"item": "Figure 3.3", "title": "reconstructed trunk dynamics (3 delay coordinates)",
     "notebook": "03_fatigue_stability", "shown_as": "Figure 3.3",
     "data": "one SYNTHETIC trial (data/synthetic)", "reasons": ("synthetic_cohort",)},
    {"item": "Table 3.2", "title": "ANOVA of n and λmax", "notebook": "03_fatigue_stability",
     "shown_as": "Table 3.2", "data": "Appendix C (λmax of 160 trials); SYNTHETIC cohort",
     "reasons": ("same", "not_published")},
    {"item": "Figure 3.4", "title": "embedding dimension before/after fatigue",
     "notebook": "03_fatigue_stability", "shown_as": "Figure 3.4",
     "data": "printed means (Ch. 3 text) beside the SYNTHETIC cohort",
     "reasons": ("not_published", "generator_dimension")},
    {"item": "Figure 3.5", "title": "λmax before/after fatigue",
     "notebook": "03_fatigue_stability", "shown_as": "Figure 3.5",
     "data": "Appendix C (160 trials) beside the SYNTHETIC cohort",
     "reasons": ("same", "synthetic_cohort")},
    {"item": "Figure 5.1", "title": "sagittal rigid-body model, upright",
     "notebook": "04_biomechanical_modeling", "shown_as": "Figure 5.1",
     "data": "Table 6.1 and MyoTorso muscle paths", "reasons": ("muscle_set",)},
    {"item": "Figures 5.2-5.7", "title": "schematics of kinematics, discs, muscles, inertia",
     "notebook": None, "shown_as": None, "data": None, "reasons": ("photograph",)},
    {"item": "Table 6.1", "title": "physical properties of subjects",
     "notebook": "05_model_construction", "shown_as": "Table 6.1",
     "data": "data/published/table_6_1.csv (input)", "reasons": ("same",)},
    {"item": "Figure 6.1", "title": "sagittal rigid-body model, upright",
     "notebook": "04_biomechanical_modeling", "shown_as": "Figure 5.1",
     "data": "Table 6.1 and MyoTorso muscle paths", "reasons": ("muscle_set",)},
    {"item": "Tables 6.2-6.3", "title": "extreme angles and angular velocities",
     "notebook": "05_model_construction", "shown_as": "Tables 6.2 and 6.3",
     "data": "SYNTHETIC cycles (data/synthetic_cycles)", "reasons": ("matched_input",)},
    {"item": "Figures 6.2-6.11", "title": "angles, velocities and activations per subject",
     "notebook": "06_muscle_forces", "shown_as": "Figures 6.2–6.11",
     "data": "results/muscles (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set", "exact_eom")},
    {"item": "Figure 6.12", "title": "compression at S1 vs. time",
     "notebook": "06_muscle_forces", "shown_as": "Figures 6.12–6.13",
     "data": "results/muscles (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set")},
    {"item": "Figure 6.13", "title": "shear at S1 vs. time",
     "notebook": "06_muscle_forces", "shown_as": "Figures 6.12–6.13",
     "data": "results/muscles (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set")},
    {"item": "Tables 6.4-6.5", "title": "maximum activations; maximum S1 loads",
     "notebook": "06_muscle_forces", "shown_as": "Tables 6.4 and 6.5",
     "data": "results/model/tables_6.csv (SYNTHETIC kinematics)",
     "reasons": ("synthetic_kinematics", "muscle_set", "exact_eom")},
    {"item": "Appendix C rest lengths", "title": "disc rest lengths, standing S1 loads",
     "notebook": "05_model_construction", "shown_as": "Appendix C",
     "data": "results/rest_lengths", "reasons": ("posture",)},
)

#: The dissertation's conclusions (Chapter 7 and the Abstract), each with the rule that
#: judges it from the compendium's files (see :func:`conclusions`).
CONCLUSIONS = (
    {"key": "fatigue", "source": "Ch. 7; Abstract",
     "conclusion": "Muscle fatigue significantly decreased the dynamic stability of torso "
                   "movement (λmax increased with fatigue)."},
    {"key": "fatigue_task", "source": "Ch. 7 (Ch. 3); Abstract",
     "conclusion": "Fatigue-by-task asymmetry interactions did not influence spinal "
                   "stability."},
    {"key": "asymmetry", "source": "Ch. 7",
     "conclusion": "Asymmetric movements were more stable than symmetric movements when the "
                   "pelvis was restrained."},
    {"key": "dimension", "source": "Ch. 3",
     "conclusion": "The embedding dimension decreased with fatigue (reduced dynamic "
                   "complexity)."},
    {"key": "method", "source": "Ch. 7",
     "conclusion": "Kinematics-driven optimisation of a 6-body lumped-parameter model "
                   "estimates time-dependent muscle forces over one flexion-extension "
                   "movement."},
    {"key": "literature", "source": "Ch. 7",
     "conclusion": "The estimated time-dependent activation patterns agree with the published "
                   "literature."},
    {"key": "psoas", "source": "Ch. 7; Abstract",
     "conclusion": "The psoas muscles play an important role during trunk flexion-extension "
                   "with the pelvis restrained."},
    {"key": "loads", "source": "Abstract; Ch. 6",
     "conclusion": "Compression at S1 peaks at the onset of flexion, shear at large flexion "
                   "angles."},
)

#: Largest equation-of-motion residual (N or N·m) counted as "satisfied" (trunkdyn choice:
#: Ipopt's default constraint tolerance is 1e-8; 1e-6 leaves room for the recomputation).
EOM_TOLERANCE = 1e-6
#: "Onset of flexion": the first quarter of the cycle (trunkdyn choice; the cycle starts
#: upright and reaches full flexion at mid-cycle, Ch. 6).
ONSET_FRACTION = 0.25
#: "Large flexion angle": at least 80 % of the cycle's maximum trunk angle (trunkdyn choice).
LARGE_FLEXION_FRACTION = 0.8
#: A reproduced mean "differs" outside the published mean ± this many between-subject SDs
#: (trunkdyn choice).
SD_RANGE = 2.0

# Defaults (relative to the repository root) and the DVC stage that makes each output.
_PUBLISHED_JSON = "results/stats/published.json"
_SYNTHETIC_JSON = "results/stats/synthetic.json"
_REST_DIR = "results/rest_lengths"
_TABLES_CSV = "results/model/tables_6.csv"
_MUSCLES_DIR = "results/muscles"
_TABLE_3_2 = "data/published/table_3_2.csv"
_MEANS = "data/published/chapter3_means.csv"
_POSTHOC = "data/published/chapter3_posthoc.csv"
_REST_CSV = "data/published/appendix_c_rest_lengths.csv"
_LOADS_CSV = "data/published/appendix_c_standing_loads.csv"

#: The DVC stage that writes each default output (tests/test_report.py checks dvc.yaml).
OUTPUT_STAGES = {
    _PUBLISHED_JSON: "stats_published",
    _SYNTHETIC_JSON: "stats_synthetic",
    _REST_DIR: "rest_lengths",
    _TABLES_CSV: "tables_6",
    _MUSCLES_DIR: "muscle_forces",
}

_FACTOR_NAMES = {"fatigue": "fatigue", "task": "asymmetry", "pelvis": "lower-limb constraint"}


# --------------------------------------------------------------------------- file access

def _missing(path, stage: str | None) -> InputError:
    if stage is None:
        return InputError("no such file (a table transcribed from the dissertation, kept in "
                          "git under data/published)", source=str(path))
    return InputError(f"missing; it is made by the DVC stage '{stage}' (run `dvc repro "
                      f"{stage}`)", source=str(path))


def _require(path, stage: str | None) -> Path:
    p = Path(path)
    if not p.exists():
        raise _missing(p, stage)
    return p


def _read_json(path, stage: str | None) -> dict:
    p = _require(path, stage)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(f"is not valid JSON ({exc.msg}); rerun `dvc repro {stage}`",
                         source=str(p), where=f"line {exc.lineno}") from None


def _read_csv(path, stage: str | None, **kw) -> pd.DataFrame:
    p = _require(path, stage)
    try:
        return pd.read_csv(p, comment="#", **kw)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"is not a readable CSV table ({exc})", source=str(p)) from None


def _columns(df: pd.DataFrame, needed, path) -> None:
    missing = [c for c in needed if c not in df.columns]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}", source=str(path))


def _reason(keys) -> str:
    return "; ".join(REASONS[k] for k in keys)


def _subjects(subjects, params_yaml) -> list[int]:
    if subjects is not None:
        return [int(k) for k in subjects]
    from .config import load_config

    return list(load_config(params_yaml).model.subjects)


# --------------------------------------------------------------------------- the study map

@dataclass(frozen=True)
class Stage:
    """One DVC stage, or one family of a ``foreach``/``matrix`` stage.

    Paths and the command keep the family's placeholders as ``{name}`` (``${item.subject}``
    → ``{subject}``, ``${item}`` → ``{item}``).
    """

    name: str
    count: int
    cmd: str
    deps: tuple[str, ...]
    outs: tuple[str, ...]
    params: tuple[str, ...]

    @property
    def notebook(self) -> str | None:
        """The notebook a ``trunkdyn notebook`` stage runs (its stem), else None."""
        words = self.cmd.split()
        if len(words) > 2 and words[:2] == ["trunkdyn", "notebook"]:
            return Path(words[2]).stem
        return None

    @property
    def data_deps(self) -> tuple[str, ...]:
        """The deps that are data (under ``data/`` or ``results/``)."""
        return tuple(d for d in self.deps if d.split("/", 1)[0] in ("data", "results"))


_VAR = re.compile(r"\$\{\s*([^}]+?)\s*\}")


def _lookup(name: str, variables: dict, source: str):
    value = variables
    for key in name.split("."):
        if not isinstance(value, dict) or key not in value:
            raise InputError(f"cannot resolve ${{{name}}} (not in params.yaml or vars)",
                             source=source)
        value = value[key]
    return value


def _resolve(value, variables: dict, source: str):
    """A ``foreach``/``matrix`` value: a literal list/dict or a whole ``${...}`` reference."""
    if isinstance(value, str):
        m = _VAR.fullmatch(value.strip())
        if not m:
            raise InputError(f"cannot expand {value!r}", source=source)
        return _lookup(m.group(1), variables, source)
    return value


def _template(text: str) -> str:
    return _VAR.sub(lambda m: "{" + m.group(1).removeprefix("item.") + "}", text)


def _paths(entries) -> tuple[str, ...]:
    out = []
    for e in entries or ():
        out.append(_template(next(iter(e)) if isinstance(e, dict) else str(e)))
    return tuple(out)


def _params_keys(entries) -> tuple[str, ...]:
    out = []
    for e in entries or ():
        if isinstance(e, dict):                       # {file: [keys]}
            for keys in e.values():
                out += [str(k) for k in (keys or [])]
        else:
            out.append(str(e))
    return tuple(out)


def read_stages(dvc_yaml="dvc.yaml", params_yaml="params.yaml") -> list[Stage]:
    """The stages of ``dvc_yaml``, one per stage family, in file order.

    ``foreach`` and ``matrix`` values given as ``${...}`` are resolved in ``params_yaml``
    (DVC's default variables) and the file's own ``vars`` mappings, to count the stages of
    each family.
    """
    src, path = str(dvc_yaml), Path(dvc_yaml)
    if not path.is_file():
        raise InputError("no such pipeline file", source=src)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise InputError(f"is not valid YAML ({exc})", source=src) from None
    stages = doc.get("stages")
    if not isinstance(stages, dict):
        raise InputError("has no 'stages' mapping", source=src)
    variables = {}
    if Path(params_yaml).exists():
        variables.update(yaml.safe_load(Path(params_yaml).read_text(encoding="utf-8")) or {})
    for v in doc.get("vars", []) or []:
        if isinstance(v, dict):
            variables.update(v)
    out = []
    for name, spec in stages.items():
        where = f"{src}, stage {name}"
        if "foreach" in spec:
            items = _resolve(spec["foreach"], variables, where)
            count, body = len(items), spec.get("do", {})
        elif "matrix" in spec:
            axes = [_resolve(v, variables, where) for v in spec["matrix"].values()]
            count, body = math.prod(len(a) for a in axes), spec
        else:
            count, body = 1, spec
        cmd = body.get("cmd", "")
        cmd = " ".join(cmd) if isinstance(cmd, list) else str(cmd)
        out.append(Stage(name=name, count=count, cmd=" ".join(_template(cmd).split()),
                         deps=_paths(body.get("deps")), outs=_paths(body.get("outs")),
                         params=_params_keys(body.get("params"))))
    return out


def _pattern(part: str) -> str:
    return re.sub(r"\{[^}]*\}", "*", part)


def _related(a: str, b: str) -> bool:
    """Whether one path lies inside (or is) the other; ``{placeholders}`` match anything."""
    pa, pb = a.strip("/").split("/"), b.strip("/").split("/")
    for x, y in zip(pa, pb):
        if not (fnmatch.fnmatchcase(x, _pattern(y)) or fnmatch.fnmatchcase(y, _pattern(x))):
            return False
    return True


def stage_edges(stages) -> list[tuple[str, str]]:
    """Edges (producer, consumer) between stage families: an out of one is a dep of the other."""
    edges = []
    for a, b in itertools.product(stages, repeat=2):
        if a.name != b.name and any(_related(o, d) for o in a.outs for d in b.deps):
            edges.append((a.name, b.name))
    return edges


def _shown_in(stages, edges) -> dict[str, tuple[str, ...]]:
    """The nearest notebook stages downstream of each stage (a notebook stage: itself)."""
    by_name = {s.name: s for s in stages}
    after = {s.name: [] for s in stages}
    for a, b in edges:
        after[a].append(b)
    shown = {}
    for s in stages:
        if s.notebook:
            shown[s.name] = (s.notebook,)
            continue
        frontier, seen, found = [s.name], {s.name}, []
        while frontier and not found:
            nxt = []
            for n in frontier:
                for m in after[n]:
                    if m not in seen:
                        seen.add(m)
                        (found if by_name[m].notebook else nxt).append(m)
            frontier = nxt
        shown[s.name] = tuple(sorted(by_name[m].notebook for m in found))
    return shown


def _downstream_of(sources, stages, edges) -> set[str]:
    """The stages in ``sources`` and every stage that depends on them, directly or not."""
    reached = {s.name for s in stages if s.name in sources}
    changed = True
    while changed:
        changed = False
        for a, b in edges:
            if a in reached and b not in reached:
                reached.add(b)
                changed = True
    return reached


def study_map(dvc_yaml="dvc.yaml", params_yaml="params.yaml",
              chapters=STAGE_CHAPTERS) -> pd.DataFrame:
    """The study map: for each stage family of ``dvc_yaml``, its chapter and what it does.

    Parameters
    ----------
    dvc_yaml, params_yaml : path-like
        The pipeline and the parameters its ``foreach``/``matrix`` values come from.
    chapters : mapping
        Stage name → chapter (default :data:`STAGE_CHAPTERS`).

    Returns
    -------
    pandas.DataFrame
        One row per stage family, ordered by chapter (stages without a chapter last) and
        then as in ``dvc_yaml``: ``chapter`` (Int64, <NA> if unassigned), ``stage``,
        ``stages`` (how many DVC stages the family expands to), ``command``, ``reads``
        (deps under ``data/`` or ``results/``), ``produces`` (outs), ``shown in`` (the
        nearest notebooks downstream; a notebook stage shows itself), ``SYNTHETIC``
        ("yes" when the stage writes SYNTHETIC data or depends on a stage that does,
        :data:`SYNTHETIC_STAGES`).
    """
    stages = read_stages(dvc_yaml, params_yaml)
    edges = stage_edges(stages)
    shown = _shown_in(stages, edges)
    synthetic = _downstream_of(SYNTHETIC_STAGES, stages, edges)
    rows = []
    for order, s in enumerate(stages):
        rows.append({"chapter": chapters.get(s.name), "stage": s.name, "stages": s.count,
                     "command": s.cmd, "reads": ", ".join(s.data_deps) or "—",
                     "produces": ", ".join(s.outs) or "—",
                     "shown in": ", ".join(shown[s.name]) or "—",
                     "SYNTHETIC": "yes" if s.name in synthetic else "", "_order": order})
    df = pd.DataFrame(rows)
    df["chapter"] = df["chapter"].astype("Int64")
    df = df.sort_values(["chapter", "_order"], na_position="last", kind="stable")
    return df.drop(columns="_order").reset_index(drop=True)


def chapter_overview(smap: pd.DataFrame) -> pd.DataFrame:
    """Per chapter of a :func:`study_map`: its title, its stages and the notebooks showing them."""
    rows = []
    for ch, g in smap.dropna(subset=["chapter"]).groupby("chapter", sort=True):
        notebooks = sorted({n for cell in g["shown in"] for n in cell.split(", ") if n != "—"})
        rows.append({"chapter": int(ch), "title": CHAPTER_TITLES.get(int(ch), ""),
                     "stages": ", ".join(g["stage"]), "notebooks": ", ".join(notebooks)})
    return pd.DataFrame(rows).set_index("chapter")


def _layers(stages, edges) -> dict[str, int]:
    """Column of each stage: the longest path from an input, except that the notebooks
    share one column after every stage they may read (stages reading the notebooks'
    outputs, such as a book, follow them)."""
    before = {s.name: [a for a, b in edges if b == s.name] for s in stages}
    notebooks = {s.name for s in stages if s.notebook}

    def longest(fixed: dict) -> dict:
        depth = dict(fixed)

        def d(n, trail=()):
            if n in depth:
                return depth[n]
            if n in trail:
                raise InputError(f"the pipeline has a cycle through stage {n!r}")
            depth[n] = 1 + max((d(m, trail + (n,)) for m in before[n]), default=-1)
            return depth[n]

        for s in stages:
            d(s.name)
        return depth

    after_notebooks = _downstream_of(notebooks, stages, edges) - notebooks
    plain = longest({})
    column = 1 + max((plain[s.name] for s in stages
                      if s.name not in notebooks | after_notebooks), default=-1)
    return longest({n: column for n in notebooks})


def plot_study_map(dvc_yaml="dvc.yaml", params_yaml="params.yaml", chapters=STAGE_CHAPTERS):
    """The pipeline graph (like ``dvc dag``) drawn with matplotlib, coloured by chapter.

    Boxes are stage families (``×N``: stages in the family); arrows run from a stage to the
    stages that read its outputs. Columns: longest path from the inputs; the notebooks
    form the last column.
    """
    import matplotlib.pyplot as plt

    stages = read_stages(dvc_yaml, params_yaml)
    edges = stage_edges(stages)
    col = _layers(stages, edges)
    ncol = max(col.values()) + 1
    columns = {c: [s for s in stages if col[s.name] == c] for c in range(ncol)}
    for c in columns:
        columns[c].sort(key=lambda s: (chapters.get(s.name) or 99, s.name))
    height = max(len(v) for v in columns.values())
    pos = {}                                   # every column centred vertically
    for c, members in columns.items():
        for i, s in enumerate(members):
            pos[s.name] = (c * 2.6, (len(members) - 1) / 2 - i)
    cmap = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(2.3 * ncol + 1.5, 0.62 * height + 1.6))
    for a, b in edges:
        ax.annotate("", xy=pos[b], xytext=pos[a],
                    arrowprops={"arrowstyle": "-|>", "color": "0.55", "lw": 0.8,
                                "shrinkA": 30, "shrinkB": 30,
                                "connectionstyle": "arc3,rad=0.05"})
    for s in stages:
        ch = chapters.get(s.name)
        label = s.name + (f" ×{s.count}" if s.count > 1 else "")
        ax.text(*pos[s.name], label, ha="center", va="center", fontsize=8,
                bbox={"boxstyle": "round,pad=0.35", "fc": "0.9" if ch is None else cmap(ch - 1),
                      "ec": "0.25", "alpha": 0.9})
    handles = [plt.Line2D([], [], ls="", marker="s", ms=9, color=cmap(c - 1),
                          label=f"Ch. {c}: {CHAPTER_TITLES[c]}")
               for c in sorted({chapters[s.name] for s in stages if s.name in chapters})]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=2,
              fontsize=7, frameon=False)
    ys = [p[1] for p in pos.values()]
    ax.set(xlim=(-1.4, (ncol - 1) * 2.6 + 1.4), ylim=(min(ys) - 0.7, max(ys) + 0.7))
    ax.set_title("The study as a DVC pipeline: stages, grouped by chapter (from dvc.yaml)")
    ax.axis("off")
    return fig


# --------------------------------------------------------------------------- Chapter 3

def _printed_float(text) -> float:
    return float(str(text).strip())


def table_3_2_comparison(published_json=_PUBLISHED_JSON, printed_csv=_TABLE_3_2) -> pd.DataFrame:
    """Table 3.2 as printed beside the ANOVA of Appendix C's per-trial λmax.

    Returns
    -------
    pandas.DataFrame
        One row per printed F and p: ``measure``, ``effect``, ``statistic`` (F | p),
        ``printed`` (as printed), ``published`` (float), ``reproduced`` (from
        ``published_json``; NaN for the embedding dimension, whose per-trial values are not
        published), ``difference`` (reproduced − published), ``matches printed precision``
        and ``reason``.
    """
    report = _read_json(published_json, OUTPUT_STAGES[_PUBLISHED_JSON])
    printed = _read_csv(printed_csv, None, dtype={"F": str, "p": str})
    _columns(printed, ("measure", "effect", "F", "p", "source"), printed_csv)
    rows = []
    for r in printed.itertuples(index=False):
        eff = (report.get(r.measure) or {}).get("effects", {}).get(r.effect)
        for stat in ("F", "p"):
            text = getattr(r, stat)
            pub = _printed_float(text)
            rep = float(eff[stat]) if eff else np.nan
            rows.append({"measure": r.measure, "effect": r.effect, "statistic": stat,
                         "printed": text, "published": pub, "reproduced": rep,
                         "difference": rep - pub,
                         "matches printed precision": bool(eff) and matches_printed(rep, text),
                         "source": r.source,
                         "reason": _reason(("same",) if eff else ("not_published",))})
    return pd.DataFrame(rows)


def chapter3_text_comparison(published_json=_PUBLISHED_JSON, means_csv=_MEANS,
                             posthoc_csv=_POSTHOC) -> pd.DataFrame:
    """The Chapter 3 text's fatigue means (± SD) and post-hoc p beside Appendix C's analysis.

    Only the values ``published_json`` holds are compared (the fatigue means and the
    post-hoc tests of each measure it analysed); the embedding dimension's rows have no
    reproduced value (its per-trial values are not published).
    """
    report = _read_json(published_json, OUTPUT_STAGES[_PUBLISHED_JSON])
    means = _read_csv(means_csv, None, dtype={"mean": str, "sd": str})
    _columns(means, ("measure", "fatigue", "task", "pelvis", "mean", "sd"), means_csv)
    rows = []
    for r in means.itertuples(index=False):
        only_fatigue = isinstance(r.fatigue, str) and not isinstance(r.task, str) \
            and not isinstance(r.pelvis, str)
        if not only_fatigue:
            continue
        entry = (report.get(r.measure) or {}).get("means", {}).get("fatigue", {}).get(r.fatigue)
        for stat in ("mean", "sd"):
            text = getattr(r, stat)
            rep = float(entry[stat]) if entry else np.nan
            rows.append({"measure": r.measure, "value": f"{stat} {r.fatigue} fatigue",
                         "printed": text, "published": _printed_float(text), "reproduced": rep,
                         "difference": rep - _printed_float(text),
                         "matches printed precision": bool(entry) and matches_printed(rep, text),
                         "reason": _reason(("same",) if entry else ("not_published",))})
    posthoc = _read_csv(posthoc_csv, None, dtype={"p": str})
    _columns(posthoc, ("measure", "factors", "cell_a", "cell_b", "p"), posthoc_csv)
    for r in posthoc.itertuples(index=False):
        found = [c for c in (report.get(r.measure) or {}).get("posthoc", [])
                 if c["factors"] == r.factors and {c["cell_a"], c["cell_b"]} == {r.cell_a, r.cell_b}]
        rep = float(found[0]["p"]) if found else np.nan
        rows.append({"measure": r.measure, "value": f"post-hoc p, {r.cell_a} vs. {r.cell_b}",
                     "printed": r.p, "published": _printed_float(r.p), "reproduced": rep,
                     "difference": rep - _printed_float(r.p),
                     "matches printed precision": bool(found) and matches_printed(rep, r.p),
                     "reason": _reason(("same",) if found else ("not_published",))})
    return pd.DataFrame(rows)


def _fatigue_direction(after: float, before: float) -> str:
    if not (np.isfinite(after) and np.isfinite(before)):
        return "—"
    return "after > before" if after > before else ("after < before" if after < before
                                                     else "no change")


def synthetic_anova_comparison(synthetic_json=_SYNTHETIC_JSON, printed_csv=_TABLE_3_2,
                               means_csv=_MEANS) -> pd.DataFrame:
    """Table 3.2's effects beside the ANOVA of the SYNTHETIC cohort: significance only.

    The SYNTHETIC cohort has no measured counterpart, so its F and p are not differences
    from the published ones; what is compared is whether each effect is significant at
    α = 0.05 in both, and for the fatigue effect the direction of the change of the means.

    Returns
    -------
    pandas.DataFrame
        ``data`` (``SYNTHETIC cohort``, or ``cohort`` if the report is not marked
        synthetic), ``measure``, ``effect``, ``published p``, ``published significant``,
        ``reproduced F``, ``reproduced p``, ``reproduced significant``,
        ``significance agrees``, ``published direction``, ``reproduced direction``
        (fatigue only), ``reason``.
    """
    report = _read_json(synthetic_json, OUTPUT_STAGES[_SYNTHETIC_JSON])
    synthetic = bool(report.get("synthetic", False))
    printed = _read_csv(printed_csv, None, dtype={"F": str, "p": str})
    _columns(printed, ("measure", "effect", "F", "p"), printed_csv)
    means = _read_csv(means_csv, None)
    only_fatigue = means["fatigue"].notna() & means["task"].isna() & means["pelvis"].isna()
    rows = []
    for r in printed.itertuples(index=False):
        entry = report.get(r.measure) or {}
        eff = entry.get("effects", {}).get(r.effect)
        pub_p = _printed_float(r.p)
        rep_p = float(eff["p"]) if eff else np.nan
        row = {"data": "SYNTHETIC cohort" if synthetic else "cohort", "measure": r.measure,
               "effect": r.effect, "published p": pub_p, "published significant": pub_p < ALPHA,
               "reproduced F": float(eff["F"]) if eff else np.nan, "reproduced p": rep_p,
               "reproduced significant": bool(eff) and rep_p < ALPHA,
               "significance agrees": bool(eff) and (pub_p < ALPHA) == (rep_p < ALPHA),
               "published direction": "—", "reproduced direction": "—"}
        if r.effect == "fatigue":
            pm = means[only_fatigue & (means["measure"] == r.measure)].set_index("fatigue")["mean"]
            row["published direction"] = _fatigue_direction(pm.get("after", np.nan),
                                                            pm.get("before", np.nan))
            fm = entry.get("means", {}).get("fatigue", {})
            row["reproduced direction"] = _fatigue_direction(
                fm.get("after", {}).get("mean", np.nan), fm.get("before", {}).get("mean", np.nan))
        keys = ["synthetic_cohort"] if synthetic else []
        if r.measure == "dimension":
            keys.append("generator_dimension")
        elif r.effect != "fatigue" and synthetic:
            keys.append("fatigue_only")
        if not eff:
            row["reason"] = (entry.get("note") or "no ANOVA in the report") + (
                "; " + _reason(keys) if keys else "")
        else:
            row["reason"] = _reason(keys) if keys else _reason(("same",))
        rows.append(row)
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- Chapters 5-6

def rest_length_comparison(rest_dir=_REST_DIR, rest_csv=_REST_CSV, loads_csv=_LOADS_CSV,
                           subjects=None, params_yaml="params.yaml") -> pd.DataFrame:
    """Appendix C's disc rest lengths and standing S1 loads beside ``trunkdyn rest-lengths``.

    Parameters
    ----------
    rest_dir : path-like
        Directory of the ``sub<k>.json`` reports of the ``rest_lengths`` stages.
    rest_csv, loads_csv : path-like
        Appendix C as transcribed (``disc, standing_mm, sub<k>_mm``; ``subject,
        compression_N, shear_N``).
    subjects : sequence of int, optional
        Model subjects; default ``model.subjects`` of ``params_yaml``.

    Returns
    -------
    pandas.DataFrame
        ``subject``, ``quantity``, ``unit``, ``published``, ``reproduced``,
        ``difference`` (reproduced − published), ``reason``.
    """
    subjects = _subjects(subjects, params_yaml)
    rest = _read_csv(rest_csv, None)
    loads = _read_csv(loads_csv, None)
    _columns(rest, ["disc"] + [f"sub{k}_mm" for k in subjects], rest_csv)
    _columns(loads, ("subject", "compression_N", "shear_N"), loads_csv)
    loads = loads.set_index("subject")
    rows = []
    for k in subjects:
        rep = _read_json(Path(rest_dir, f"sub{k}.json"), OUTPUT_STAGES[_REST_DIR])
        for disc, pub in zip(rest["disc"], rest[f"sub{k}_mm"]):
            val = float(rep["rest_lengths_mm"][disc])
            rows.append({"subject": k, "quantity": f"rest length {disc}", "unit": "mm",
                         "published": float(pub), "reproduced": val,
                         "difference": val - float(pub), "reason": _reason(("posture",))})
        for q, key, col, why in (("standing compression at S1", "standing_compression_N",
                                  "compression_N", "same"),
                                 ("standing shear at S1", "standing_shear_N", "shear_N",
                                  "posture")):
            pub, val = float(loads.loc[k, col]), float(rep[key])
            rows.append({"subject": k, "quantity": q, "unit": "N", "published": pub,
                         "reproduced": val, "difference": val - pub, "reason": _reason((why,))})
    return pd.DataFrame(rows)


def _number(text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return np.nan


def tables_6_comparison(tables_csv=_TABLES_CSV) -> pd.DataFrame:
    """Tables 6.4 (maximum activation, %) and 6.5 (maximum S1 loads, N) with differences.

    Reads the ``tables_6`` stage's CSV, which already holds the compendium's value beside
    the dissertation's for each subject.

    Returns
    -------
    pandas.DataFrame
        ``table``, ``subject``, ``quantity``, ``published``, ``reproduced`` (NaN for a
        group absent from the muscle geometry), ``difference``, ``data`` (``SYNTHETIC
        kinematics`` or ``measured kinematics``), ``reason``.
    """
    tab = _read_csv(tables_csv, OUTPUT_STAGES[_TABLES_CSV],
                    dtype={"table": str, "trunkdyn": str, "dissertation": str})
    _columns(tab, ("table", "subject", "quantity", "trunkdyn", "dissertation",
                   "synthetic_kinematics"), tables_csv)
    rows = []
    for r in tab.itertuples(index=False):
        pub, rep = _number(r.dissertation), _number(r.trunkdyn)
        synthetic = bool(int(r.synthetic_kinematics))
        if np.isnan(rep):
            keys = ("absent_group",)
        elif np.isnan(pub):
            keys = ("not_in_table",)
        else:
            keys = (("synthetic_kinematics",) if synthetic else ()) + ("muscle_set", "exact_eom")
        rows.append({"table": r.table, "subject": int(r.subject), "quantity": r.quantity,
                     "published": pub, "reproduced": rep, "difference": rep - pub,
                     "data": "SYNTHETIC kinematics" if synthetic else "measured kinematics",
                     "reason": _reason(keys)})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- figures, tables

def published_items(items=PUBLISHED_ITEMS, notebooks_dir="notebooks") -> pd.DataFrame:
    """The dissertation's figures and tables and where the compendium reproduces each.

    ``notebook`` is the chapter notebook that shows it (``—``: not reproduced),
    ``shown as`` the caption used there, ``data`` what it is drawn from and ``difference``
    the reasons it differs (:data:`REASONS`). ``notebooks_dir`` is only used to check the
    notebooks exist.
    """
    rows = []
    for it in items:
        nb = it["notebook"]
        if nb is not None and not Path(notebooks_dir, f"{nb}.ipynb").exists():
            raise InputError(f"{it['item']} is listed as shown in {nb}, which does not exist",
                             source=str(notebooks_dir))
        rows.append({"item": it["item"], "title": it["title"], "notebook": nb or "—",
                     "shown as": it["shown_as"] or "—", "data": it["data"] or "—",
                     "difference": _reason(it["reasons"])})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- conclusions

def _muscle_datasets(muscles_dir, subjects):
    import xarray as xr

    out = {}
    for k in subjects:
        p = _require(Path(muscles_dir, f"sub{k}.nc"), OUTPUT_STAGES[_MUSCLES_DIR])
        with xr.open_dataset(p, engine="scipy") as ds:
            out[k] = ds.load()
    return out


def _judge_synthetic(holds: bool, synthetic: bool) -> str:
    if synthetic:
        return "cannot test (SYNTHETIC)" if holds else "differs (SYNTHETIC kinematics)"
    return "supports" if holds else "differs"


def conclusions(published_json=_PUBLISHED_JSON, synthetic_json=_SYNTHETIC_JSON,
                tables_csv=_TABLES_CSV, muscles_dir=_MUSCLES_DIR, subjects=None,
                params_yaml="params.yaml") -> pd.DataFrame:
    """The dissertation's conclusions (:data:`CONCLUSIONS`) judged from the compendium's files.

    Verdicts: ``supports`` (the published per-trial data re-analysed, or the method, give
    the same conclusion), ``differs`` and ``cannot test (SYNTHETIC)`` (the claim rests on
    recordings that are not public; the compendium's SYNTHETIC result is stated as
    evidence, not as a test). On SYNTHETIC kinematics a Chapter 6 claim the compendium's
    result does not reproduce is ``differs (SYNTHETIC kinematics)``.

    Rules (constants of this module): fatigue — fatigue p < α and mean λmax after >
    before; fatigue × asymmetry — p ≥ α; asymmetry — task × pelvis p < α and post-hoc
    mean asymmetric − symmetric (pelvis constrained) < 0; method — every subject solved,
    no failed step, EOM residual ≤ :data:`EOM_TOLERANCE`; psoas — the compendium's mean
    maximum PS activation within the published mean ± :data:`SD_RANGE` SD; loads — in
    every subject compression peaks in the first :data:`ONSET_FRACTION` of the cycle and
    shear at ≥ :data:`LARGE_FLEXION_FRACTION` of the maximum trunk angle.

    Returns
    -------
    pandas.DataFrame
        ``conclusion``, ``source`` (where the dissertation states it), ``verdict``,
        ``evidence`` (numbers from the files).
    """
    pub = _read_json(published_json, OUTPUT_STAGES[_PUBLISHED_JSON])
    syn = _read_json(synthetic_json, OUTPUT_STAGES[_SYNTHETIC_JSON])
    subjects = _subjects(subjects, params_yaml)
    tab = tables_6_comparison(tables_csv)
    summaries = {k: _read_json(Path(muscles_dir, f"sub{k}.json"), OUTPUT_STAGES[_MUSCLES_DIR])
                 for k in subjects}
    data = _muscle_datasets(muscles_dir, subjects)
    syn_label = "SYNTHETIC cohort" if syn.get("synthetic") else "cohort"
    kin_synthetic = any(bool(s.get("synthetic")) for s in summaries.values())

    lam = pub.get("lambda_max", {})
    eff = lam.get("effects", {})
    fat = lam.get("means", {}).get("fatigue", {})
    sfat = syn.get("lambda_max", {}).get("means", {}).get("fatigue", {})
    seff = syn.get("lambda_max", {}).get("effects", {})
    verdicts = {}

    def _mean(d, level):
        return float(d.get(level, {}).get("mean", np.nan))

    f = eff.get("fatigue", {"F": np.nan, "p": np.nan})
    b, a = _mean(fat, "before"), _mean(fat, "after")
    sb, sa = _mean(sfat, "before"), _mean(sfat, "after")
    sp = float(seff.get("fatigue", {}).get("p", np.nan))
    verdicts["fatigue"] = (
        "supports" if f["p"] < ALPHA and a > b else "differs",
        f"Appendix C re-analysed: F(1, 9) = {f['F']:.2f}, p = {f['p']:.3f}; λmax "
        f"{b:.3f} → {a:.3f} 1/s. {syn_label}: {sb:.3f} → {sa:.3f} 1/s, p = {sp:.4f} "
        "(shows the pipeline detects a fatigue effect built into the generator).")
    ft = eff.get("fatigue:task", {"F": np.nan, "p": np.nan})
    verdicts["fatigue_task"] = (
        "supports" if ft["p"] >= ALPHA else "differs",
        f"Appendix C re-analysed: fatigue × asymmetry F(1, 9) = {ft['F']:.2f}, "
        f"p = {ft['p']:.3f}.")
    tp = eff.get("task:pelvis", {"F": np.nan, "p": np.nan})
    post = [c for c in lam.get("posthoc", []) if c["factors"] == "task:pelvis"
            and {c["cell_a"], c["cell_b"]} == {"asymmetric:constrained", "symmetric:constrained"}]
    if post:
        c = post[0]
        diff = c["diff"] if c["cell_a"] == "asymmetric:constrained" else -c["diff"]
        holds = tp["p"] < ALPHA and diff < 0
        verdicts["asymmetry"] = (
            "supports" if holds else "differs",
            f"Appendix C re-analysed: asymmetry × constraint F(1, 9) = {tp['F']:.2f}, "
            f"p = {tp['p']:.3f}; constrained pelvis, asymmetric − symmetric λmax = "
            f"{diff:+.4f} 1/s, Tukey p = {c['p']:.3f} (the dissertation printed the same "
            "post-hoc p).")
    else:
        verdicts["asymmetry"] = ("differs", "no post-hoc comparison in " + str(published_json))
    sdim = syn.get("dimension", {}).get("means", {}).get("fatigue", {})
    verdicts["dimension"] = (
        "cannot test (SYNTHETIC)",
        "Appendix C lists no per-trial embedding dimensions; "
        f"{syn_label}: FNN dimension {_mean(sdim, 'before'):.2f} → {_mean(sdim, 'after'):.2f} "
        "(a property of the generator).")

    ok = [k for k, s in summaries.items() if s.get("ipopt_status") == "Solve_Succeeded"
          and not s.get("failed_steps") and float(s["max_eom_residual"]) <= EOM_TOLERANCE]
    worst = max(float(s["max_eom_residual"]) for s in summaries.values())
    schemes = sorted({str(s.get("scheme")) for s in summaries.values()})
    verdicts["method"] = (
        "supports" if len(ok) == len(summaries) else "differs",
        f"{len(ok)} of {len(summaries)} subjects solved ({', '.join(schemes)}), largest "
        f"equation-of-motion residual {worst:.1e}"
        + (" (on SYNTHETIC kinematics)" if kin_synthetic else "") + ".")
    verdicts["literature"] = (
        "cannot test (SYNTHETIC)" if kin_synthetic else "cannot test",
        "needs the measured kinematics and EMG or published activation curves; the "
        "compendium's activations are computed from " + (
            "SYNTHETIC cycles." if kin_synthetic else "the given kinematics."))

    ps = tab[(tab["table"] == "6.4") & (tab["quantity"] == "PS max activation %")]
    ps = ps[ps["subject"].isin(subjects)]
    pub_ps = ps["published"].dropna()
    rep_ps = ps["reproduced"].dropna()
    lo = pub_ps.mean() - SD_RANGE * pub_ps.std(ddof=1) if len(pub_ps) > 1 else pub_ps.mean()
    hi = pub_ps.mean() + SD_RANGE * pub_ps.std(ddof=1) if len(pub_ps) > 1 else pub_ps.mean()
    holds = bool(len(rep_ps)) and lo <= rep_ps.mean() <= hi
    verdicts["psoas"] = (
        _judge_synthetic(holds, kin_synthetic),
        f"mean maximum PS activation {rep_ps.mean():.1f} % (compendium, {len(rep_ps)} "
        f"subjects) vs. {pub_ps.mean():.1f} % (Table 6.4; range mean ± {SD_RANGE:g} SD "
        f"{lo:.1f}-{hi:.1f} %). {REASONS['muscle_set']}.")

    onsets, angles = [], []
    for k, ds in data.items():
        t = ds["time"].values
        frac = (t[int(np.argmax(ds["s1_compression_N"].values))] - t[0]) / (t[-1] - t[0])
        trunk = ds["theta_rad"].sel(body="thorax").values
        at_shear = trunk[int(np.argmax(np.abs(ds["s1_shear_N"].values)))]
        onsets.append(frac)
        angles.append((at_shear - trunk.min()) / (trunk.max() - trunk.min()))
    holds = all(o <= ONSET_FRACTION for o in onsets) and all(
        x >= LARGE_FLEXION_FRACTION for x in angles)
    verdicts["loads"] = (
        _judge_synthetic(holds, kin_synthetic),
        "compression peaks at " + ", ".join(f"{100 * o:.0f}" for o in onsets)
        + " % of the cycle; shear peaks at " + ", ".join(f"{100 * x:.0f}" for x in angles)
        + " % of the trunk-angle range (subjects " + ", ".join(map(str, data)) + ")"
        + ("; SYNTHETIC kinematics." if kin_synthetic else "."))

    rows = [{"conclusion": c["conclusion"], "source": c["source"],
             "verdict": verdicts[c["key"]][0], "evidence": verdicts[c["key"]][1]}
            for c in CONCLUSIONS]
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- figures

def plot_published_vs_reproduced(df: pd.DataFrame, *, title: str, unit: str = "",
                                 by: str = "quantity", ax=None):
    """Scatter of ``reproduced`` against ``published`` (rows with both), with y = x.

    Points are coloured by ``by`` (e.g. the quantity); returns the figure.
    """
    import matplotlib.pyplot as plt

    d = df.dropna(subset=["published", "reproduced"])
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.5, 4.8))
    else:
        fig = ax.figure
    groups = list(dict.fromkeys(d[by]))
    cmap = plt.get_cmap("tab20")
    for i, g in enumerate(groups):
        s = d[d[by] == g]
        ax.plot(s["published"], s["reproduced"], "o", ms=5, color=cmap(i % 20), label=str(g))
    if len(d):
        lo = float(min(d["published"].min(), d["reproduced"].min()))
        hi = float(max(d["published"].max(), d["reproduced"].max()))
        pad = 0.05 * (hi - lo or 1.0)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=0.8, label="y = x")
    u = f" ({unit})" if unit else ""
    ax.set(xlabel=f"published{u}", ylabel=f"reproduced{u}", title=title)
    ax.legend(fontsize=6, ncol=2 if len(groups) > 8 else 1, loc="best")
    return fig


def plot_fatigue_means(published_json=_PUBLISHED_JSON, synthetic_json=_SYNTHETIC_JSON,
                       means_csv=_MEANS, measure: str = "lambda_max", ylabel: str = "λmax (1/s)"):
    """Figure 3.4/3.5-style bars: printed means ± SD, Appendix C re-analysed, SYNTHETIC cohort.

    A source without the measure (Appendix C has no embedding dimensions) is left out.
    """
    import matplotlib.pyplot as plt

    pub = _read_json(published_json, OUTPUT_STAGES[_PUBLISHED_JSON])
    syn = _read_json(synthetic_json, OUTPUT_STAGES[_SYNTHETIC_JSON])
    means = _read_csv(means_csv, None)
    only = means["fatigue"].notna() & means["task"].isna() & means["pelvis"].isna()
    printed = means[only & (means["measure"] == measure)].set_index("fatigue")
    levels = ("before", "after")
    series = []
    if len(printed):
        series.append(("printed (Ch. 3 text)", [printed.loc[lv, "mean"] for lv in levels],
                       [printed.loc[lv, "sd"] for lv in levels], "0.75"))
    for label, rep, color in (("Appendix C re-analysed", pub, "tab:blue"),
                              ("SYNTHETIC cohort" if syn.get("synthetic") else "cohort", syn,
                               "tab:orange")):
        fm = (rep.get(measure) or {}).get("means", {}).get("fatigue")
        if fm:
            series.append((label, [fm[lv]["mean"] for lv in levels],
                           [fm[lv]["sd"] for lv in levels], color))
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    width = 0.8 / max(len(series), 1)
    for i, (label, m, s, color) in enumerate(series):
        x = np.arange(len(levels)) + (i - (len(series) - 1) / 2) * width
        ax.bar(x, m, width, yerr=s, capsize=4, color=color, edgecolor="k", label=label)
    ax.set_xticks(range(len(levels)), [f"{lv} fatigue" for lv in levels])
    ax.set(ylabel=ylabel, title=f"{ylabel.split(' (')[0]} before and after fatigue (mean ± SD)")
    ax.legend(fontsize=7, loc="lower right")
    return fig
