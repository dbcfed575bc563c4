"""The Parquet writer/reader: schema validation, atomic writes, metadata, hive partitions."""

import json
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from anavi import __version__
from anavi.io import (
    SchemaError,
    conform,
    read_dataset,
    read_params_meta,
    read_table,
    staged_dir,
    write_partition,
    write_table,
)
from anavi.schemas import NAVIGABILITY, POSES, SCHEMA_VERSION


def nav_row(**over):
    row = dict(scene_id="s1", split="train", grid_path="g.npz", preview_path="p.png", cell_size_m=0.1,
               origin_x=0.0, origin_y=0.0, n_rows=10, n_cols=20, n_floor_cells=150, n_navigable_cells=100,
               navigable_area_m2=1.0, n_components=1, largest_component_m2=1.0, n_samples=5)
    row.update(over)
    return row


def pose_rows(scene="s1", split="train", n=3):
    rows = []
    for i in range(n):
        rows.append(dict(
            sample_id=f"{scene}-p00000-l{i:02d}", scene_id=scene, split=split, pose_id=f"{scene}-p00000",
            centre_index=0, source_x=1.0, source_y=1.0, source_z=0.3, listener_x=2.0 + i, listener_y=1.0,
            listener_z=1.5, camera_z=1.5, source_floor_z=0.0, listener_floor_z=0.0, source_row=10,
            source_col=10, listener_row=10, listener_col=20 + i, component_id=0, distance_m=1.0 + i,
            direction_deg=0.0, height_diff_m=1.2, geodesic_m=1.0 + i, line_of_sight=True,
            source_room_id=0, listener_room_id=0, same_room=True))
    return rows


def test_roundtrip_with_metadata(tmp_path):
    path = write_table(pa.Table.from_pylist([nav_row()]), tmp_path / "nav.parquet", NAVIGABILITY,
                       params={"cell_size_m": 0.1})
    table = read_table(path, NAVIGABILITY)
    assert table.schema.equals(NAVIGABILITY, check_metadata=False)
    meta = pq.read_schema(path).metadata
    assert meta[b"anavi.schema_version"].decode() == SCHEMA_VERSION
    assert meta[b"anavi.version"].decode() == __version__
    assert json.loads(meta[b"anavi.params"]) == {"cell_size_m": 0.1}
    assert read_params_meta(path) == {"cell_size_m": 0.1}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_conform_names_the_column():
    with pytest.raises(SchemaError, match="missing column 'n_samples'"):
        conform(pa.Table.from_pylist([{k: v for k, v in nav_row().items() if k != "n_samples"}]), NAVIGABILITY)
    with pytest.raises(SchemaError, match="unexpected column 'extra'"):
        conform(pa.Table.from_pylist([nav_row(extra=1)]), NAVIGABILITY)
    with pytest.raises(SchemaError, match="column 'n_rows'"):
        conform(pa.Table.from_pylist([nav_row(n_rows="ten")]), NAVIGABILITY)
    with pytest.raises(SchemaError, match="'scene_id' has 1 null"):
        conform(pa.Table.from_pylist([nav_row(scene_id=None)]), NAVIGABILITY)


def test_failed_write_keeps_the_old_file(tmp_path):
    path = write_table(pa.Table.from_pylist([nav_row()]), tmp_path / "nav.parquet", NAVIGABILITY)
    before = path.read_bytes()
    with pytest.raises(SchemaError):
        write_table(pa.Table.from_pylist([nav_row(n_rows="x")]), path, NAVIGABILITY)
    assert path.read_bytes() == before


def test_reader_rejects_other_versions_and_tables(tmp_path):
    plain = tmp_path / "plain.parquet"
    pq.write_table(pa.Table.from_pylist([nav_row()]), plain)
    with pytest.raises(SchemaError, match="not an anavi table"):
        read_table(plain, NAVIGABILITY)
    old = tmp_path / "old.parquet"
    t = pa.Table.from_pylist([nav_row()]).replace_schema_metadata(
        {b"anavi.schema_version": b"0", b"anavi.table": b"navigability"})
    pq.write_table(t, old)
    with pytest.raises(SchemaError, match="schema version 0"):
        read_table(old, NAVIGABILITY)
    corrupt = tmp_path / "corrupt.parquet"
    corrupt.write_bytes(b"PAR1 this is not parquet")
    with pytest.raises(SchemaError, match="corrupt.parquet"):
        read_table(corrupt, NAVIGABILITY)
    with pytest.raises(FileNotFoundError, match="missing.parquet"):
        read_table(tmp_path / "missing.parquet", NAVIGABILITY)


def test_hive_partitions_roundtrip(tmp_path):
    root = tmp_path / "poses"
    write_partition(pa.Table.from_pylist(pose_rows("a", "train")), root, POSES)
    write_partition(pa.Table.from_pylist(pose_rows("b", "test", 2)), root, POSES)
    assert (root / "split=train" / "scene_id=a" / "part-0.parquet").is_file()
    inside = pq.read_schema(root / "split=train" / "scene_id=a" / "part-0.parquet")
    assert "scene_id" not in inside.names and "split" not in inside.names
    table = read_dataset(root, POSES)
    assert table.num_rows == 5
    assert table.schema.equals(POSES, check_metadata=False)
    assert sorted(set(table.column("scene_id").to_pylist())) == ["a", "b"]
    import pyarrow.dataset as ds
    only = read_dataset(root, POSES, filter=ds.field("split") == "test")
    assert only.num_rows == 2


