"""The executed chapter notebooks as a static HTML book (``results/book``), built offline.

:func:`build_book` renders every executed chapter notebook ``NN_*.ipynb`` of a directory
(``results/notebooks``, written by ``trunkdyn notebook``), in the order of ``NN``, into

- ``index.html``: the contents, one entry per chapter (its title is the notebook's first
  markdown heading; its sections are the second-level headings), and the provenance page;
- ``NN_*.html``: one page per chapter, with a navigation bar (contents / previous / next)
  above and below: every markdown cell, code cell, figure and table of the notebook;
- ``provenance.html``: the provenance of every input of the study, made from the files on
  disk and the declarative table :data:`INPUTS`: each published table of
  ``data/published`` (what it is and which table or appendix of the dissertation, from the
  comment lines at the top of the file), the package geometry (``myo-sim``'s MyoTorso, with
  the installed version) and the SYNTHETIC data (``data/synthetic``,
  ``data/synthetic_cycles``), each with a SHA-256 digest of its content;
- ``book.css``: the one stylesheet of every page (local);
- ``mathjax/``: the part of MathJax 2.7 the pages with equations load (see below).

Offline. Cells are rendered with nbconvert's ``basic`` template (the notebook body only,
no ``<head>``) inside the book's own page shell: no page loads a script, stylesheet or
image from the network (:func:`check_offline` refuses to write one that would). Figures are
the notebooks' PNG outputs, embedded as data URIs.

Equations. A page whose text holds ``$...$``, ``$$...$$``, ``\\(...\\)``, ``\\[...\\]`` or
``\\begin{`` outside code (a chapter, or the contents with a section heading that has
math) loads ``mathjax/MathJax.js`` by a relative ``<script src>``; the
other pages load no script. The files are copied from the MathJax 2.7 that the
``jupyter-server-mathjax`` package ships (in the environment's lock), only those listed
in :data:`MATHJAX_FILES` (about 2.2 MB of the package's 10.5 MB), plus the book's own
configuration ``mathjax/config/trunkdyn.js`` (:data:`MATHJAX_CONFIG`): TeX input with
``$...$`` inline and ``$$...$$`` display delimiters, HTML-CSS output with the package's
STIX-Web web fonts (read from ``file://`` like any other file of the book; the package has
no SVG or CommonHTML output), no context menu, zoom or processing messages, and TeX
errors shown as errors (not hidden by ``noErrors``/``noUndefined``) so a broken equation is
visible. The per-chapter pages of :func:`trunkdyn.notebook.to_html` keep the LaTeX source
(see that module).

Figures have captions (:func:`trunkdyn.notebook.show_figure`): ``<figure>`` with a
``<figcaption>`` that begins with the dissertation's figure number, or with the chapter and
a letter and "(compendium; not in the dissertation)" for a figure of the compendium's own.

Code. A code cell of more than :data:`CODE_SHOWN_LINES` lines is collapsed: its source is
inside ``<details>`` whose ``<summary>`` ("Code, N lines") shows it on a click (no script);
the outputs stay visible, so the reader reads the results first.

Atomic and deterministic. The book is built in a temporary directory beside ``out`` and
renamed over it: an interrupted build leaves the previous book (or none), never a partial
one. Nothing in a page depends on the time or place of the build: the same notebooks and
data give byte-identical files.
"""

from __future__ import annotations

import contextlib
import hashlib
import html
import importlib.metadata
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

from .errors import InputError

__all__ = ["Chapter", "InputSource", "INPUTS", "CHAPTER_PATTERN", "CODE_SHOWN_LINES",
           "MATHJAX_DIR", "MATHJAX_FILES", "MATHJAX_CONFIG", "MATHJAX_SCRIPT", "find_chapters",
           "build_book", "check_offline", "has_math", "provenance_entries"]

#: File names of chapter notebooks: two-digit chapter number, underscore, name.
CHAPTER_PATTERN = re.compile(r"^(\d\d)_[A-Za-z0-9][A-Za-z0-9_.-]*\.ipynb$")

#: Name of the contents page, the provenance page and the stylesheet.
INDEX_PAGE = "index.html"
PROVENANCE_PAGE = "provenance.html"
STYLESHEET = "book.css"

BOOK_TITLE = "trunkdyn — the dissertation as an executed book"

#: Longest code cell shown open, in lines; longer ones are collapsed (trunkdyn choice: up
#: to three lines is a call or two, which the reader takes in at a glance; the setup and
#: plotting cells are longer, and the results come first).
CODE_SHOWN_LINES = 3

