"""trunkdyn.book: the static HTML book of the executed chapters, checked as files and in a
real headless Chromium (Debian's chromium + chromium-driver, driven by selenium)."""

from __future__ import annotations

import base64
import hashlib
import importlib.metadata
import os
import re
import shutil
import struct
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from trunkdyn import book as bk
from trunkdyn.errors import InputError
from trunkdyn.notebook import run_notebook

from .conftest import ROOT

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--window-size=1280,1400")

TITLES = {"01_intro": "Chapter 1 — A tiny introduction",
          "02_figures": "Chapter 2 — A tiny figure and a table"}


# --------------------------------------------------------------------------- fixtures

def _notebook(path: Path, cells) -> Path:
    nb = new_notebook()
    nb.cells = cells
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, path)
    return path


def _tiny_sources(src: Path) -> list[Path]:
    src.mkdir()
    one = _notebook(src / "01_intro.ipynb", [
        new_markdown_cell(f"# {TITLES['01_intro']}\n\nSee [the figure](02_figures.ipynb#Section-B) "
                          "and [its rendering](../html/02_figures.html)."),
        new_markdown_cell("## Section A\n\nA table:"),
        new_code_cell("import pandas as pd\npd.DataFrame({'subject': [1, 2], 'lambda_max': [1.5, 1.6]})"),
    ])
    two = _notebook(src / "02_figures.ipynb", [
        new_markdown_cell(f"# {TITLES['02_figures']}\n\nWith $\\lambda_{{max}} = x^2$."),
        new_markdown_cell("## Section B"),
        new_code_cell(
            "import matplotlib.pyplot as plt\n"
            "from trunkdyn.notebook import setup_figures, show_figure\n"
            "setup_figures()\n"
            "fig, ax = plt.subplots(figsize=(3, 2))\n"
            "ax.plot([0, 1, 2], [0, 1, 0])\n"
            "show_figure(fig)"),
        new_code_cell("import pandas as pd\npd.DataFrame({'a': [1, 2], 'b': [3, 4]})"),
    ])
    return [one, two]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Two tiny executed chapter notebooks, a data directory, and the book built from them."""
    from trunkdyn.config import Synth
    from trunkdyn.synth import write_cohort

    tmp = tmp_path_factory.mktemp("book")
    nbdir = tmp / "notebooks"
    nbdir.mkdir()
    for src in _tiny_sources(tmp / "src"):
        run_notebook(src, nbdir / src.name)
    (nbdir / "notes.txt").write_text("not a chapter\n")
    _notebook(nbdir / "scratch.ipynb", [new_markdown_cell("# not a chapter")])
    data = tmp / "data"
    shutil.copytree(ROOT / "data" / "published", data / "published")
    write_cohort(data / "synthetic", Synth(), subjects=[1],
                 trials=[("before", "symmetric", "free", 1)])
    out = tmp / "out" / "book"
    info = bk.build_book(nbdir, out, data_dir=data)
    return {"tmp": tmp, "notebooks": nbdir, "data": data, "book": out, "info": info}


class _Tags(HTMLParser):
    """(tag, attributes) of every start tag, and the text of each <a>."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def _tags(path: Path) -> list[tuple[str, dict]]:
    p = _Tags()
    p.feed(path.read_text(encoding="utf-8"))
    return p.tags


def _nav_links(path: Path) -> dict[str, str]:
    return {a["rel"]: a["href"] for t, a in _tags(path) if t == "a" and "rel" in a}


# --------------------------------------------------------------------------- files

def test_contents_lists_every_chapter_in_order(tiny):
    index = tiny["book"] / "index.html"
    toc = index.read_text(encoding="utf-8").split('<ol class="toc">')[1].split("</ol>")[0]
    p = _Tags()
    p.feed(toc)
    hrefs = [a["href"] for t, a in p.tags if t == "a" and "href" in a]
    chapters = [h for h in hrefs if "#" not in h and h.endswith(".html") and h[:2].isdigit()]
    assert chapters == ["01_intro.html", "02_figures.html"]   # scratch.ipynb is no chapter
    assert "provenance.html" in hrefs
    assert "02_figures.html#Section-B" in hrefs and "01_intro.html#Section-A" in hrefs
    text = index.read_text(encoding="utf-8")
    for title in TITLES.values():
        assert f">{title}</a>" in text
    assert [c["title"] for c in tiny["info"]["chapters"]] == list(TITLES.values())
    assert sorted(p.name for p in tiny["book"].iterdir()) == sorted(tiny["info"]["pages"]) == [
        "01_intro.html", "02_figures.html", "book.css", "index.html", "provenance.html"]


