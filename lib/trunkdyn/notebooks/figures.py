"""Figures of the chapter notebooks, drawn in the kernel: deterministic PNGs with captions.

Figures. The notebooks call :func:`setup_figures` once and draw every figure with
:func:`show_figure`: matplotlib's Agg backend, a fixed ``svg.hashsalt`` and PNGs written
without the ``Software`` metadata chunk, displayed as image outputs. Nothing in a PNG then
depends on the run (Agg rendering is deterministic). The kernel is started with
``MPLBACKEND=Agg`` and ``PYTHONHASHSEED=0`` as well, so notebooks that do not call
:func:`setup_figures` still never open a GUI and iterate over sets in a fixed order.

Captions. ``show_figure(fig, caption=...)`` stores the caption in the metadata of the
image output (``metadata["trunkdyn"]["caption"]``) and displays it a second time, as a
Markdown output marked ``metadata["trunkdyn"]["role"] == "caption"``, so that JupyterLab
shows it under the figure. The HTML of :func:`to_html` and the book
(:mod:`trunkdyn.book`) render the image as ``<figure>`` with the caption as its
``<figcaption>`` and leave the Markdown copy out. A caption begins with its label
(:data:`CAPTION_LABEL`):

- ``Figure 3.3.`` — the notebook figure reproduces the dissertation's Figure 3.3;
  ``Figures 6.12 and 6.13.`` — one notebook figure holds two of the dissertation's;
- ``Figure 3.A (compendium; not in the dissertation).`` — a figure the compendium adds:
  the chapter (the notebook's number) and a letter, A, B, … in order of appearance in that
  notebook.
"""

from __future__ import annotations

import io
import re

__all__ = ["setup_figures", "show_figure", "show_animation", "animation_html", "figure_png",
           "caption_markdown", "figure_caption", "CAPTION_LABEL", "METADATA_KEY",
           "figure_template_blocks", "SVG_HASHSALT", "FIGURE_DPI"]

#: Salt of the ids matplotlib writes into SVG files (random per process otherwise).
SVG_HASHSALT = "trunkdyn"
#: Resolution of the figures displayed by :func:`show_figure`, dots per inch.
FIGURE_DPI = 100

#: Key of the compendium's entries in the metadata of an output.
METADATA_KEY = "trunkdyn"

#: The label a figure caption begins with (see the module docstring): the dissertation's
#: number(s), or the chapter and a letter for a figure of the compendium's own; then a full
#: stop and the caption's text.
CAPTION_LABEL = re.compile(
    r"(?P<label>Figure \d+\.\d+"
    r"|Figures \d+\.\d+(?:, \d+\.\d+)* and \d+\.\d+"
    r"|Figure \d+\.[A-Z] \(compendium; not in the dissertation\))\.(?=\s+\S)")

def figure_template_blocks(image_class: str) -> str:
    """Jinja blocks shared by the HTML of :func:`to_html` and the book.

    An image output with a caption (:func:`show_figure`) becomes ``<figure>`` with the
    image (alt text: the caption's label) and a ``<figcaption>``; the Markdown copy of the
    caption (for JupyterLab) is left out. For a template that extends nbconvert's ``lab`` or
    ``basic`` template; ``image_class`` is the class of the image's ``<div>`` there. The
    exporter needs the filter ``trunkdyn_caption`` (:func:`caption_markdown`).
    """
    key = METADATA_KEY
    return """
{% block output %}
{%- if output.get('metadata', {}).get('""" + key + """', {}).get('role') != 'caption' -%}
{{ super() }}
{%- endif -%}
{% endblock output %}
{% block data_png %}
{%- set fig_caption = output.get('metadata', {}).get('""" + key + """', {}).get('caption') -%}
{%- if fig_caption -%}
<figure class="trunkdyn-figure">
""" + f'<div class="{image_class} {{{{ extra_class }}}}">' + """
<img src="data:image/png;base64,{{ output.data['image/png'] | escape_html }}" alt="{{ (output | get_metadata('alt', 'image/png') or '') | escape_html }}">
</div>
<figcaption>{{ fig_caption | trunkdyn_caption | markdown2html }}</figcaption>
</figure>
{%- else -%}
{{ super() }}
{%- endif -%}
{% endblock data_png %}
"""


def setup_figures(dpi: int = FIGURE_DPI) -> None:
    """Make matplotlib deterministic and GUI-free for a notebook (call once, first).

    Selects the Agg backend, fixes ``svg.hashsalt`` and the figure resolution, and turns
    on constrained layout (titles and labels of multi-panel figures do not overlap).
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    matplotlib.rcParams["svg.hashsalt"] = SVG_HASHSALT
    matplotlib.rcParams["figure.dpi"] = dpi
    matplotlib.rcParams["savefig.dpi"] = dpi
    matplotlib.rcParams["figure.constrained_layout.use"] = True


def figure_png(fig, *, dpi: int | None = None) -> bytes:
    """PNG bytes of a matplotlib figure without run-dependent metadata."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi or fig.dpi, bbox_inches="tight",
                metadata={"Software": None})
    return buf.getvalue()