#: Directory of the book that holds the local MathJax.
MATHJAX_DIR = "mathjax"
#: Distribution that ships MathJax 2.7 (jupyter-server-mathjax) and its directory of files.
MATHJAX_DISTRIBUTION = "jupyter-server-mathjax"
MATHJAX_PACKAGE_DIR = "jupyter_server_mathjax/static"
#: The files of that directory the book copies (a trailing ``/``: every file below it):
#:
#: - ``MathJax.js``, the loader, and ``LICENSE`` (Apache 2.0, to be kept with the copy);
#: - ``config/TeX-AMS-MML_HTMLorMML-full.js``: the combined configuration holding the TeX
#:   input, the HTML-CSS output and the extensions (the package ships no separate HTML-CSS,
#:   SVG or CommonHTML output, so this file is the only complete renderer);
#: - ``extensions/TeX/``: TeX macros loaded at first use (``\boldsymbol``, ``\color``, …);
#: - ``jax/element/mml/optable/``: operator dictionary parts loaded at first use;
#: - ``jax/output/HTML-CSS/``: the STIX-Web font metrics and output parts loaded at first use;
#: - ``fonts/HTML-CSS/STIX-Web/woff/``: the STIX-Web web fonts.
#:
#: Left out: the SVG fonts (no SVG output to use them), the 48 localisations (English is
#: built in), ``config/Safe.js``.
MATHJAX_FILES = ("LICENSE", "MathJax.js", "config/TeX-AMS-MML_HTMLorMML-full.js",
                 "extensions/TeX/", "jax/element/mml/optable/", "jax/output/HTML-CSS/",
                 "fonts/HTML-CSS/STIX-Web/woff/")
#: The book's MathJax configuration, ``mathjax/config/trunkdyn.js`` (loaded after the
#: combined configuration, so its settings win).
MATHJAX_CONFIG = """\
/* trunkdyn book: MathJax 2.7 configuration (local files only, no network). */
MathJax.Hub.Config({
  /* only the TeX finder; the combined file's menu, zoom and accessibility menu are off */
  extensions: ["tex2jax.js"],
  jax: ["input/TeX", "output/HTML-CSS"],
  tex2jax: {
    inlineMath: [["$", "$"], ["\\\\(", "\\\\)"]],
    displayMath: [["$$", "$$"], ["\\\\[", "\\\\]"]],
    processEscapes: true,
    processEnvironments: true
  },
  TeX: {
    extensions: ["AMSmath.js", "AMSsymbols.js"],
    /* a TeX error or an undefined macro is shown as an error, not hidden */
    noErrors: {disabled: true},
    noUndefined: {disabled: true}
  },
  /* always the package's STIX-Web web fonts: the same rendering on every machine */
  "HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null},
  "fast-preview": {disabled: true},
  showMathMenu: false,
  showMathMenuMSIE: false,
  menuSettings: {zoom: "None", CHTMLpreview: false},
  messageStyle: "none",
  showProcessingMessages: false
});
MathJax.Ajax.loadComplete("[MathJax]/config/trunkdyn.js");
"""
#: The ``src`` of the script element of a page with equations (relative to the book).
MATHJAX_SCRIPT = f"{MATHJAX_DIR}/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,trunkdyn"


@dataclass(frozen=True)
class InputSource:
    """One kind of input of the study, as listed on the provenance page.

    Parameters
    ----------
    kind : {"published", "package", "synthetic"}
        ``published``: tables transcribed from the dissertation (one entry per file of
        ``path``, a glob relative to the data directory); ``package``: geometry read from an
        installed package (``path`` is the distribution name, ``files`` a glob of its files);
        ``synthetic``: a directory of generated data (``path`` relative to the data
        directory).
    path : str
        See ``kind``.
    label : str
        Heading of the entry.
    origin : str
        How the input came to be: what the compendium did (or the package's authors did).
    stage : str, optional
        The DVC stage and command that make it (synthetic data).
    files : str, optional
        Glob of the package files used (``package``).
    """

    kind: str
    path: str
    label: str
    origin: str
    stage: str | None = None
    files: str | None = None


#: Every input of the study (the provenance page is generated from this table and the
#: files it names). Sources: README "What is real and what is synthetic";
#: lib/trunkdyn/model/myotorso.py; dvc.yaml stages synth and model_cycles.
INPUTS: tuple[InputSource, ...] = (
    InputSource(
        "published", "published/*.csv", "Published tables (data/published)",
        "Transcribed by hand from the dissertation, as printed; each file's comment lines say "
        "which table or appendix it is and how it was transcribed."),
    InputSource(
        "package", "myo-sim", "Package geometry: MyoTorso (myo-sim)",
        "Muscle attachment points and maximal isometric forces of MyoTorso, the MuJoCo "
        "conversion of the lumbar spine model of Christophy et al. (2012), read from the "
        "installed myo-sim package in the neutral pose (trunkdyn.model.myotorso); only the "
        "geometry and the maximal forces are used.",
        files="myo_sim/models/torso/assets/myotorso_*.xml"),
    InputSource(
        "synthetic", "synthetic", "SYNTHETIC cohort (data/synthetic)",
        "SYNTHETIC DATA generated by trunkdyn.synth with known ground truth (truth.csv), in "
        "the sensor-export format of Appendix B; not a recording. The dissertation's "
        "recordings are not public.",
        stage="synth: trunkdyn synth --out data/synthetic --params params.yaml"),
    InputSource(
        "synthetic", "synthetic_cycles", "SYNTHETIC flexion-extension cycles "
        "(data/synthetic_cycles)",
        "SYNTHETIC DATA generated by trunkdyn.synth.cycles: one smooth cycle per model "
        "subject matched to the extremes of Tables 6.2 and 6.3; not a measurement. The "
        "measured cycles are not public.",
        stage="model_cycles: trunkdyn synth-cycles --out data/synthetic_cycles"),
)

