"""Rooms a newcomer can hold in their head: no module of ``anavi/`` or ``flows/`` is over 600 lines
(``docs/ARCHITECTURE.md``; split a growing module along its responsibilities, as ``anavi/config/`` and
``anavi/report/`` are)."""

from __future__ import annotations

from tests.code_deps import ROOT

MAX_LINES = 600


def test_no_module_is_over_600_lines():
    sizes = {str(p.relative_to(ROOT)): len(p.read_text().splitlines())
             for folder in ("anavi", "flows") for p in (ROOT / folder).rglob("*.py")}
    assert len(sizes) > 50  # the tree was found
    big = {path: n for path, n in sizes.items() if n > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"
