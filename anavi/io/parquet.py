"""The one Parquet writer and reader of anavi.

Every table is validated against its schema in :mod:`anavi.schemas` before it is written and when it
is read.  Files are written atomically (a temporary file in the same folder, then ``os.replace``) and
carry in their key-value metadata the schema version, the table name, the producing params block
(JSON) and the anavi version; every column carries its schema field's unit and meaning as Arrow field
metadata (``pq.read_schema(f).field(name).metadata``: ``{b"unit": ..., b"description": ...}``), as
:func:`conform` builds the table with the schema's own fields.

Partitioned tables are hive datasets ``ROOT/split=S/scene_id=ID/part-N.parquet``; the partition
columns live in the paths only and are restored as strings on read.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
import threading
import uuid
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import filelock
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from anavi import __version__
from anavi.schemas import PARTITIONED, SCHEMA_VERSION, table_name

META_SCHEMA_VERSION = b"anavi.schema_version"
META_TABLE = b"anavi.table"
META_PARAMS = b"anavi.params"
META_VERSION = b"anavi.version"


#: Subfolder of a stage folder holding its hive-partitioned per-sample dataset, kept apart from the
#: stage's pictures and side files so that any Parquet reader can open the folder as it is.
SAMPLES = "samples"


def samples_dir(stage_dir: str | Path) -> Path:
    """``<stage_dir>/samples``: the hive dataset of a stage (``split=*/scene_id=*/part-N.parquet``)."""
    return Path(stage_dir) / SAMPLES


def checks_dir(rir_dir: str | Path) -> Path:
    """``<rir_dir>/checks``: the rir stage's check rows (``purpose`` noise and calibration), a hive dataset
    like ``samples/`` kept apart so that the samples folder holds label rows only."""
    return Path(rir_dir) / "checks"


class SchemaError(ValueError):
    """A table that does not match its schema; the message names the file and the column."""


class WriteError(OSError):
    """A file or folder that could not be written (disk full, read-only file system, no permission); the
    message names it: ``<path>: cannot write (<reason>)``."""


class StageBusyError(OSError):
    """Another run holds the lock of a stage's output folder; the message names the folder and the lock:
    ``<folder>: another anavi run is writing this folder (lock <file>) ...``."""


_UMASK_LOCK = threading.Lock()


def current_umask() -> int:
    """The process's file-mode creation mask (``022`` by default), read without changing it.

    Linux reports it in ``/proc/self/status``; elsewhere it is read by setting and restoring it under a
    lock (``os.umask`` is the only portable reader, and it briefly changes the mask for every thread).
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def shareable_mode(path: Path, umask: int | None = None) -> None:
    """Give ``path`` the mode a plain ``mkdir``/``open`` would have: ``0o777 & ~umask`` for a folder and
    ``0o666 & ~umask`` for a file (``0755``/``0644`` with the default ``022`` umask).

    ``tempfile.mkdtemp`` makes ``0700`` folders, so a staged stage folder swapped in as the output would
    otherwise be unreadable by the colleagues the user's umask lets read it.
    """
    mask = current_umask() if umask is None else umask
    os.chmod(path, (0o777 if path.is_dir() else 0o666) & ~mask)


def lock_path(final: str | Path) -> Path:
    """The lock file of a stage output folder ``<parent>/<name>``: ``<parent>/.<name>.lock``."""
    final = Path(final)
    return final.parent / f".{final.name}.lock"


def write_error(path: str | Path, err: OSError) -> WriteError:
    """:class:`WriteError` for ``path`` from the ``OSError`` a write raised (an existing one is kept)."""
    if isinstance(err, WriteError):
        return err
    reason = err.strerror or str(err).removeprefix(f"[Errno {err.errno}] ")
    return WriteError(err.errno, f"{path}: cannot write ({reason})")


def _to_table(data: pa.Table | Any) -> pa.Table:
    if isinstance(data, pa.Table):
        return data
    if isinstance(data, Mapping):
        return pa.table(dict(data))
    return pa.Table.from_pandas(data, preserve_index=False)