# Table/appendix references in the comment lines of a published table.
_TABLE_REF = re.compile(r"\b(Table \d+\.\d+|Appendix [A-Z]|Chapter \d+)")


@dataclass(frozen=True)
class Chapter:
    """An executed chapter notebook and its page in the book."""

    number: int
    notebook: Path
    title: str
    page: str
    body: str
    sections: tuple[tuple[str, str], ...]  # (anchor id, heading text) of its h2 headings
    source: str | None                      # papermill input_path (the source notebook)
    parameters: dict


# --------------------------------------------------------------------------- chapters

def find_chapters(notebooks_dir) -> list[Path]:
    """The chapter notebooks ``NN_*.ipynb`` of ``notebooks_dir``, in order of name.

    Raises
    ------
    InputError
        The directory does not exist, or holds no chapter notebook.
    """
    d = Path(notebooks_dir)
    if not d.exists():
        raise InputError("no such directory (run the notebook stages first: dvc repro)",
                         source=str(d))
    if not d.is_dir():
        raise InputError("is not a directory of notebooks", source=str(d))
    found = sorted(p for p in d.iterdir() if p.is_file() and CHAPTER_PATTERN.match(p.name))
    if not found:
        raise InputError("holds no executed chapter notebook (NN_name.ipynb)", source=str(d))
    return found


def _title(nb, fallback: str) -> str:
    """Text of the first markdown heading of the notebook (``fallback`` if none)."""
    for cell in nb.cells:
        if cell.cell_type != "markdown":
            continue
        for line in cell.source.splitlines():
            m = re.match(r"^\s{0,3}#{1,6}\s+(.*?)\s*#*\s*$", line)
            if m and m.group(1):
                return m.group(1)
    return fallback


def _read_executed(path: Path):
    import nbformat

    try:
        nb = nbformat.read(path, as_version=4)
    except Exception as exc:  # nbformat raises several types for malformed JSON
        raise InputError(f"is not a readable Jupyter notebook ({exc})", source=str(path)) from None
    code = [c for c in nb.cells if c.cell_type == "code"]
    if code and all(c.get("execution_count") is None for c in code):
        raise InputError("has not been executed (no code cell has run); render it with "
                         "`trunkdyn notebook` first", source=str(path))
    return nb


class _Headings(HTMLParser):
    """Collect (level, id, text) of the h1/h2 elements of rendered notebook HTML."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.found: list[tuple[int, str, str]] = []
        self._open: tuple[int, str] | None = None
        self._text: list[str] = []
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        if tag in ("h1", "h2") and self._open is None:
            self._open = (int(tag[1]), dict(attrs).get("id") or "")
            self._text = []
        elif tag == "a" and self._open is not None and "anchor-link" in (dict(attrs).get("class") or ""):
            self._skip += 1

    def handle_endtag(self, tag):
        if tag == "a" and self._skip:
            self._skip -= 1
        elif self._open is not None and tag == f"h{self._open[0]}":
            level, anchor = self._open
            self.found.append((level, anchor, " ".join("".join(self._text).split())))
            self._open = None

    def handle_data(self, data):
        if self._open is not None and not self._skip:
            self._text.append(data)


_TEMPLATE_NAME = "trunkdyn_book.html.j2"


def _template() -> str:
    """The ``basic`` template with figure captions and long code cells collapsed."""
    from .notebook import figure_template_blocks

    return ("{%- extends 'index.html.j2' -%}\n"
            + figure_template_blocks("output_png output_subarea")
            + """
{% block input_group -%}
{%- set n_lines = cell.source.rstrip().splitlines() | length -%}
{%- if n_lines > """ + str(CODE_SHOWN_LINES) + """ -%}
<details class="code"><summary>Code, {{ n_lines }} lines</summary>
{{ super() }}
</details>
{%- else -%}
{{ super() }}
{%- endif -%}
{% endblock input_group %}
""")


def _exporter():
    from jinja2 import DictLoader
    from nbconvert import HTMLExporter

    from .notebook import caption_markdown

    exporter = HTMLExporter(template_name="basic",
                            extra_loaders=[DictLoader({_TEMPLATE_NAME: _template()})])
    exporter.template_file = _TEMPLATE_NAME
    exporter.exclude_input_prompt = True
    exporter.exclude_output_prompt = True
    exporter.embed_images = True
    exporter.register_filter("trunkdyn_caption", caption_markdown)
    return exporter


# Elements whose text MathJax does not typeset (tex2jax's skipTags).
_NOT_TYPESET = re.compile(r"<(pre|code|script|style|textarea)\b[^>]*>.*?</\1\s*>", re.S | re.I)
# What tex2jax would take for math with the book's delimiters (and environments).
_MATH = re.compile(r"\$\$.+?\$\$|\$[^$]+\$|\\\(.+?\\\)|\\\[.+?\\\]|\\begin\{", re.S)


def has_math(body: str) -> bool:
    """Whether rendered HTML holds something MathJax would typeset (outside code).

    A false positive (a pair of dollar signs in prose) only costs the page a script load.
    """
    return bool(_MATH.search(_NOT_TYPESET.sub(" ", body)))


_HREF = re.compile(r'(\shref=")([^"#]*)(#[^"]*)?(")')


def _link_chapters(body: str, pages: dict[str, str]) -> str:
    """Point links to a chapter's notebook or HTML rendering at its page in the book."""
    def repl(m):
        target = m.group(2)
        if not target or re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):
            return m.group(0)
        name = target.rsplit("/", 1)[-1]
        stem, dot, ext = name.rpartition(".")
        if dot and ext in ("ipynb", "html") and stem in pages:
            return m.group(1) + pages[stem] + (m.group(3) or "") + m.group(4)
        return m.group(0)

    return _HREF.sub(repl, body)


