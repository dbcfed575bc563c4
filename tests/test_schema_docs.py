"""Self-describing data: every column of every table has a unit and a meaning, the written files carry them,
``docs/data.md`` is the generated reference, and ``anavi schema`` prints it."""

from __future__ import annotations

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from anavi import schemas
from anavi.acoustics.labels import PARAMETER_KEYS, parameter_keys
from anavi.cli import main
from anavi.config import LabelsParams
from anavi.io import write_partition, write_table
from anavi.schema_docs import TABLE_INFO, markdown, tables
from tests.code_deps import ROOT


def test_every_field_of_every_table_has_a_unit_and_a_meaning():
    every = {**tables(), "labels (other bands)": schemas.labels_schema(parameter_keys(
        LabelsParams(octave_bands_hz=[31.5, 63.0], gain_bands_hz=[31.5, 16000.0])))}
    missing = [f"{name}.{f.name}" for name, s in every.items() for f in s
               if not schemas.unit_of(f) or not schemas.meaning_of(f).strip()]
    assert not missing, f"fields without a unit or meaning: {missing}"
    assert set(schemas.TABLES) | {"labels", "recordings_manifest"} == set(tables()) == set(TABLE_INFO)
    for name, s in tables().items():
        assert name == "recordings_manifest" or schemas.table_name(s) == name
        for f in s:
            meaning = schemas.meaning_of(f)
            assert meaning.endswith(".") and "\n" not in meaning, (name, f.name, meaning)


def test_a_labels_key_without_a_meaning_is_refused():
    with pytest.raises(ValueError, match="labels column 'mystery_db' has no unit and meaning"):
        schemas.labels_schema((*PARAMETER_KEYS, "mystery_db"))
    with pytest.raises(ValueError, match="column 'x' needs a unit and a meaning"):
        schemas.col("x", pa.float64(), "", "something.")


def test_the_listener_schema_is_the_listener_rows():
    from anavi.evaluation.listener import LISTENER_COLUMNS

    assert tuple(schemas.LISTENER.names) == LISTENER_COLUMNS


def _row(schema: pa.Schema) -> dict:
    values = {pa.string(): "a", pa.float64(): 1.0, pa.float32(): 1.0, pa.int64(): 1, pa.int32(): 1, pa.int16(): 1,
              pa.bool_(): True, pa.binary(): b"x"}
    return {f.name: values.get(f.type, [1]) for f in schema}


def test_written_files_carry_each_columns_unit_and_meaning(tmp_path):
    path = write_table(pa.Table.from_pylist([_row(schemas.SCENES)], schema=schemas.SCENES),
                       tmp_path / "scenes.parquet", schemas.SCENES)
    field = pq.read_schema(path).field("floor_area_m2")
    assert field.metadata == {b"unit": b"m2", b"description": b"Floor area of the rooms."}
    labels = schemas.labels_schema(PARAMETER_KEYS)
    part = write_partition(pa.Table.from_pylist([_row(labels)], schema=labels), tmp_path / "labels", labels)
    written = pq.read_schema(part)
    assert set(written.names) == set(labels.names) - {"split", "scene_id"}  # hive partition columns: in the path
    for f in written:
        assert f.metadata == labels.field(f.name).metadata, f.name
    assert written.field("t30_s").metadata[b"unit"] == b"s"
    assert b"decay_status" in written.field("t30_s").metadata[b"description"]


def test_docs_data_md_is_the_generated_reference():
    committed = (ROOT / "docs" / "data.md").read_text()
    assert committed == markdown(), "docs/data.md is stale: python -m anavi.schema_docs > docs/data.md"
    assert "| `t30_s` | double | s |" in committed and "rt60_s" not in committed


def test_anavi_schema_prints_a_table_and_lists_them(capsys):
    assert main(["schema", "labels"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("labels: ") and "hive-partitioned by split, scene_id" in out
    line = next(x for x in out.splitlines() if x.split()[:1] == ["decay_status"])
    assert line.split()[1:3] == ["string", "-"] and "too_short_decay_range" in line
    assert next(x for x in out.splitlines() if x.split()[:1] == ["y"]).split()[1:3] == ["double", "1"]
    assert main(["schema"]) == 0
    listed = capsys.readouterr().out
    assert [x.split()[0] for x in listed.splitlines()[:len(TABLE_INFO)]] == list(TABLE_INFO)


def test_anavi_schema_of_an_unknown_table_is_one_line_naming_the_known_ones(capsys):
    assert main(["schema", "label"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0] == ("anavi schema: error: unknown table 'label' (known: " + ", ".join(TABLE_INFO) + ")")
    assert not [x for x in err[1:] if "error" in x]
