"""The book's pages: the shell of every page (navigation, stylesheet), the contents and
provenance pages, and the check that no page loads anything from the network."""

from __future__ import annotations

import html
import re

from ..errors import InputError
from .chapters import CODE_SHOWN_LINES, Chapter
from .mathjax import MATHJAX_SCRIPT, has_math
from .provenance import _sha256
#: Name of the contents page, the provenance page and the stylesheet.
INDEX_PAGE = "index.html"
PROVENANCE_PAGE = "provenance.html"
STYLESHEET = "book.css"
BOOK_TITLE = "trunkdyn — the dissertation as an executed book"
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
    from .. import __version__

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
