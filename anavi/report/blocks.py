"""The report's building blocks: headings, paragraphs, bullet lists, tables, figures and code, and
:func:`table`, which formats the cells of a table from rows of numbers (``anavi.evaluation.metrics.fmt``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from anavi.evaluation.metrics import fmt

__all__ = ["Block", "Bullets", "Code", "Figure", "Heading", "Para", "Table", "table"]


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Para:
    """A paragraph; ``**bold**`` and ```code``` are the only inline markup."""

    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    """A table of formatted cells; ``numeric`` columns are right-aligned."""

    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    numeric: tuple[bool, ...]
    caption: str = ""


@dataclass(frozen=True)
class Figure:
    """A PNG figure written as ``figures/<name>`` beside ``report.md`` and embedded in ``report.html``."""

    name: str
    caption: str
    png: bytes = field(repr=False)


@dataclass(frozen=True)
class Code:
    text: str
    lang: str = ""


Block = Heading | Para | Bullets | Table | Figure | Code


def table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str], headers: Sequence[str] | None = None,
          caption: str = "") -> Table:
    """A :class:`Table` of ``rows`` (cells by :func:`fmt` keyed on the column name)."""
    heads = tuple(headers) if headers is not None else tuple(columns)
    cells = tuple(tuple(fmt(r.get(c), c) for c in columns) for r in rows)
    numeric = tuple(bool(rows) and all(_numeric(r.get(c)) for r in rows) for c in columns)
    return Table(heads, cells, numeric, caption)


def _numeric(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
