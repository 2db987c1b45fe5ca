"""Stage ``book``: the executed chapter notebooks as a static, offline HTML book
(:func:`trunkdyn.book.build_book`)."""

from __future__ import annotations

__all__ = ["book"]


def book(notebooks_dir, out_dir, data_dir) -> dict:
    """Render ``notebooks_dir``'s executed chapters into ``out_dir`` (replaced atomically),
    with the provenance of ``data_dir``."""
    from ..book import build_book

    return build_book(notebooks_dir, out_dir, data_dir=data_dir)
