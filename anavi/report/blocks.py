"""The report's building blocks: headings, paragraphs, bullet lists, tables, figures and code, and
:func:`table`, which formats the cells of a table from rows of numbers (``anavi.evaluation.metrics.fmt``).
:class:`Appendix` holds blocks that :func:`anavi.report.build.build_report` moves to the report's appendix;
:func:`long_table` keeps a long table's first rows in the text and the whole table there."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from anavi.evaluation.metrics import fmt

__all__ = ["LONG_ROWS", "Appendix", "Block", "Bullets", "Code", "Figure", "Heading", "Para", "Table",
           "long_table", "table"]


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


@dataclass(frozen=True)
class Appendix:
    """Blocks shown in the report's appendix under ``title`` (``build_report`` moves them to the end)."""

    title: str
    blocks: tuple = ()


Block = Heading | Para | Bullets | Table | Figure | Code | Appendix

#: a table with more rows than this keeps only its first rows in the text (:func:`long_table`)
LONG_ROWS = 12
#: rows of a long table kept in the text
KEPT_ROWS = 5


def long_table(t: Table, title: str, keep: int = KEPT_ROWS, max_rows: int = LONG_ROWS) -> list[Block]:
    """``[t]`` when it has at most ``max_rows`` rows; else its first ``keep`` rows, a line that says where
    the rest is, and an :class:`Appendix` entry ``title`` with the whole table."""
    if len(t.rows) <= max_rows:
        return [t]
    head = Table(t.headers, t.rows[:keep], t.numeric, t.caption)
    return [head, Para(f"The first {keep} of {len(t.rows)} rows; all of them are in the appendix, \"{title}\"."),
            Appendix(title, (t,))]


def table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str], headers: Sequence[str] | None = None,
          caption: str = "") -> Table:
    """A :class:`Table` of ``rows`` (cells by :func:`fmt` keyed on the column name)."""
    heads = tuple(headers) if headers is not None else tuple(columns)
    cells = tuple(tuple(fmt(r.get(c), c) for c in columns) for r in rows)
    numeric = tuple(bool(rows) and all(_numeric(r.get(c)) for r in rows) for c in columns)
    return Table(heads, cells, numeric, caption)


def _numeric(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
