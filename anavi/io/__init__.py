"""Parquet I/O: the single writer and reader of anavi tables (see :mod:`anavi.io.parquet`)."""

from anavi.io.parquet import (
    SAMPLES,
    SchemaError,
    WriteError,
    atomic_write_bytes,
    conform,
    partition_path,
    read_dataset,
    read_params_meta,
    read_table,
    read_table_name,
    samples_dir,
    staged_dir,
    write_dataset,
    write_error,
    write_partition,
    write_table,
)

__all__ = [
    "SAMPLES",
    "SchemaError",
    "WriteError",
    "atomic_write_bytes",
    "conform",
    "partition_path",
    "read_dataset",
    "read_params_meta",
    "read_table",
    "read_table_name",
    "samples_dir",
    "staged_dir",
    "write_dataset",
    "write_error",
    "write_partition",
    "write_table",
]