_NUMERIC_TD = re.compile(
    r"<td>(\s*[-+\u2212]?(?:\d[\d,]*(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?\s*%?\s*|\s*(?:nan|NaN|inf)\s*)</td>")


def _mark_numbers(body: str) -> str:
    """Class ``num`` on table cells holding just a number (right-aligned; text is not)."""
    return _NUMERIC_TD.sub(r'<td class="num">\1</td>', body)


def _render_chapters(paths: list[Path]) -> tuple[list[Chapter], str]:
    """Render every chapter notebook; also return the syntax-highlighting CSS."""
    exporter = _exporter()
    pages = {p.stem: f"{p.stem}.html" for p in paths}
    chapters, css = [], ""
    for path in paths:
        nb = _read_executed(path)
        body, resources = exporter.from_notebook_node(nb, resources={"metadata": {"name": path.stem}})
        if not css:
            css = "\n".join(resources.get("inlining", {}).get("css", []))
        body = _mark_numbers(_link_chapters(body, pages))
        parser = _Headings()
        parser.feed(body)
        sections = tuple((a, t) for level, a, t in parser.found if level == 2 and a)
        pm = nb.metadata.get("papermill", {})
        chapters.append(Chapter(
            number=int(CHAPTER_PATTERN.match(path.name).group(1)), notebook=path,
            title=_title(nb, path.stem.replace("_", " ")), page=pages[path.stem], body=body,
            sections=sections, source=pm.get("input_path"),
            parameters=dict(pm.get("parameters") or {})))
    return chapters, css


# --------------------------------------------------------------------------- provenance

def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _tree_digest(root: Path) -> tuple[int, str]:
    """(number of files, SHA-256 over the sorted ``relative path, file SHA-256`` lines)."""
    files = sorted(p for p in root.rglob("*") if p.is_file())
    h = hashlib.sha256()
    for p in files:
        h.update(f"{p.relative_to(root).as_posix()}\0{_sha256(p)}\n".encode())
    return len(files), h.hexdigest()


def _comment_lines(path: Path) -> list[str]:
    """The leading ``#`` comment lines of a CSV file, without the ``#``."""
    out = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.startswith("#"):
                break
            out.append(line[1:].strip())
    return out


def _published_entry(path: Path, data_dir: Path) -> dict:
    comments = _comment_lines(path)
    if not comments:
        raise InputError("published table has no comment lines saying what it is and "
                         "which table of the dissertation it transcribes", source=str(path))
    text = " ".join(comments)
    refs = list(dict.fromkeys(_TABLE_REF.findall(comments[0]) or _TABLE_REF.findall(text)))
    with open(path, encoding="utf-8") as f:
        rows = [line for line in f if line.strip() and not line.startswith("#")]
    return {"file": _data_name(path, data_dir), "name": path.name,
            "what": _first_sentence(text), "notes": text,
            "source": ", ".join(refs) or "the dissertation",
            "columns": rows[0].strip().split(",") if rows else [],
            "rows": max(len(rows) - 1, 0), "sha256": _sha256(path)}


def _first_sentence(text: str) -> str:
    """``text`` up to the first full stop followed by a space outside parentheses."""
    depth = 0
    for i, ch in enumerate(text):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth = max(depth - 1, 0)
        elif ch == "." and depth == 0 and text[i + 1:i + 2] in (" ", ""):
            return text[:i + 1]
    return text


def _data_name(path: Path, data_dir: Path) -> str:
    """``data/<path within the data directory>``: the name shown, wherever the data are."""
    return "data/" + path.relative_to(data_dir).as_posix()


def _package_entry(src: InputSource) -> dict:
    try:
        dist = importlib.metadata.distribution(src.path)
    except importlib.metadata.PackageNotFoundError:
        return {"package": src.path, "version": None, "files": []}
    files = []
    if src.files:
        pattern = re.compile(_glob_regex(src.files))
        for f in sorted(dist.files or [], key=lambda f: f.as_posix()):
            if pattern.fullmatch(f.as_posix()):
                files.append({"file": f.as_posix(), "sha256": _sha256(Path(dist.locate_file(f)))})
    return {"package": src.path, "version": dist.version, "files": files}


def _glob_regex(pattern: str) -> str:
    """A regular expression for a ``*`` glob within one path segment."""
    return "".join("[^/]*" if ch == "*" else re.escape(ch) for ch in pattern)