def conform(data: pa.Table | Any, schema: pa.Schema, where: str = "table") -> pa.Table:
    """Cast ``data`` (Arrow table, pandas DataFrame or column mapping) to exactly ``schema``.

    Columns are reordered to the schema's order.  Missing or extra columns, values that do not cast
    safely, and nulls in non-nullable columns are errors naming ``where`` and the column.
    """
    table = _to_table(data)
    names = set(table.column_names)
    missing = [f.name for f in schema if f.name not in names]
    if missing:
        raise SchemaError(f"{where}: missing column {missing[0]!r} (schema {table_name(schema)})")
    extra = [n for n in table.column_names if n not in schema.names]
    if extra:
        raise SchemaError(f"{where}: unexpected column {extra[0]!r} (schema {table_name(schema)})")
    arrays = []
    for field in schema:
        col = table.column(field.name)
        if isinstance(col.type, pa.DictionaryType):
            col = col.cast(col.type.value_type)
        if not col.type.equals(field.type):
            try:
                col = col.cast(field.type, safe=True)
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as err:
                raise SchemaError(
                    f"{where}: column {field.name!r} has type {col.type}, expected {field.type} ({err})"
                ) from None
        if not field.nullable and col.null_count:
            raise SchemaError(f"{where}: column {field.name!r} has {col.null_count} null value(s)")
        arrays.append(col)
    return pa.Table.from_arrays(arrays, schema=schema)


def _metadata(schema: pa.Schema, params: Any) -> dict[bytes, bytes]:
    meta = dict(schema.metadata or {})
    meta[META_SCHEMA_VERSION] = SCHEMA_VERSION.encode()
    meta[META_TABLE] = table_name(schema).encode()
    meta[META_VERSION] = __version__.encode()
    meta[META_PARAMS] = json.dumps(params if params is not None else {}, sort_keys=True).encode()
    return meta


def _atomic_write(table: pa.Table, path: Path) -> None:
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, tmp, compression="zstd")
        os.replace(tmp, path)
    except OSError as err:  # disk full, read-only: name the file (pyarrow's message does not)
        raise write_error(path, err) from None
    finally:
        if tmp.exists():
            tmp.unlink()


def write_table(data: pa.Table | Any, path: str | Path, schema: pa.Schema, params: Any = None) -> Path:
    """Validate ``data`` against ``schema`` and write it atomically as one Parquet file.

    Parameters
    ----------
    data : pyarrow.Table, pandas.DataFrame or mapping of columns
    path : file to write (its folder is created)
    schema : the table's schema from :mod:`anavi.schemas`
    params : JSON-able producing config (a params block), stored in the file metadata
    """
    path = Path(path)
    table = conform(data, schema, str(path))
    table = table.replace_schema_metadata(_metadata(schema, params))
    _atomic_write(table, path)
    return path


def _check_meta(meta: Mapping[bytes, bytes] | None, schema: pa.Schema, where: str) -> None:
    meta = meta or {}
    version = meta.get(META_SCHEMA_VERSION)
    if version is None:
        raise SchemaError(f"{where}: not an anavi table (no {META_SCHEMA_VERSION.decode()} metadata)")
    if version.decode() != SCHEMA_VERSION:
        raise SchemaError(
            f"{where}: schema version {version.decode()}, this anavi reads version {SCHEMA_VERSION}; "
            "re-run the stage that wrote it"
        )
    got, want = meta.get(META_TABLE, b"?").decode(), table_name(schema)
    if got != want:
        raise SchemaError(f"{where}: holds table {got!r}, expected {want!r}")


def read_table(path: str | Path, schema: pa.Schema) -> pa.Table:
    """Read one Parquet file written by :func:`write_table` and validate it.

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist (the message names it).
    SchemaError
        When the file is not a Parquet file, has another schema version, or its columns differ.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such table (run the stage that writes it)")
    try:
        pf = pq.ParquetFile(path)
        _check_meta(pf.schema_arrow.metadata, schema, str(path))
        table = pf.read()
    except pa.ArrowException as err:
        raise SchemaError(f"{path}: not a readable Parquet file ({err})") from None
    return conform(table, schema, str(path))


def read_table_name(path: str | Path) -> str:
    """The anavi table a Parquet file holds (its ``anavi.table`` metadata; ``""`` for another file).

    Raises
    ------
    SchemaError
        When the file is not a readable Parquet file (the message names it).
    """
    try:
        meta = pq.read_schema(path).metadata or {}
    except (pa.ArrowException, OSError) as err:
        raise SchemaError(f"{path}: not a readable Parquet file ({err})") from None
    return meta.get(META_TABLE, b"").decode()


def read_params_meta(path: str | Path) -> dict[str, Any]:
    """The producing params block stored in a Parquet file's metadata."""
    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta.get(META_PARAMS, b"{}"))