def test_navigation_bar_contents_previous_next(tiny):
    b = tiny["book"]
    assert _nav_links(b / "index.html") == {"contents": "index.html", "next": "01_intro.html"}
    assert _nav_links(b / "01_intro.html") == {"contents": "index.html", "prev": "index.html",
                                               "next": "02_figures.html"}
    assert _nav_links(b / "02_figures.html") == {"contents": "index.html", "prev": "01_intro.html",
                                                 "next": "provenance.html"}
    assert _nav_links(b / "provenance.html") == {"contents": "index.html", "prev": "02_figures.html"}
    assert "<title>Chapter 2 — A tiny figure and a table</title>" in (b / "02_figures.html").read_text()


def test_chapter_pages_carry_figures_tables_and_book_links(tiny):
    two = (tiny["book"] / "02_figures.html").read_text(encoding="utf-8")
    imgs = re.findall(r'<img [^>]*src="data:image/png;base64,([^"]+)"', two)
    assert len(imgs) == 1
    png = base64.b64decode(imgs[0])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", png[16:24])
    assert width > 100 and height > 50
    assert two.count('<table border="1" class="dataframe">') == 1
    assert "$\\lambda_{max} = x^2$" in two                     # math stays LaTeX
    one = (tiny["book"] / "01_intro.html").read_text(encoding="utf-8")
    assert 'href="02_figures.html#Section-B"' in one           # notebook link → book page
    assert 'href="02_figures.html"' in one                     # html rendering → book page
    assert "ipynb" not in "".join(re.findall(r'href="[^"]*"', one))
    assert '<td class="num">1.6</td>' in one and '<td class="num">2</td>' in one  # numbers
    assert '<th>lambda_max</th>' in one


def test_provenance_lists_every_published_table_package_and_synthetic_data(tiny):
    text = (tiny["book"] / "provenance.html").read_text(encoding="utf-8")
    published = sorted((ROOT / "data" / "published").glob("*.csv"))
    assert len(published) >= 11
    rows = re.findall(r'<tr id="published-([^"]+)">(.*?)</tr>', text, re.S)
    assert [name for name, _ in rows] == [p.name for p in published]
    for (name, row), path in zip(rows, published):
        assert f"data/published/{name}" in row
        assert hashlib.sha256(path.read_bytes()).hexdigest() in row
        first = path.read_text(encoding="utf-8").splitlines()[0].lstrip("# ")
        ref = re.search(r"Table \d+\.\d+|Appendix [A-Z]|Chapter \d", first).group(0)
        assert ref in row, (name, ref)
    t62 = dict(rows)["table_6_2.csv"]
    assert "Table 6.2" in t62 and "max_trunk_angle_deg" in t62
    assert "Table 3.2" in dict(rows)["table_3_2.csv"]
    # package geometry: the installed myo-sim and its MyoTorso files
    assert f"<dd>{importlib.metadata.version('myo-sim')}</dd>" in text
    assert "myo_sim/models/torso/assets/myotorso_muscle.xml" in text
    # SYNTHETIC data: the cohort is present (one trial + truth.csv? only the trial here)
    n_files = sum(1 for p in (tiny["data"] / "synthetic").rglob("*") if p.is_file())
    cohort = text.split("cohort (data/synthetic)")[1].split("<h2")[0]
    assert f"<dt>files</dt><dd>{n_files}</dd>" in cohort
    assert "SYNTHETIC DATA generated by trunkdyn.synth" in cohort
    cycles = text.split("cycles (data/synthetic_cycles)")[1].split("<h2")[0]
    assert "is not present in this build" in cycles and "model_cycles" in cycles
    assert text.count('<span class="synthetic">SYNTHETIC</span>') >= 4
    # chapters: source notebook and digest of the executed notebook
    for nb in sorted(tiny["notebooks"].glob("0*.ipynb")):
        assert hashlib.sha256(nb.read_bytes()).hexdigest() in text