def _synthetic_entry(src: InputSource, data_dir: Path) -> dict:
    root = data_dir / src.path
    name = _data_name(root, data_dir)
    if not root.is_dir():
        return {"directory": name, "present": False}
    n, digest = _tree_digest(root)
    label = None
    for p in sorted(p for p in root.rglob("*") if p.is_file()):
        with open(p, encoding="utf-8", errors="replace") as f:
            head = [next(f, "") for _ in range(12)]
        label = next((" ".join(line.lstrip("#").split("\t", 1)[-1].split()) for line in head
                      if "SYNTHETIC" in line), None)
        if label:
            break
    subdirs = sorted(p.name for p in root.iterdir() if p.is_dir())
    return {"directory": name, "present": True, "files": n, "subdirectories": subdirs,
            "label": label, "sha256": digest}


def provenance_entries(data_dir="data") -> list[dict]:
    """The provenance of every input of :data:`INPUTS`, as read from ``data_dir``.

    Returns one dict per :class:`InputSource`, with its ``kind``, ``label``, ``origin``,
    ``stage`` and ``items`` (published: one per file; package: one; synthetic: one).

    Raises
    ------
    InputError
        No published table in ``data_dir``, or one without its descriptive comment lines.
    """
    data_dir = Path(data_dir)
    out = []
    for src in INPUTS:
        if src.kind == "published":
            paths = sorted(data_dir.glob(src.path))
            if not paths:
                raise InputError(f"no published tables ({src.path})", source=str(data_dir))
            items = [_published_entry(p, data_dir) for p in paths]
        elif src.kind == "package":
            items = [_package_entry(src)]
        elif src.kind == "synthetic":
            items = [_synthetic_entry(src, data_dir)]
        else:  # pragma: no cover - the table above is fixed
            raise AssertionError(src.kind)
        out.append({"kind": src.kind, "label": src.label, "origin": src.origin,
                    "stage": src.stage, "items": items})
    return out


# --------------------------------------------------------------------------- pages

_CSS = """\
/* trunkdyn book: one local stylesheet for every page (no network resources). */
:root { --fg: #1f2328; --muted: #57606a; --line: #d0d7de; --code: #f6f8fa;
        --accent: #0b5cad; --synthetic: #9a3412; }
* { box-sizing: border-box; }
html { font-size: 16px; }
body { margin: 0; color: var(--fg); background: #fff; line-height: 1.55;
       font-family: -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif; }
a { color: var(--accent); }
.book-nav { display: flex; gap: 1.5rem; align-items: baseline; flex-wrap: wrap;
            padding: .6rem 1.5rem; background: #f3f5f8; border-bottom: 1px solid var(--line);
            font-size: .92rem; }
.book-nav.bottom { border-top: 1px solid var(--line); border-bottom: none; margin-top: 2rem; }
.book-nav .book-name { font-weight: 600; margin-right: auto; }
.book-nav .disabled { color: var(--muted); }
main { max-width: 62rem; margin: 0 auto; padding: 1rem 1.5rem 2rem; }
footer { max-width: 62rem; margin: 0 auto; padding: .5rem 1.5rem 2rem; color: var(--muted);
         font-size: .85rem; }
h1, h2, h3 { line-height: 1.25; }
a.anchor-link { visibility: hidden; margin-left: .3em; text-decoration: none; }
h1:hover a.anchor-link, h2:hover a.anchor-link, h3:hover a.anchor-link,
h4:hover a.anchor-link { visibility: visible; }
code, pre { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: .86rem; }
.cell { margin: .9rem 0; }
.input_area { background: var(--code); border: 1px solid var(--line); border-radius: 4px;
              padding: .2rem .7rem; overflow-x: auto; }
.input_area pre { margin: .35rem 0; }
.output_area { margin: .4rem 0; overflow-x: auto; }
.output_area pre { margin: .2rem 0; white-space: pre-wrap; }
.output_stderr { background: #fff5f5; }
.output_png img, .output_jpeg img, .output_svg svg, .rendered_html img {
    max-width: 100%; height: auto; }
.celltag_parameters .input_area, .celltag_injected-parameters .input_area {
    border-left: 4px solid var(--accent); }
table { border-collapse: collapse; margin: .6rem 0; font-size: .88rem; }
th, td { border: 1px solid var(--line); padding: .25rem .55rem; text-align: left;
         vertical-align: top; }
thead th, th { background: #f3f5f8; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.toc { list-style: none; padding-left: 0; }
.toc > li { margin: .8rem 0; }
.toc .sections { font-size: .9rem; margin: .2rem 0 0 1.2rem; padding-left: .4rem; }
.synthetic { color: var(--synthetic); font-weight: 600; }
.note { color: var(--muted); font-size: .92rem; }
.digest { font-family: "DejaVu Sans Mono", monospace; font-size: .72rem; color: var(--muted);
          word-break: break-all; }
details summary { color: var(--muted); font-size: .85rem; cursor: pointer; }
details.code { margin: .15rem 0; }
details.code > summary { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace;
                         font-size: .8rem; padding: .15rem .4rem; }
details.code[open] > summary { margin-bottom: .25rem; }
figure.trunkdyn-figure { margin: .6rem 0 1.1rem; }
figure.trunkdyn-figure figcaption { font-size: .9rem; max-width: 52rem; margin-top: .2rem; }
figure.trunkdyn-figure figcaption p { margin: .2rem 0; }
table.provenance { table-layout: fixed; width: 100%; }
table.provenance td { font-size: .85rem; overflow-wrap: anywhere; }
dl.facts { display: grid; grid-template-columns: max-content 1fr; gap: .2rem 1rem; }
dl.facts dt { color: var(--muted); }
dl.facts dd { margin: 0; }
"""


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _nav(order: list[tuple[str, str]], current: str | None, *, bottom: bool = False) -> str:
    """Navigation bar: contents, previous and next page of ``order`` ((page, title) list)."""
    pages = [p for p, _ in order]
    i = pages.index(current) if current in pages else None
    parts = [f'<span class="book-name">{_e(BOOK_TITLE)}</span>',
             f'<a href="{INDEX_PAGE}" rel="contents">Contents</a>']
    for rel, j, arrow in (("prev", None if i is None else i - 1, "← Previous"),
                          ("next", None if i is None else i + 1, "Next →")):
        if j is not None and 0 <= j < len(order):
            page, title = order[j]
            parts.append(f'<a href="{_e(page)}" rel="{rel}" title="{_e(title)}">{arrow}</a>')
        else:
            parts.append(f'<span class="disabled">{arrow}</span>')
    cls = "book-nav bottom" if bottom else "book-nav"
    return f'<nav class="{cls}">' + " ".join(parts) + "</nav>"


