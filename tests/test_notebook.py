"""trunkdyn.notebooks.execute.run_notebook: parameters, byte-identical reruns, offline HTML, errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from trunkdyn.errors import InputError
from trunkdyn.notebooks.execute import run_notebook

from .conftest import notebook_outputs

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"

# A script element that loads its code from the network.
REMOTE_SCRIPT = re.compile(r"<script[^>]*\bsrc\s*=\s*['\"]?(https?:)?//", re.I)
# The tiny notebook's figure caption.
CAPTION = "Figure 1.A (compendium; not in the dissertation). Three points, the middle one at $a$."


def _write(path: Path, cells, *, parameters: str | None = None) -> Path:
    nb = new_notebook()
    if parameters is not None:
        cell = new_code_cell(parameters)
        cell.metadata["tags"] = ["parameters"]
        cells = [cell, *cells]
    nb.cells = cells
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, path)
    return path


def _tiny(tmp: Path) -> Path:
    return _write(tmp / "tiny.ipynb", [
        new_markdown_cell("# Tiny notebook with $x^2$"),
        new_code_cell("import os\nprint('cwd', os.getcwd())\nprint('answer', a * 2, label)"),
        new_code_cell(
            "import matplotlib.pyplot as plt\n"
            "from trunkdyn.notebooks.figures import setup_figures, show_figure\n"
            "setup_figures()\n"
            "fig, ax = plt.subplots(figsize=(3, 2))\n"
            "ax.plot([0, 1, 2], [0, a, 0])\n"
            "ax.set_title(label)\n"
            f"show_figure(fig, caption={CAPTION!r})"),
        new_code_cell("import pandas as pd\npd.DataFrame({'a': [a, a + 1]})"),
    ], parameters="a = 1\nlabel = 'default'")


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    """The tiny notebook run twice with the same parameters into two directories."""
    tmp = tmp_path_factory.mktemp("tiny")
    src = _tiny(tmp)
    work = tmp / "work"
    work.mkdir()
    outs = []
    for k in (1, 2):
        d = tmp / f"run{k}"
        nb = run_notebook(src, d / "tiny.ipynb", d / "tiny.html",
                          parameters={"a": 21, "label": "injected"}, cwd=work)
        outs.append((d, nb))
    return src, work, outs


def test_parameters_are_injected_after_the_parameters_cell(tiny_runs):
    _, work, outs = tiny_runs
    d, nb = outs[0]
    saved = nbformat.read(d / "tiny.ipynb", as_version=4)
    tags = [c.metadata.get("tags", []) for c in saved.cells]
    assert tags[0] == ["parameters"] and tags[1] == ["injected-parameters"]
    assert saved.cells[1].id == "injected-parameters"
    text = "".join(o.get("text", "") for c in saved.cells if c.cell_type == "code"
                   for o in c.outputs if o.output_type == "stream")
    assert "answer 42 injected" in text
    assert f"cwd {work}" in text
    assert saved.metadata.papermill["parameters"] == {"a": 21, "label": "injected"}
    assert nb.cells[1].id == "injected-parameters"


def test_reruns_are_byte_identical(tiny_runs):
    _, _, outs = tiny_runs
    (d1, _), (d2, _) = outs
    for name in ("tiny.ipynb", "tiny.html"):
        assert (d1 / name).read_bytes() == (d2 / name).read_bytes(), name
    saved = json.loads((d1 / "tiny.ipynb").read_text(encoding="utf-8"))
    pm = saved["metadata"]["papermill"]
    for key in ("start_time", "end_time", "duration", "environment_variables", "version"):
        assert key not in pm
    for cell in saved["cells"]:
        assert "execution" not in cell["metadata"]
        assert not {"start_time", "end_time", "duration"} & set(cell["metadata"].get("papermill", {}))
    images = [o for c in saved["cells"] if c["cell_type"] == "code" for o in c["outputs"]
              if "image/png" in o.get("data", {})]
    assert len(images) == 1
    assert [c["execution_count"] for c in saved["cells"] if c["cell_type"] == "code"] == [1, 2, 3, 4, 5]
    # no temporary names leak into the outputs
    assert not list(d1.glob(".*"))


def test_html_is_self_contained(tiny_runs):
    _, _, outs = tiny_runs
    html = (outs[0][0] / "tiny.html").read_text(encoding="utf-8")
    assert not REMOTE_SCRIPT.search(html)
    for cdn in ("require.js", "require.min.js", "mathjax", "mermaid", "cdnjs", "unpkg", "jsdelivr"):
        assert cdn not in html.lower().split("</style>")[-1], cdn
    assert "data:image/png;base64," in html
    assert "<title>tiny</title>" in html
    assert "answer 42 injected" in html


def test_figure_caption_is_stored_with_the_image_and_rendered_as_figcaption(tiny_runs):
    """show_figure(fig, caption=...): the caption is in the image output's metadata (kept by
    strip_volatile), shown once more as a Markdown output for JupyterLab, and rendered as
    the <figcaption> of a <figure> in the HTML, where the Markdown copy is left out."""
    from trunkdyn.notebooks.figures import METADATA_KEY, caption_markdown, figure_caption

    d = tiny_runs[2][0][0]
    saved = nbformat.read(d / "tiny.ipynb", as_version=4)
    outputs = [o for c in saved.cells if c.cell_type == "code" for o in c.outputs]
    k = next(i for i, o in enumerate(outputs) if "image/png" in o.get("data", {}))
    image, copy = outputs[k], outputs[k + 1]
    assert figure_caption(image) == CAPTION
    assert image.metadata["image/png"]["alt"] == "Figure 1.A (compendium; not in the dissertation)"
    assert copy.metadata[METADATA_KEY] == {"role": "caption"}
    assert copy.data["text/markdown"] == caption_markdown(CAPTION)
    assert caption_markdown(CAPTION).startswith(
        "**Figure 1.A (compendium; not in the dissertation).** Three points")
    assert caption_markdown("no label here") == "no label here"
    html = (d / "tiny.html").read_text(encoding="utf-8")
    figures = re.findall(r'<figure class="trunkdyn-figure">(.*?)</figure>', html, re.S)
    assert len(figures) == 1 and html.count("<img") == 1
    assert '<img alt="Figure 1.A (compendium; not in the dissertation)"' in figures[0]
    caption = re.search(r"<figcaption>(.*?)</figcaption>", figures[0], re.S).group(1)
    assert "<strong>Figure 1.A (compendium; not in the dissertation).</strong>" in caption
    assert "middle one at $a$." in caption
    prose = re.sub(r"<pre>.*?</pre>", "", html, flags=re.S)      # the source cell aside
    assert prose.count("Three points, the middle one") == 1        # no second copy


def test_show_figure_captions_follow_the_label_scheme():
    from trunkdyn.notebooks.figures import CAPTION_LABEL

    good = ("Figure 2.1. Lorenz attractor.", "Figures 6.12 and 6.13. Loads at S1.",
            "Figures 6.2, 6.3 and 6.4. Three.",
            "Figure 3.A (compendium; not in the dissertation). Raw rotations.")
    bad = ("Figure 2.1 Lorenz", "Fig. 2.1. Lorenz", "Figure 2.1.", "Figure 3.A. Own figure",
           "Figure 3.a (compendium; not in the dissertation). x", "Lorenz attractor")
    assert all(CAPTION_LABEL.match(c) for c in good)
    assert not any(CAPTION_LABEL.match(c) for c in bad)
    assert CAPTION_LABEL.match(good[1]).group("label") == "Figures 6.12 and 6.13"


def test_failing_cell_raises_input_error_and_writes_nothing(tmp_path):
    src = _write(tmp_path / "broken.ipynb", [
        new_code_cell("x = 1"),
        new_code_cell("raise ValueError('boom at step two')"),
        new_code_cell("print('never')"),
    ])
    out = tmp_path / "out"
    with pytest.raises(InputError) as err:
        run_notebook(src, out / "broken.ipynb", out / "broken.html")
    msg = str(err.value)
    assert "broken.ipynb" in msg
    assert "ValueError: boom at step two" in msg
    assert "cell 2" in msg
    assert not out.exists() or not any(out.iterdir())


def test_missing_notebook(tmp_path):
    with pytest.raises(InputError, match="no such notebook"):
        run_notebook(tmp_path / "absent.ipynb", tmp_path / "o.ipynb", tmp_path / "o.html")
    assert list(tmp_path.iterdir()) == []


def test_cells_without_an_id_get_the_same_id_every_run(tmp_path):
    """A version-4.5 notebook whose cells lack ids (nbformat would fill in random ones,
    so every executed copy differed): each read gives them ``cell-<index>``, and ids
    already there are kept."""
    from trunkdyn.notebooks.execute import _read_notebook

    src = tmp_path / "noid.ipynb"
    cells = [{"cell_type": "markdown", "metadata": {}, "source": "# t"},
             {"cell_type": "markdown", "id": "kept", "metadata": {}, "source": "b"},
             {"cell_type": "code", "metadata": {}, "source": "x = 1", "outputs": [],
              "execution_count": None}]
    src.write_text(json.dumps({"cells": cells, "metadata": {}, "nbformat": 4,
                               "nbformat_minor": 5}))
    ids = [[c["id"] for c in _read_notebook(src).cells] for _ in range(2)]
    assert ids[0] == ids[1] == ["cell-0", "kept", "cell-2"]


def test_every_chapter_notebook_cell_has_an_id():
    """The chapter notebooks carry their own cell ids (as JupyterLab writes them)."""
    for path in sorted(Path(__file__).resolve().parents[1].glob("notebooks/*.ipynb")):
        nb = json.loads(path.read_text())
        assert all(c.get("id") for c in nb["cells"]), path.name


def test_unknown_parameter_is_an_error(tmp_path):
    src = _write(tmp_path / "p.ipynb", [new_code_cell("print(a)")], parameters="a = 1")
    with pytest.raises(InputError, match="unknown parameter.*b"):
        run_notebook(src, tmp_path / "o.ipynb", parameters={"b": 2})
    nop = _write(tmp_path / "nop.ipynb", [new_code_cell("print(1)")])
    with pytest.raises(InputError, match="no cell tagged 'parameters'"):
        run_notebook(nop, tmp_path / "o.ipynb", parameters={"a": 2})
    assert not (tmp_path / "o.ipynb").exists()


def test_a_stuck_cell_is_stopped_with_an_error(tmp_path, caplog):
    """A cell that outlives the cell time limit is run again once with a fresh kernel (a
    warning in the package's log), then ends the run with an error naming the notebook and
    the time-out, and writes nothing (rather than waiting for ever)."""
    import logging

    caplog.set_level(logging.WARNING, logger="trunkdyn")
    src = _write(tmp_path / "stuck.ipynb", [new_code_cell("x = 1"),
                                            new_code_cell("import time\ntime.sleep(60)")])
    out = tmp_path / "out"
    with pytest.raises(InputError) as err:
        run_notebook(src, out / "stuck.ipynb", out / "stuck.html", cell_timeout_s=3)
    assert "stuck.ipynb" in str(err.value) and "CellTimeoutError" in str(err.value)
    assert "after 2 attempts" in str(err.value)
    assert "attempt 2 of 2" in caplog.text
    assert not out.exists() or not any(out.iterdir())
    with pytest.raises(InputError, match="cell time limit"):
        run_notebook(src, out / "stuck.ipynb", cell_timeout_s=0)


def test_a_run_stuck_once_succeeds_on_the_retry(tmp_path):
    """The first kernel hangs in the cell (a marker file tells the second run); the retry's
    fresh kernel runs every cell and the outputs are those of a clean run."""
    marker = tmp_path / "first-attempt"
    src = _write(tmp_path / "flaky.ipynb", [new_code_cell(
        "import pathlib, time\n"
        f"m = pathlib.Path({str(marker)!r})\n"
        "if not m.exists():\n    m.touch()\n    time.sleep(60)\n"
        "print('done')")])
    nb = run_notebook(src, tmp_path / "o.ipynb", cell_timeout_s=3)
    assert "done" in notebook_outputs(nb)[0] and marker.exists()
    with pytest.raises(InputError, match=r"after 1 attempt\)"):
        marker.unlink()
        run_notebook(src, tmp_path / "o2.ipynb", cell_timeout_s=3, retries_if_stuck=0)


def test_a_warning_names_no_kernel_temporary_file(tmp_path):
    """A warning from a cell names the cell's file, /tmp/ipykernel_<pid>/<hash>.py, which
    differs per run: the saved notebook says <cell> instead, and two runs are identical."""
    src = _write(tmp_path / "warn.ipynb", [new_code_cell(
        "import warnings\nwarnings.warn('look here', UserWarning)")])
    texts = []
    for k in (1, 2):
        run_notebook(src, tmp_path / f"run{k}" / "w.ipynb")
        texts.append((tmp_path / f"run{k}" / "w.ipynb").read_text(encoding="utf-8"))
    assert "UserWarning: look here" in texts[0] and "<cell>:2" in texts[0]
    assert "ipykernel_" not in texts[0]
    assert texts[0] == texts[1]


def test_batch_kernel_builds_no_widgets(tmp_path):
    """The batch kernel runs with TRUNKDYN_WIDGETS=0: explore.widgets_enabled() is False
    there (so notebooks 03 and 06 open no widget comms) and True in a plain session."""
    from trunkdyn.report import explore

    src = _write(tmp_path / "w.ipynb", [new_code_cell(
        "from trunkdyn.report import explore\nprint('widgets', explore.widgets_enabled())")])
    nb = run_notebook(src, tmp_path / "o.ipynb")
    text, _ = notebook_outputs(nb)
    assert "widgets False" in text
    assert explore.widgets_enabled({}) is True
    assert explore.widgets_enabled({"TRUNKDYN_WIDGETS": "0"}) is False
    assert explore.widgets_enabled({"TRUNKDYN_WIDGETS": "1"}) is True



def test_notebook_02_reduced(tmp_path):
    """Chapter 2's Lorenz example on a short series (the full run is marked slow)."""
    nb = run_notebook(NOTEBOOKS / "02_stability_background.ipynb", tmp_path / "02.ipynb",
                      tmp_path / "02.html", parameters={"n_samples": 3000}, cwd=ROOT)
    text, images = notebook_outputs(nb)
    assert images == 5  # Figures 2.1-2.5
    assert "λmax =" in text and "0.906" in text
    html = (tmp_path / "02.html").read_text(encoding="utf-8")
    assert not REMOTE_SCRIPT.search(html)


@pytest.mark.slow
def test_notebook_02_full(tmp_path):
    nb = run_notebook(NOTEBOOKS / "02_stability_background.ipynb", tmp_path / "02.ipynb",
                      tmp_path / "02.html", cwd=ROOT)
    text, images = notebook_outputs(nb)
    assert images == 5
    lam = float(re.search(r"λmax = ([0-9.]+) per time unit", text).group(1))
    assert abs(lam - 0.906) / 0.906 < 0.10


_NB03_INPUTS = ("data/synthetic/S01/before_symmetric_constrained_r1.exp", "results/stability.nc",
                "results/stats/published.json", "results/stats/synthetic.json",
                "results/sensitivity.nc", "results/trials")


@pytest.mark.slow
@pytest.mark.skipif(not all((ROOT / p).exists() for p in _NB03_INPUTS),
                    reason="notebook 03 needs the pipeline outputs (trunkdyn synth/trials/"
                           "aggregate/stats/sensitivity)")
def test_notebook_03(tmp_path):
    nb = run_notebook(NOTEBOOKS / "03_fatigue_stability.ipynb", tmp_path / "03.ipynb",
                      tmp_path / "03.html", cwd=ROOT)
    text, images = notebook_outputs(nb)
    assert images >= 14                    # + sensitivity figure, grid, divergence view
    assert "identical to kinematics.preprocess: True" in text
    assert "agrees with a fresh ANOVA" in text and ": True" in text
    assert "default setting reproduces the pipeline's λmax of every trial: True" in text
    assert "equals the λmax stored by the pipeline: True" in text
    assert "interactive controls" in text
    html = (tmp_path / "03.html").read_text(encoding="utf-8")
    assert "SYNTHETIC" in html
    assert not REMOTE_SCRIPT.search(html)


def test_notebook_06_reduced(tmp_path, tiny_muscle_results):
    """Chapter 6 on a tiny result (subject 1, 8 steps): figures, tables and the
    interactive step (static rendering) execute; the full run is marked slow."""
    r = tiny_muscle_results
    nb = run_notebook(NOTEBOOKS / "06_muscle_forces.ipynb", tmp_path / "06.ipynb",
                      tmp_path / "06.html", cwd=ROOT,
                      parameters={"results_dir": str(r["nc"].parent),
                                  "tables_csv": str(r["tables"]),
                                  "params_path": str(r["params_path"]), "explore_step": 3,
                                  # the pipeline's other outputs, absent here whether or not
                                  # this checkout has run dvc repro
                                  "anatomical_dir": str(tmp_path / "no_anatomical"),
                                  "options_csv": str(tmp_path / "no_options.csv"),
                                  "penalty_csv": str(tmp_path / "no_penalty.csv")})
    text, images = notebook_outputs(nb)
    assert images == 7                     # subject 1's panels, S1 loads, moment shares,
    #                                        translational accelerations, the extensors'
    #                                        prices, the re-solved step, the stored cycle
    assert "demand (N·m)" in text and "largest pair" in text
    assert "largest closing error (N·m)" in text and "static compression (N)" in text
    assert "reversals y (%)" in text and "median price (W per N·m)" in text
    assert "compression_cap_N" in text
    assert "Ipopt: Solve_Succeeded" in text and "EOM residual" in text
    assert "interactive controls" in text
    assert "power over the cycle" in text          # the whole cycle, stored, at the defaults
    saved = (tmp_path / "06.ipynb").read_text(encoding="utf-8")
    assert "widget-view+json" not in saved  # random widget ids are not kept
    html = (tmp_path / "06.html").read_text(encoding="utf-8")
    assert "SYNTHETIC" in html and not REMOTE_SCRIPT.search(html)


_NB06_INPUTS = ("results/muscles/sub1.nc", "results/model/tables_6.csv")


@pytest.mark.slow
@pytest.mark.skipif(not all((ROOT / p).exists() for p in _NB06_INPUTS),
                    reason="notebook 06 needs the muscle-force outputs (dvc repro)")
def test_notebook_06(tmp_path):
    nb = run_notebook(NOTEBOOKS / "06_muscle_forces.ipynb", tmp_path / "06.ipynb",
                      tmp_path / "06.html", cwd=ROOT)
    text, images = notebook_outputs(nb)
    assert images >= 3
    assert "Ipopt: Solve_Succeeded" in text