def caption_markdown(caption: str) -> str:
    """``caption`` as Markdown with its label in bold (``**Figure 2.1.** Lorenz …``)."""
    m = CAPTION_LABEL.match(caption)
    if not m:
        return caption
    return f"**{m.group(0)}**{caption[m.end():]}"


def figure_caption(output) -> str | None:
    """The caption stored with an image output by :func:`show_figure` (None: none)."""
    return (output.get("metadata") or {}).get(METADATA_KEY, {}).get("caption")


def show_figure(fig, caption: str | None = None, *, dpi: int | None = None,
                close: bool = True) -> None:
    """Display ``fig`` as a deterministic PNG output (and close it), with its caption.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    caption : str, optional
        Markdown (``$...$`` for math), beginning with its label (:data:`CAPTION_LABEL`):
        ``"Figure 2.1. Lorenz attractor …"`` for a figure of the dissertation, ``"Figure
        3.A (compendium; not in the dissertation). …"`` for one of the compendium's own.
        Stored in the image output's metadata and shown under it (a Markdown output for
        JupyterLab; ``<figcaption>`` in the HTML and the book). Every figure of the
        chapter notebooks has one (tests/test_book.py checks their sources).
    dpi : int, optional
        Resolution of the PNG (default: the figure's).
    close : bool
        Close the figure after rendering it (default True: notebooks draw many).

    Raises
    ------
    ValueError
        A caption that does not begin with a label of the scheme (checked here so that a
        notebook cannot number a figure another way).
    """
    from IPython.display import Image, Markdown, display

    if caption is not None:
        caption = str(caption).strip()
        if not CAPTION_LABEL.match(caption):
            raise ValueError(
                f"figure caption {caption[:60]!r} does not begin with a label such as "
                "'Figure 3.3. ', 'Figures 6.12 and 6.13. ' or 'Figure 3.A (compendium; not in "
                "the dissertation). '")
    data = figure_png(fig, dpi=dpi)
    if close:
        import matplotlib.pyplot as plt

        plt.close(fig)
    if caption is None:
        display(Image(data=data, format="png"))
        return
    # alt: the label only (the <figcaption> next to the image holds the text).
    label = CAPTION_LABEL.match(caption).group("label")
    display(Image(data=data, format="png"),
            metadata={METADATA_KEY: {"caption": caption}, "image/png": {"alt": label}})
    display(Markdown(caption_markdown(caption)), metadata={METADATA_KEY: {"role": "caption"}})


#: The player buttons' Font Awesome icons (which matplotlib's player loads from a CDN) as
#: characters, so the page loads nothing.
_PLAYER_ICONS = {"fa fa-minus": "\u2212", "fa fa-fast-backward": "\u23ee",
                 "fa fa-step-backward": "\u25c1", "fa fa-play fa-flip-horizontal": "\u25c0",
                 "fa fa-pause": "\u275a\u275a", "fa fa-play": "\u25b6",
                 "fa fa-step-forward": "\u25b7", "fa fa-fast-forward": "\u23ed",
                 "fa fa-plus": "+"}


def animation_html(anim) -> str:
    """The offline HTML player of a matplotlib animation (``to_jshtml``: the frames
    embedded as PNG data, inline script only): the stylesheet it loads from a CDN left out
    (its button icons as characters), and matplotlib's random element id replaced by a
    digest of the rest, so the same animation gives the same bytes."""
    import hashlib

    html = re.sub(r"<link\b[^>]*font-awesome[^>]*>\s*", "", anim.to_jshtml())

    def icon(m):
        if m.group(1) not in _PLAYER_ICONS:
            raise ValueError(f"the animation player has an unknown icon {m.group(1)!r}")
        return _PLAYER_ICONS[m.group(1)]

    html = re.sub(r'<i class="(fa [^"]+)"></i>', icon, html)
    m = re.search(r"_anim_img([0-9a-f]{32})", html)
    if m is None:
        return html
    stable = hashlib.sha256(html.replace(m.group(1), "").encode()).hexdigest()[:32]
    return html.replace(m.group(1), stable)


def show_animation(anim, caption: str) -> None:
    """Display an animation as its offline HTML player (:func:`animation_html`) with its
    caption under it, labelled as :func:`show_figure`'s (:data:`CAPTION_LABEL`)."""
    from IPython.display import HTML, Markdown, display

    caption = str(caption).strip()
    if not CAPTION_LABEL.match(caption):
        raise ValueError(f"animation caption {caption[:60]!r} does not begin with a label "
                         "such as 'Figure 8.A (compendium; not in the dissertation). '")
    display(HTML(animation_html(anim)))
    display(Markdown(caption_markdown(caption)))