def _page(title: str, body: str, order, current) -> str:
    """A page of the book; it loads MathJax if ``body`` has equations (:func:`has_math`)."""
    from . import __version__

    script = (f"<script async src=\"{_e(MATHJAX_SCRIPT)}\"></script>\n" if has_math(body)
              else "")
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        f"<title>{_e(title)}</title>\n"
        f"<link rel=\"stylesheet\" href=\"{STYLESHEET}\">\n{script}</head>\n<body>\n"
        f"{_nav(order, current)}\n<main>\n{body}\n</main>\n"
        f"{_nav(order, current, bottom=True)}\n"
        f"<footer>Built by <code>trunkdyn book</code> (trunkdyn {_e(__version__)}) from the "
        "executed chapter notebooks. Data labelled SYNTHETIC are generated, not measured: "
        f"see <a href=\"{PROVENANCE_PAGE}\">the provenance of the inputs</a>.</footer>\n"
        "</body>\n</html>\n")


def _index_body(chapters: list[Chapter]) -> str:
    items = []
    for ch in chapters:
        sections = "".join(f'<li><a href="{_e(ch.page)}#{_e(a)}">{_e(t)}</a></li>'
                           for a, t in ch.sections)
        items.append(f'<li><a href="{_e(ch.page)}">{_e(ch.title)}</a>'
                     + (f'<ul class="sections">{sections}</ul>' if sections else "") + "</li>")
    items.append(f'<li><a href="{PROVENANCE_PAGE}">Provenance of the inputs</a> — published '
                 'tables, package geometry and <span class="synthetic">SYNTHETIC</span> data'
                 "</li>")
    return (f"<h1>{_e(BOOK_TITLE)}</h1>\n"
            "<p>Each chapter of the dissertation is a notebook of the compendium, executed by "
            "the study's pipeline (<code>dvc repro</code>) and rendered here with its figures "
            "and tables. The dissertation's recordings are not public: results computed from "
            'the <span class="synthetic">SYNTHETIC</span> cohort or cycles say so where they '
            "appear, and the provenance page lists every input.</p>\n"
            '<p class="note">Figure captions begin with the dissertation\'s figure number '
            "(Figure 3.3); a figure the compendium adds is numbered by chapter with a letter "
            "and says so (Figure 3.A (compendium; not in the dissertation)). Code cells longer "
            f"than {CODE_SHOWN_LINES} lines are folded: click “Code” to read them. Equations "
            "are typeset by a copy of MathJax inside the book (<code>mathjax/</code>); no "
            "page loads anything from the network.</p>\n"
            '<h2 id="contents">Contents</h2>\n<ol class="toc">\n' + "\n".join(items) + "\n</ol>")


def _mark(text: str) -> str:
    """Escaped ``text`` with every SYNTHETIC highlighted."""
    return _e(text).replace("SYNTHETIC", '<span class="synthetic">SYNTHETIC</span>')


def _facts(rows: list[tuple[str, str]]) -> str:
    """A definition list; values are HTML already."""
    return '<dl class="facts">' + "".join(f"<dt>{_e(k)}</dt><dd>{v}</dd>" for k, v in rows) + "</dl>"