def partition_path(root: str | Path, schema: pa.Schema, keys: Mapping[str, str], part: int = 0) -> Path:
    """``ROOT/split=S/scene_id=ID/part-N.parquet`` for a partitioned table."""
    cols = PARTITIONED[table_name(schema)]
    sub = Path(root)
    for col in cols:
        value = str(keys[col])
        if not value or "/" in value or "=" in value or value.startswith("."):
            raise SchemaError(f"partition value {col}={value!r} cannot be a folder name")
        sub = sub / f"{col}={value}"
    return sub / f"part-{part}.parquet"


def write_partition(
    data: pa.Table | Any, root: str | Path, schema: pa.Schema, part: int = 0, params: Any = None
) -> Path:
    """Validate rows of one partition and write them atomically as ``part-N.parquet``.

    All rows must share the partition columns' values (e.g. one split and one scene).
    """
    table = conform(data, schema, f"{root} (partition)")
    cols = PARTITIONED[table_name(schema)]
    keys = {}
    for col in cols:
        values = table.column(col).unique().to_pylist()
        if len(values) != 1:
            raise SchemaError(f"{root}: one partition must hold a single {col}, got {values[:5]}")
        keys[col] = values[0]
    path = partition_path(root, schema, keys, part)
    file_table = table.drop_columns(list(cols)).replace_schema_metadata(_metadata(schema, params))
    _atomic_write(file_table, path)
    return path


def write_dataset(
    data: pa.Table | Any, root: str | Path, schema: pa.Schema, params: Any = None
) -> list[Path]:
    """Write a partitioned table, one ``part-0.parquet`` per partition (sorted for determinism)."""
    table = conform(data, schema, str(root))
    cols = list(PARTITIONED[table_name(schema)])
    if table.num_rows == 0:
        return []
    keys = table.select(cols).group_by(cols).aggregate([]).sort_by([(c, "ascending") for c in cols])
    paths = []
    for row in keys.to_pylist():
        mask = None
        for col in cols:
            m = pa.compute.equal(table.column(col), row[col])
            mask = m if mask is None else pa.compute.and_(mask, m)
        paths.append(write_partition(table.filter(mask), root, schema, 0, params))
    return paths