def test_partition_must_be_single(tmp_path):
    rows = pose_rows("a") + pose_rows("b")
    with pytest.raises(SchemaError, match="single scene_id"):
        write_partition(pa.Table.from_pylist(rows), tmp_path, POSES)


def test_staged_dir_is_all_or_nothing(tmp_path):
    final = tmp_path / "out"
    with staged_dir(final) as tmp:
        (tmp / "a.txt").write_text("first")
    assert (final / "a.txt").read_text() == "first"
    with pytest.raises(RuntimeError):
        with staged_dir(final) as tmp:
            (tmp / "a.txt").write_text("second")
            raise RuntimeError("unit failed")
    assert (final / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.lock", "out"]  # the lock stays (flock: no stale lock)


def test_partition_argument_opens_only_that_partition(tmp_path):
    root = tmp_path / "poses"
    write_partition(pa.Table.from_pylist(pose_rows("a", "train")), root, POSES)
    write_partition(pa.Table.from_pylist(pose_rows("b", "test", 2)), root, POSES)
    (root / "split=train" / "scene_id=a" / "part-0.parquet").write_bytes(b"corrupt")  # never opened below
    only = read_dataset(root, POSES, partition={"split": "test", "scene_id": "b"})
    assert only.num_rows == 2 and set(only.column("scene_id").to_pylist()) == {"b"}
    with pytest.raises(SchemaError, match="pose_id"):
        read_dataset(root, POSES, partition={"pose_id": "x"})


def test_a_second_writer_of_a_stage_folder_refuses_and_the_first_finishes(tmp_path):
    """Two runs of one stage at once: the second fails at once with a one-line lock error naming the folder,
    touches nothing (the first one's staging folder stays), and the first swaps its output in."""
    from anavi.io import StageBusyError, lock_path

    final = tmp_path / "out"
    with staged_dir(final) as tmp:
        (tmp / "a.txt").write_text("first")
        with pytest.raises(StageBusyError) as err:
            with staged_dir(final):
                pass
        assert str(final) in str(err.value) and str(lock_path(final)) in str(err.value)
        assert "\n" not in str(err.value)
        assert tmp.is_dir() and (tmp / "a.txt").read_text() == "first"
    assert (final / "a.txt").read_text() == "first"
    with staged_dir(final) as tmp:  # released: the next run takes the lock
        (tmp / "a.txt").write_text("second")
    assert (final / "a.txt").read_text() == "second"


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it after (the modes below follow it)."""
    import os

    before = os.umask(0o022)
    os.umask(before)
    yield lambda mask: os.umask(mask)
    os.umask(before)


@pytest.mark.parametrize(("mask", "dir_mode", "file_mode"), [(0o022, 0o755, 0o644), (0o077, 0o700, 0o600)])
def test_stage_outputs_get_the_users_umask_not_mkdtemps_0700(tmp_path, umask, mask, dir_mode, file_mode):
    """A stage folder built in a staging folder (``tempfile.mkdtemp``: 0700) and swapped in, its subfolders
    and its files, and a file written atomically beside it, all get the modes a plain mkdir/open would give:
    0755/0644 with umask 022, so a colleague can open data/report/report.html; 0700/0600 with umask 077."""
    import stat

    from anavi.io import atomic_write_bytes
    from anavi.io.parquet import current_umask

    umask(mask)
    assert current_umask() == mask
    final = tmp_path / "report"
    with staged_dir(final) as tmp:
        (tmp / "figures").mkdir()
        (tmp / "report.html").write_text("<html></html>")
        write_table(pa.Table.from_pylist([nav_row()]), tmp / "table.parquet", NAVIGABILITY)
    single = atomic_write_bytes(tmp_path / "metrics.json", b"{}")
    modes = {p.relative_to(tmp_path).as_posix(): stat.S_IMODE(p.stat().st_mode)
             for p in [final, final / "figures", final / "report.html", final / "table.parquet", single]}
    assert modes == {"report": dir_mode, "report/figures": dir_mode, "report/report.html": file_mode,
                     "report/table.parquet": file_mode, "metrics.json": file_mode}


def test_umask_is_read_without_proc(tmp_path, umask, monkeypatch):
    """Where /proc/self/status is missing (macOS), the umask is read by setting and restoring it."""
    import os

    from anavi.io import parquet

    umask(0o027)
    real = parquet.Path

    def no_proc(*args):
        if args and str(args[0]).startswith("/proc"):
            return real(tmp_path / "no-such-status")
        return real(*args)

    monkeypatch.setattr(parquet, "Path", no_proc)
    assert parquet.current_umask() == 0o027
    assert os.umask(0o027) == 0o027  # left as it was


def test_atomic_write_into_a_device_writes_into_it_and_never_replaces_it(tmp_path):
    """``--out /dev/null``: the bytes go to the device; running as root, ``os.replace`` would have put a regular
    file in place of /dev/null for every process of the machine.  A link to it stands in for the device here."""
    from anavi.io import atomic_write_bytes

    null = tmp_path / "null"
    null.symlink_to(os.devnull)
    atomic_write_bytes(null, b"picture")
    assert null.is_symlink() and Path(os.devnull).is_char_device()
    assert not list(tmp_path.glob(".null.*"))  # no temporary file left behind
