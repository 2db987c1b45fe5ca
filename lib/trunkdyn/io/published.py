"""The tables transcribed from the dissertation (``data/published/*.csv``).

Each file starts with ``#`` comment lines saying which table or appendix it transcribes
and how; the rest is a CSV with a header. :func:`published_rows` reads one as records.
"""

from __future__ import annotations

import csv
from pathlib import Path

from ..errors import InputError

__all__ = ["PUBLISHED_DIR", "published_path", "published_rows"]

#: The directory of the published tables in the repository.
PUBLISHED_DIR = Path(__file__).resolve().parents[3] / "data" / "published"


def published_path(name: str) -> Path:
    """Path of the published table ``name`` (e.g. ``table_6_1.csv``)."""
    return PUBLISHED_DIR / name


def published_rows(name_or_path) -> list[dict]:
    """The records of a published table (comment lines skipped), values as text."""
    path = Path(name_or_path)
    if not path.is_absolute() and path.parent == Path("."):
        path = published_path(str(name_or_path))
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such published table", source=str(path)) from None
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    return list(csv.DictReader(lines))