def read_dataset(root: str | Path, schema: pa.Schema, filter: Any = None,
                 partition: Mapping[str, str] | None = None) -> pa.Table:
    """Read a hive-partitioned table written by :func:`write_partition` and validate every file.

    Parameters
    ----------
    root : the dataset folder
    schema : the table's schema
    filter : optional ``pyarrow.dataset`` expression, e.g. ``ds.field("split") == "test"``
    partition : optional partition values, e.g. ``{"scene_id": "home_0003"}``: only the files of
        that partition are opened (much faster than ``filter`` on a dataset of many files)

    Returns
    -------
    pyarrow.Table with exactly ``schema``'s columns; an empty table when the folder has no files.
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such dataset (run the stage that writes it)")
    cols = PARTITIONED[table_name(schema)]
    partition = dict(partition or {})
    unknown = sorted(set(partition) - set(cols))
    if unknown:
        raise SchemaError(f"{root}: {unknown[0]!r} is not a partition column of {table_name(schema)}")
    pattern = "/".join(f"{c}={partition.get(c, '*')}" for c in cols) + "/part-*.parquet"
    files = sorted(p for p in root.glob(pattern) if not p.name.startswith("."))
    if not files:
        return schema.empty_table()
    for f in files:
        try:
            _check_meta(pq.read_schema(f).metadata, schema, str(f))
        except pa.ArrowException as err:
            raise SchemaError(f"{f}: not a readable Parquet file ({err})") from None
    part_schema = pa.schema([pa.field(c, pa.string()) for c in cols])
    dataset = ds.dataset(
        [str(f) for f in files],
        format="parquet",
        partitioning=ds.partitioning(part_schema, flavor="hive"),
        partition_base_dir=str(root),
    )
    table = dataset.to_table(filter=filter)
    return conform(table, schema, str(root))


@contextmanager
def staged_dir(final: str | Path) -> Iterator[Path]:
    """Build a stage's output folder in a temporary sibling and swap it in only on success.

    Yields the temporary folder; if the body raises, it is removed and ``final`` is left as it was,
    so a failed stage never leaves partial output behind.  Staging folders left by a killed run of
    the same stage are removed first.  One writer per stage folder: the run holds an exclusive lock
    (``<parent>/.<name>.lock``, :func:`lock_path`) from before that clean-up to after the swap, and a second
    run of the same folder refuses at once instead of deleting the first one's staging folder.  The lock
    is the operating system's (``flock``), so a killed run leaves no stale lock.  The folder swapped in gets
    the user's umask (``0755`` with the default ``022``), not the staging folder's ``0700``.

    Raises
    ------
    StageBusyError
        When another run holds the folder's lock (names the folder and the lock file).
    WriteError
        When the staging folder cannot be made or written (read-only file system, disk full), naming
        ``final`` (a file of the staging folder is named by its place in ``final``).
    """
    final = Path(final)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise write_error(final, err) from None
    lock = filelock.FileLock(lock_path(final), timeout=0)
    try:
        lock.acquire()
    except filelock.Timeout:
        raise StageBusyError(errno.EBUSY, f"another anavi run is writing this folder (lock {lock_path(final)}); "
                             "wait for it to finish or stop it", str(final)) from None
    except OSError as err:
        raise write_error(lock_path(final), err) from None
    try:
        yield from _staged(final)
    finally:
        lock.release()


def _staged(final: Path) -> Iterator[Path]:
    """The body of :func:`staged_dir`, under its lock."""
    try:
        for stale in final.parent.glob(f".{final.name}.*.tmp"):  # left by a killed run of this stage
            shutil.rmtree(stale, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
        shareable_mode(tmp)  # mkdtemp's 0700 would become the output folder's mode
    except OSError as err:
        raise write_error(final, err) from None
    try:
        yield tmp
    except BaseException as err:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(err, OSError) and str(tmp) in str(err):
            raise WriteError(err.errno, str(err).replace(str(tmp), str(final))) from None
        raise
    old = final.parent / f".{final.name}.{uuid.uuid4().hex[:8]}.old"
    try:
        if final.exists():
            os.replace(final, old)
        os.replace(tmp, final)
    except OSError as err:
        if not final.exists() and old.exists():  # put the last output back
            os.replace(old, final)
        shutil.rmtree(tmp, ignore_errors=True)
        raise write_error(final, err) from None
    shutil.rmtree(old, ignore_errors=True)


def atomic_write_bytes(path: str | Path, payload: bytes) -> Path:
    """Write bytes to ``path`` through a temporary file and ``os.replace``; a ``path`` that exists and is no
    regular file or folder (``/dev/null``, a pipe) is written into as it is, never replaced.

    Raises
    ------
    WriteError
        When the file cannot be written (disk full, read-only file system, a folder), naming ``path``.
    """
    path = Path(path)
    if path.exists() and not path.is_file() and not path.is_dir():
        try:
            with path.open("wb") as f:
                f.write(payload)
        except OSError as err:
            raise write_error(path, err) from None
        return path
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(payload)
        os.replace(tmp, path)
    except OSError as err:
        raise write_error(path, err) from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


__all__: Sequence[str] = (
    "SAMPLES",
    "SchemaError",
    "WriteError",
    "atomic_write_bytes",
    "conform",
    "current_umask",
    "partition_path",
    "read_dataset",
    "read_params_meta",
    "read_table",
    "read_table_name",
    "samples_dir",
    "shareable_mode",
    "staged_dir",
    "write_dataset",
    "write_error",
    "write_partition",
    "write_table",
)
