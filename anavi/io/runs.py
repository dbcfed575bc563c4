"""Run records: what one run of a stage did that is not a function of its inputs.

A stage's output folder holds only what its code, params and input data determine, so that two runs
on the same machine type write the same bytes and DVC's hashes (``dvc.lock``) agree between clones.
Timings, the host, dates, cache hits, resumption and the environment (the SHA-256 of ``requirements.lock``,
:func:`anavi.environment.lock_digest`) go into a *run record* beside the folder instead:
``data/<stage>.run.json`` for ``data/<stage>/`` (``data/train/<model>.run.json`` for a model).  Run
records are ignored by git (``data/.gitignore``) and by DVC (``.dvcignore``), so they never change a
hash; each run of the stage replaces its record.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from anavi import __version__
from anavi.environment import lock_digest
from anavi.io.parquet import atomic_write_bytes

#: Suffix of a run record: ``<out_dir>.run.json``.
RUN_SUFFIX = ".run.json"


def run_record_path(out_dir: str | Path) -> Path:
    """``<parent>/<name>.run.json`` of a stage output folder ``<parent>/<name>``."""
    out = Path(out_dir)
    return out.parent / f"{out.name}{RUN_SUFFIX}"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _utc(t: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def write_run_record(out_dir: str | Path, stage: str, facts: dict[str, Any], started: float,
                     argv: list[str] | None = None) -> Path:
    """Write the run record of ``out_dir`` (replacing the last one).

    Parameters
    ----------
    out_dir : the stage's output folder (the record goes beside it)
    stage : the stage's name (``rir``, ``train pano``, ...)
    facts : JSON-able facts of this run (seconds per step, chunks served from cache, ...)
    started : the run's start, s since the epoch (``time.time()``)
    argv : the command line (default ``sys.argv``)

    Returns
    -------
    The record's path.
    """
    now = time.time()
    record = {
        "stage": stage, "out": str(out_dir), "argv": list(sys.argv if argv is None else argv),
        "started_utc": _utc(started), "finished_utc": _utc(now), "seconds": round(now - started, 2),
        "host": platform.node(), "platform": platform.platform(), "cpu": _cpu_model(), "cores": os.cpu_count(),
        "python": platform.python_version(), "anavi": __version__, "environment_lock": lock_digest(),
        "facts": facts,
    }
    text = json.dumps(record, indent=1, sort_keys=True, default=str, allow_nan=True)
    return atomic_write_bytes(run_record_path(out_dir), text.encode())


def read_run_record(out_dir: str | Path) -> dict[str, Any]:
    """The last run record of ``out_dir``.

    Raises
    ------
    FileNotFoundError
        When the stage has not run into ``out_dir`` through the ``anavi`` command (names the file).
    """
    path = run_record_path(out_dir)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no run record (run the stage with the anavi command)") from None