def _provenance_body(entries: list[dict], chapters: list[Chapter]) -> str:
    out = ["<h1>Provenance of the inputs</h1>",
           "<p>Every input the chapters are computed from, with a SHA-256 digest of the "
           "content this book was built from. Three kinds: tables <b>published</b> in the "
           "dissertation, muscle geometry from an installed <b>package</b>, and "
           '<span class="synthetic">SYNTHETIC</span> data generated by the compendium.</p>']
    for k, entry in enumerate(entries):
        anchor = f"input-{entry['kind']}-{k}"
        out.append(f'<h2 id="{anchor}">{_mark(entry["label"])}</h2>')
        out.append(f"<p>{_mark(entry['origin'])}</p>")
        if entry["kind"] == "published":
            rows = []
            for it in entry["items"]:
                rest = it["notes"][len(it["what"]):].strip()
                notes = (f"<details><summary>the file's notes</summary>{_e(rest)}</details>"
                         if rest else "")
                rows.append(
                    f'<tr id="{_e("published-" + it["name"])}"><td class="text"><code>'
                    f'{_e(it["file"])}</code><div class="digest">SHA-256 {it["sha256"]}</div>'
                    f'</td><td class="text">{_e(it["source"])}</td>'
                    f'<td class="text">{_e(it["what"])}{notes}</td><td class="num">{it["rows"]}</td>'
                    f'<td class="text"><code>{_e(", ".join(it["columns"]))}</code></td></tr>')
            out.append('<table class="provenance"><colgroup><col style="width:25%">'
                       '<col style="width:11%"><col style="width:40%"><col style="width:6%">'
                       '<col style="width:18%"></colgroup><thead><tr><th class="text">file</th>'
                       '<th class="text">dissertation</th><th class="text">what it is</th>'
                       '<th>rows</th><th class="text">columns</th>'
                       "</tr></thead><tbody>" + "".join(rows) + "</tbody></table>")
        elif entry["kind"] == "package":
            it = entry["items"][0]
            if it["version"] is None:
                out.append(f"<p><b>{_e(it['package'])} is not installed</b> in the environment "
                           "the book was built in.</p>")
            else:
                files = "".join(f'<li><code>{_e(f["file"])}</code> '
                                f'<span class="digest">{f["sha256"]}</span></li>' for f in it["files"])
                out.append(_facts([("package", f"<code>{_e(it['package'])}</code>"),
                                   ("version", _e(it["version"])),
                                   ("files used", f"<ul>{files}</ul>" if files else "none found")]))
        else:
            it = entry["items"][0]
            if not it["present"]:
                out.append(f"<p><code>{_e(it['directory'])}</code> is not present in this "
                           f"build: it is made by the DVC stage <code>{_e(entry['stage'])}</code>."
                           "</p>")
            else:
                rows = [("directory", f"<code>{_e(it['directory'])}</code>"),
                        ("made by", f"DVC stage <code>{_e(entry['stage'])}</code>"),
                        ("files", str(it["files"]))]
                if it["subdirectories"]:
                    rows.append(("subdirectories", _e(", ".join(it["subdirectories"]))))
                if it["label"]:
                    rows.append(("label in the files",
                                 f'<span class="synthetic">{_e(it["label"])}</span>'))
                rows.append(("SHA-256", f'<span class="digest">{it["sha256"]}</span>'))
                out.append(_facts(rows))
    rows = []
    for ch in chapters:
        params = ", ".join(f"{k} = {v!r}" for k, v in sorted(ch.parameters.items())) or "defaults"
        rows.append(f'<tr><td class="text"><a href="{_e(ch.page)}">{_e(ch.title)}</a></td>'
                    f'<td class="text"><code>{_e(ch.source or "?")}</code></td>'
                    f'<td class="text"><code>{_e(params)}</code></td>'
                    f'<td class="text digest">{_sha256(ch.notebook)}</td></tr>')
    out.append('<h2 id="chapters">Chapters</h2>'
               "<p>Each page is the executed notebook named here, run by "
               "<code>trunkdyn notebook</code> with the parameters shown.</p>"
               '<table class="provenance"><thead><tr><th class="text">chapter</th>'
               '<th class="text">source notebook</th><th class="text">parameters</th>'
               '<th class="text">SHA-256 of the executed notebook</th></tr></thead><tbody>'
               + "".join(rows) + "</tbody></table>")
    return "\n".join(out)


# Elements that would load something from another host: src/href of script, link, img,
# iframe, source, video, audio, embed, object (data) whose URL has a scheme or starts with //.
_REMOTE = re.compile(
    r"<(script|link|img|iframe|source|video|audio|embed|object)\b[^>]*?\s(?:src|href|data)\s*=\s*"
    r"['\"]?\s*(?:(?:https?|ftp|wss?):)?//", re.I)


def check_offline(text: str, name: str) -> None:
    """Raise :class:`InputError` if a page would load a resource from the network."""
    m = _REMOTE.search(text)
    if m:
        snippet = text[m.start():m.start() + 120].split(">")[0]
        raise InputError(f"a page would load a resource from the network: {snippet}>",
                         source=name)


def _pages(chapters: list[Chapter], entries: list[dict], css: str) -> dict[str, str]:
    """Every file of the book, name → text."""
    order = ([(INDEX_PAGE, "Contents")] + [(ch.page, ch.title) for ch in chapters]
             + [(PROVENANCE_PAGE, "Provenance of the inputs")])
    files = {STYLESHEET: _CSS + "\n/* syntax highlighting (Pygments, via nbconvert) */\n" + css.strip() + "\n",
             INDEX_PAGE: _page(BOOK_TITLE, _index_body(chapters), order, INDEX_PAGE),
             PROVENANCE_PAGE: _page("Provenance of the inputs", _provenance_body(entries, chapters),
                                    order, PROVENANCE_PAGE)}
    for ch in chapters:
        files[ch.page] = _page(ch.title, ch.body, order, ch.page)
    for name, text in files.items():
        check_offline(text, name)
    return files