def test_no_page_loads_anything_from_the_network(tiny):
    pages = sorted(tiny["book"].glob("*.html"))
    assert len(pages) == 4
    for page in pages:
        for tag, attrs in _tags(page):
            if tag == "script":
                assert "src" not in attrs, page.name
            if tag == "link":
                href = attrs["href"]
                assert not urlparse(href).scheme and not href.startswith("//"), href
                assert (tiny["book"] / href).is_file(), href
            for key in ("src", "href"):
                if tag in ("img", "iframe", "source", "embed") and key in attrs:
                    assert urlparse(attrs[key]).scheme in ("", "data"), attrs[key]
    for bad in ('<script src="https://cdn.example.org/require.js"></script>',
                "<link rel='stylesheet' href='//cdn.example.org/x.css'>",
                '<img alt="x" src="http://example.org/x.png">'):
        with pytest.raises(InputError, match="network"):
            bk.check_offline(f"<html>{bad}</html>", "page.html")
    bk.check_offline('<a href="https://example.org">a link is not a load</a>', "page.html")


def _files(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def test_rebuild_is_byte_identical_and_replaces_the_book(tiny):
    first = _files(tiny["book"])
    other = tiny["tmp"] / "elsewhere" / "book2"
    bk.build_book(tiny["notebooks"], other, data_dir=tiny["data"])
    assert _files(other) == first                                # other path, same bytes
    (tiny["book"] / "stale.html").write_text("left over")
    bk.build_book(tiny["notebooks"], tiny["book"], data_dir=tiny["data"])
    assert _files(tiny["book"]) == first                         # stale file gone
    assert sorted(p.name for p in tiny["book"].parent.iterdir()) == ["book"]  # no temp dirs


def test_missing_or_empty_notebooks_dir_is_an_input_error(tmp_path, cli):
    out = tmp_path / "results" / "book"
    with pytest.raises(InputError, match="no such directory"):
        bk.build_book(tmp_path / "nope", out, data_dir=ROOT / "data")
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "README.md").write_text("no notebooks\n")
    with pytest.raises(InputError, match="no executed chapter notebook"):
        bk.build_book(empty, out, data_dir=ROOT / "data")
    assert not (tmp_path / "results").exists()
    r = cli("book", "--notebooks", tmp_path / "nope", "--out", out, "--data", ROOT / "data")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "nope: no such directory" in r.stderr
    assert not (tmp_path / "results").exists()


