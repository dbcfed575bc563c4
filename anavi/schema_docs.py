"""The column reference of every anavi table, read from the schemas' field metadata (:mod:`anavi.schemas`).

``anavi schema TABLE`` prints one table (:func:`describe_table`), ``anavi schema`` lists them
(:func:`list_tables`), and ``python -m anavi.schema_docs > docs/data.md`` writes the reference of them all
(:func:`markdown`; ``tests/test_schema_docs.py`` holds the committed file to it, so it cannot go stale).
The labels table is shown with the default ``labels`` bands (``anavi.acoustics.labels.PARAMETER_KEYS``).
"""

from __future__ import annotations

import sys

import pyarrow as pa

from anavi.schemas import (
    PARTITIONED,
    RECORDINGS_MANIFEST,
    SCHEMA_VERSION,
    TABLES,
    labels_schema,
    meaning_of,
    unit_of,
)

#: where each table lives and what one row is, in pipeline order
TABLE_INFO: dict[str, tuple[str, str]] = {
    "scenes": ("data/scenes/scenes.parquet", "One row per scene: its mesh, layout and size."),
    "navigability": ("data/poses/navigability.parquet", "One row per scene: its navigability grid."),
    "poses": ("data/poses/samples/", "One row per robot/listener pair sampled on the navigability grid."),
    "rir": ("data/rir/samples/ (label rows), data/rir/checks/ (check rows)",
            "One row per simulated impulse response (IR): a pair's engine call."),
    "labels": ("data/labels/samples/",
               ("One row per pair (and its reciprocal copy): the paper's max-dB label and the acoustic "
                "parameters of its IRs, means over its calls.")),
    "views": ("data/views/samples/", "One row per robot position: the panorama the robot sees there."),
    "map_cells": ("data/maps/cells/",
                  "One row per coarse cell of a test scene's acoustic maps, with the panorama rendered there."),
    "recordings_manifest": ("the manifest CSV (params recordings.manifest)",
                            "One row per real recording, as written by people (a CSV, not a Parquet file)."),
    "recordings": ("data/recordings/recordings.parquet",
                   "One row per manifest row: trim, calibration and levels of the recording."),
    "action_profiles": ("data/recordings/action_profiles.parquet",
                        "One row per robot action: its source level over the takes, at the microphone and at 1 m."),
    "recordings_comparison": ("data/recordings/comparison.parquet",
                              "One row per listener recording with a panorama: measured vs predicted level."),
    "predictions": ("data/evaluate/predictions.parquet",
                    "One row per (held-out sample, model): the prediction next to the label."),
    "listener": ("data/evaluate/listener.parquet",
                 ("One row per (test pair, recorded action, model): the action's dB(A) at the listener, exact "
                  "and predicted.")),
}


def tables() -> dict[str, pa.Schema]:
    """Every documented table by name, in pipeline order (labels with the default bands)."""
    from anavi.acoustics.labels import PARAMETER_KEYS

    known = {**TABLES, "labels": labels_schema(PARAMETER_KEYS), "recordings_manifest": RECORDINGS_MANIFEST}
    return {name: known[name] for name in TABLE_INFO}


def schema_of(name: str) -> pa.Schema:
    """The schema of table ``name``.

    Raises
    ------
    ValueError
        For an unknown name: one line listing the known tables.
    """
    known = tables()
    if name not in known:
        raise ValueError(f"unknown table {name!r} (known: {', '.join(known)})")
    return known[name]


def _rows(schema: pa.Schema) -> list[tuple[str, str, str, str]]:
    """(name, type, unit, meaning) of every field; a nullable field's type ends in ``?``."""
    return [(f.name, f"{f.type}{'?' if f.nullable else ''}", unit_of(f), meaning_of(f)) for f in schema]


def list_tables() -> str:
    """One line per table: its name, where it lives and what one row is."""
    width = max(map(len, TABLE_INFO))
    lines = [f"{name:<{width}}  {where}: {what}" for name, (where, what) in TABLE_INFO.items()]
    return "\n".join([*lines, "", "anavi schema TABLE prints a table's columns with their type, unit and meaning."])


def describe_table(name: str) -> str:
    """Every column of table ``name``: name, Arrow type (``?``: may be null), unit and meaning, one per line.

    Raises
    ------
    ValueError
        For an unknown name (one line listing the known tables).
    """
    schema = schema_of(name)
    where, what = TABLE_INFO[name]
    rows = [("column", "type", "unit", "meaning"), *_rows(schema)]
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    head = [f"{name}: {what}", f"  in {where} (schema version {SCHEMA_VERSION})"]
    if name in PARTITIONED:
        head.append(f"  hive-partitioned by {', '.join(PARTITIONED[name])} (in the folder names, not the files)")
    body = [f"  {r[0]:<{w[0]}}  {r[1]:<{w[1]}}  {r[2]:<{w[2]}}  {r[3]}" for r in rows]
    return "\n".join([*head, "", *body])


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


_INTRO = """# anavi's data tables

<!-- Generated by `python -m anavi.schema_docs > docs/data.md` from the schemas in anavi/schemas.py;
     do not edit by hand (tests/test_schema_docs.py fails when this file and the schemas differ). -->

Every Parquet file anavi writes holds one table of `anavi/schemas.py` (schema version {version}).  Each
column carries its unit and meaning in the file itself, as Arrow field metadata:

```python
import pyarrow.parquet as pq
field = pq.read_schema("data/scenes/scenes.parquet").field("floor_area_m2")
field.metadata  # {{b'unit': b'm2', b'description': b'Floor area of the rooms.'}}
```

and `anavi schema TABLE` prints a table's columns (`anavi schema` lists the tables).  The file metadata
also holds the table name (`anavi.table`), the schema version, the anavi version and the params block that
produced it (`anavi.params`, JSON).

Units: SI symbols (m, s, Hz, m2, m/s, deg); `dB` is a level or level difference whose reference the meaning
gives, `dB SPL` is re 20 uPa, `dBFS` re digital full scale; `1` marks a dimensionless number, `count` a count
and `-` text, identifiers, flags and encoded bytes.  A type ending in `?` may be null.  Coordinates are
metres in the scene frame (right-handed, z up); directions are degrees counter-clockwise from the scene's +x
axis.  Hive-partitioned tables keep `split` and `scene_id` in their folder names
(`split=train/scene_id=home_0001/part-0.parquet`), and readers restore them as columns.  The labels table
is shown with the default octave bands of the `labels` params block; other bands give other `band_*` and
`gain_db_*` columns of the same meaning.
"""


def markdown() -> str:
    """``docs/data.md``: every table with where it lives and each column's type, unit and meaning."""
    out = [_INTRO.format(version=SCHEMA_VERSION)]
    for name, schema in tables().items():
        where, what = TABLE_INFO[name]
        out.append(f"## {name}\n\n{what}  \nWhere: `{where}`"
                   + (f", hive-partitioned by {', '.join(PARTITIONED[name])}" if name in PARTITIONED else "")
                   + "\n\n| column | type | unit | meaning |\n|---|---|---|---|")
        out.append("\n".join(f"| `{n}` | {_cell(t)} | {_cell(u)} | {_cell(m)} |" for n, t, u, m in _rows(schema)))
        out.append("")
    return "\n".join(out)


def main() -> int:
    """``python -m anavi.schema_docs``: the markdown reference on stdout."""
    sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
