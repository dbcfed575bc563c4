"""What the documentation states, read back for the tests that check it against the code and a run."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: A row of the Data table of docs/ARCHITECTURE.md: (folder, paths).
ROW = re.compile(r"^\| `(data/[^`]+)` \| (.*) \|$")


def data_table() -> list[tuple[str, list[str]]]:
    """(folder pattern, path patterns relative to it) per row of the Data table; ``<name>`` becomes ``*``."""
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    section = text[text.index("## Data"):]
    rows = []
    for line in section.splitlines():
        m = ROW.match(line)
        if m:
            paths = [t for t in re.findall(r"`([^`]+)`", m.group(2)) if " " not in t]  # `dvc plots` is no path
            rows.append((re.sub(r"<[^>]+>", "*", m.group(1)), [re.sub(r"<[^>]+>", "*", p) for p in paths]))
    return rows
