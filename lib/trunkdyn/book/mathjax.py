"""The book's local MathJax 2.7: which files of jupyter-server-mathjax it copies, its
configuration, and which pages need it (no script is loaded from the network)."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

from ..errors import InputError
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
# Elements whose text MathJax does not typeset (tex2jax's skipTags).
_NOT_TYPESET = re.compile(r"<(pre|code|script|style|textarea)\b[^>]*>.*?</\1\s*>", re.S | re.I)
# What tex2jax would take for math with the book's delimiters (and environments).
_MATH = re.compile(r"\$\$.+?\$\$|\$[^$]+\$|\\\(.+?\\\)|\\\[.+?\\\]|\\begin\{", re.S)


def has_math(body: str) -> bool:
    """Whether rendered HTML holds something MathJax would typeset (outside code).

    A false positive (a pair of dollar signs in prose) only costs the page a script load.
    """
    return bool(_MATH.search(_NOT_TYPESET.sub(" ", body)))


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