def test_failed_or_interrupted_build_keeps_the_previous_book(tiny, tmp_path, monkeypatch):
    nbdir = tmp_path / "notebooks"
    shutil.copytree(tiny["notebooks"], nbdir)
    out = tmp_path / "book"
    bk.build_book(nbdir, out, data_dir=tiny["data"])
    before = _files(out)
    unexecuted = nbdir / "03_unrun.ipynb"
    _notebook(unexecuted, [new_markdown_cell("# Chapter 3"), new_code_cell("1 + 1")])
    with pytest.raises(InputError, match="03_unrun.ipynb: has not been executed"):
        bk.build_book(nbdir, out, data_dir=tiny["data"])
    unexecuted.unlink()
    (nbdir / "04_broken.ipynb").write_text("{not json")
    with pytest.raises(InputError, match="04_broken.ipynb: is not a readable"):
        bk.build_book(nbdir, out, data_dir=tiny["data"])
    (nbdir / "04_broken.ipynb").unlink()

    def interrupted(tmp, target):
        raise KeyboardInterrupt

    monkeypatch.setattr(bk, "_replace_dir", interrupted)
    with pytest.raises(KeyboardInterrupt):
        bk.build_book(nbdir, out, data_dir=tiny["data"])
    assert _files(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["book", "notebooks"]


def test_cli_book_json(tiny, cli, tmp_path):
    import json

    out = tmp_path / "book"
    r = cli("book", "--notebooks", tiny["notebooks"], "--out", out, "--data", tiny["data"], "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert [c["page"] for c in info["chapters"]] == ["01_intro.html", "02_figures.html"]
    assert info["mathjax"] is False and info["book"] == str(out)
    assert _files(out) == _files(tiny["book"])


# --------------------------------------------------------------------------- browser

def _browser_paths() -> tuple[str, str]:
    chromium = shutil.which("chromium") or ("/usr/bin/chromium" if os.path.exists("/usr/bin/chromium") else None)
    driver = shutil.which("chromedriver") or ("/usr/bin/chromedriver" if os.path.exists("/usr/bin/chromedriver") else None)
    if not (chromium and driver):
        pytest.fail("the browser test of the book needs Debian's chromium and chromium-driver "
                    "(/usr/bin/chromium, /usr/bin/chromedriver): apt-get install -y chromium "
                    "chromium-driver (tools/setup.sh installs them when run as root)")
    return chromium, driver


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium under selenium, with a fresh profile and no network services."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError as exc:
        pytest.fail(f"selenium is needed for the browser test of the book ({exc}); "
                    "install the environment: bash tools/setup.sh")
    chromium, driver_path = _browser_paths()
    profile = tempfile.mkdtemp(prefix="trunkdyn-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(options=options, service=Service(driver_path))
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


_PAGE_STATE = """
const abs = u => /^(https?:)?\\/\\//i.test(u || '');
return {
  ready: document.readyState,
  main: !!document.querySelector('main'),
  title: document.title,
  images: Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.src.slice(0, 30)]),
  links: Array.from(document.querySelectorAll('a[href]')).map(a => a.href),
  remote: Array.from(document.querySelectorAll('script[src], link[href], img[src], iframe[src]'))
            .map(e => e.getAttribute('src') || e.getAttribute('href')).filter(abs),
  scripts: document.querySelectorAll('script[src]').length,
};
"""


def _check_in_browser(driver, book: Path) -> dict:
    """Open every page of ``book``; check loads, images, links; return what was seen."""
    book = book.resolve()
    pages = sorted(book.glob("*.html"))
    fragments: dict[Path, set[str]] = {}
    seen = {"pages": 0, "images": 0, "internal_links": 0}
    for page in pages:
        driver.get(page.as_uri())
        state = driver.execute_script(_PAGE_STATE)
        assert state["ready"] == "complete" and state["main"], page.name
        assert state["title"] and state["title"] != page.name, page.name   # not an error page
        assert state["remote"] == [] and state["scripts"] == 0, (page.name, state["remote"])
        for complete, width, src in state["images"]:
            assert complete and width > 0, (page.name, src)
        seen["images"] += len(state["images"])
        for href in state["links"]:
            url, frag = urldefrag(href)
            parsed = urlparse(url)
            if parsed.scheme != "file":
                continue                                   # a citation's web address: not loaded
            target = Path(unquote(parsed.path))
            assert target.is_file() and target.parent == book, (page.name, href)
            seen["internal_links"] += 1
            if frag:
                fragments.setdefault(target, set()).add(frag)
        seen["pages"] += 1
    for target, frags in sorted(fragments.items()):
        driver.get(target.as_uri())
        # HTML's "indicated part of the document": the id equal to the fragment as written,
        # else to its percent-decoding.
        missing = driver.execute_script(
            "return arguments[0].filter(f => !(document.getElementById(f) || "
            "document.getElementById(decodeURIComponent(f))));", sorted(frags))
        assert missing == [], (target.name, missing)
    return seen


def _screenshot(driver, page: Path, path: Path) -> bytes:
    from PIL import Image

    driver.get(page.resolve().as_uri())
    png = driver.get_screenshot_as_png()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(png)
    img = Image.open(path).convert("L")
    lo, hi = img.getextrema()
    assert img.size[0] >= 800 and hi - lo > 100, "the screenshot is blank"
    return png


def test_tiny_book_in_headless_chromium(tiny, browser, tmp_path):
    seen = _check_in_browser(browser, tiny["book"])
    assert seen["pages"] == 4
    assert seen["images"] == 1                                  # the one matplotlib figure
    assert seen["internal_links"] >= 4 * 3 + 5                  # nav bars + contents + links
    _screenshot(browser, tiny["book"] / "02_figures.html", tmp_path / "book.png")


def _figure_outputs(nb_path: Path) -> int:
    nb = nbformat.read(nb_path, as_version=4)
    return sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
               if "image/png" in o.get("data", {}))


@pytest.mark.slow
def test_full_book_in_headless_chromium(browser, tmp_path):
    """The book of the study's executed notebooks (results/notebooks, from `dvc repro`)."""
    notebooks = ROOT / "results" / "notebooks"
    chapters = bk.find_chapters(notebooks)
    assert len(chapters) >= 5
    out = tmp_path / "book"
    info = bk.build_book(notebooks, out, data_dir=ROOT / "data")
    assert [c["page"] for c in info["chapters"]] == [f"{p.stem}.html" for p in chapters]
    seen = _check_in_browser(browser, out)
    assert seen["pages"] == len(chapters) + 2
    assert seen["images"] >= sum(_figure_outputs(p) for p in chapters) > 0
    _screenshot(browser, out / "index.html", ROOT / "results" / "book_screenshot.png")