def _mathjax_sources() -> tuple[list[tuple[str, Path]], str]:
    """The files of :data:`MATHJAX_FILES` (name in the book, path) and MathJax's version.

    Raises
    ------
    InputError
        jupyter-server-mathjax is not installed, or lacks one of the files.
    """
    try:
        dist = importlib.metadata.distribution(MATHJAX_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise InputError(f"{MATHJAX_DISTRIBUTION} is not installed; it provides the book's "
                         "local MathJax (install the environment: bash tools/setup.sh)",
                         source=MATHJAX_DISTRIBUTION) from None
    root = Path(dist.locate_file(MATHJAX_PACKAGE_DIR))
    found = []
    for entry in MATHJAX_FILES:
        path = root / entry
        if entry.endswith("/"):
            files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else []
        else:
            files = [path] if path.is_file() else []
        if not files:
            raise InputError(f"has no {entry} (MathJax of {MATHJAX_DISTRIBUTION} "
                             f"{dist.version})", source=str(root))
        found += [(f"{MATHJAX_DIR}/{f.relative_to(root).as_posix()}", f) for f in files]
    m = re.search(r'MathJax\.version\s*=\s*"([^"]+)"', (root / "MathJax.js").read_text(
        encoding="utf-8", errors="replace"))
    return found, (m.group(1) if m else f"? ({MATHJAX_DISTRIBUTION} {dist.version})")


# --------------------------------------------------------------------------- build

def _modes() -> tuple[int, int]:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask, 0o777 & ~mask


def _replace_dir(tmp: Path, out: Path) -> None:
    """Rename ``tmp`` over ``out`` (the old book moves aside first, then is deleted)."""
    if not (out.exists() or out.is_symlink()):
        os.replace(tmp, out)
        return
    aside = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
    os.replace(out, aside / out.name)
    try:
        os.replace(tmp, out)
    except BaseException:
        os.replace(aside / out.name, out)
        raise
    finally:
        shutil.rmtree(aside, ignore_errors=True)


def build_book(notebooks_dir="results/notebooks", out="results/book", data_dir="data") -> dict:
    """Render the executed chapter notebooks into a static HTML book.

    Parameters
    ----------
    notebooks_dir : path-like
        Directory of the executed chapter notebooks ``NN_*.ipynb`` (other files ignored).
    out : path-like
        The book's directory; replaced as a whole, atomically.
    data_dir : path-like
        The study's data directory (``published/``, ``synthetic/``, ``synthetic_cycles/``),
        read for the provenance page.

    Returns
    -------
    dict
        ``book`` (the directory), ``pages`` (names of the pages and the stylesheet),
        ``chapters`` (number, title, page, notebook of each) and ``mathjax``: None if no
        page has equations, else its ``version``, ``directory`` (in the book), number of
        ``files`` (the configuration included) and the ``pages`` that load it.

    Raises
    ------
    InputError
        Missing notebook directory, no chapter notebook, an unreadable or unexecuted
        notebook, no published tables, a page that would load a network resource, MathJax
        missing (jupyter-server-mathjax) while a page has equations, or ``out`` being a
        file. Nothing is written then; an existing book is left as it was.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a directory", source=str(out))
    paths = find_chapters(notebooks_dir)
    chapters, css = _render_chapters(paths)
    entries = provenance_entries(data_dir)
    files = _pages(chapters, entries, css)
    script = f'<script async src="{_e(MATHJAX_SCRIPT)}">'
    math_pages = sorted(name for name, text in files.items() if script in text)
    # MathJax only if a page has equations (2.2 MB a book without them does not need).
    mathjax, version = _mathjax_sources() if math_pages else ([], None)
    if mathjax:
        files[f"{MATHJAX_DIR}/config/trunkdyn.js"] = MATHJAX_CONFIG

    file_mode, dir_mode = _modes()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        for name, text in sorted(files.items()):
            p = tmp / name
            p.parent.mkdir(parents=True, exist_ok=True)
            with open(p, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
            p.chmod(file_mode)
        for name, src in mathjax:
            p = tmp / name
            p.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, p)
            p.chmod(file_mode)
        for d in sorted({p for p in tmp.rglob("*") if p.is_dir()} | {tmp}):
            d.chmod(dir_mode)
        _replace_dir(tmp, out)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            shutil.rmtree(tmp)
        raise
    return {"book": str(out), "pages": sorted(n for n in files if "/" not in n),
            "chapters": [{"number": ch.number, "title": ch.title, "page": ch.page,
                          "notebook": str(ch.notebook)} for ch in chapters],
            "mathjax": ({"version": version, "directory": MATHJAX_DIR,
                         "files": len(mathjax) + 1, "pages": math_pages}
                        if mathjax else None)}
