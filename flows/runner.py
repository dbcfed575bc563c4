"""Task runners from params and a progress-reporting map shared by every flow."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from prefect import Task
from prefect.futures import as_completed, wait
from prefect.task_runners import ThreadPoolTaskRunner
from tqdm.auto import tqdm

from anavi.config import TaskRunnerParams

log = logging.getLogger("anavi")


def make_task_runner(cfg: TaskRunnerParams):
    """The Prefect task runner a ``task_runner`` params block asks for.

    ``sequential`` and ``threads`` use Prefect's thread pool (1 or ``workers`` threads); ``dask``
    uses prefect-dask: a local cluster of ``workers`` single-threaded processes, or the running
    cluster at ``address`` (``tcp://host:8786``) for many machines.
    """
    if cfg.kind == "sequential":
        return ThreadPoolTaskRunner(max_workers=1)
    if cfg.kind == "threads":
        return ThreadPoolTaskRunner(max_workers=cfg.workers)
    from prefect_dask import DaskTaskRunner

    if cfg.address:
        return DaskTaskRunner(address=cfg.address)
    return DaskTaskRunner(
        cluster_kwargs={"n_workers": cfg.workers, "threads_per_worker": 1, "processes": True,
                        "dashboard_address": None},
    )


DETERMINISTIC_ERRORS: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError, NotImplementedError)


def retry_if_transient(task: Task, task_run: Any, state: Any) -> bool:
    """Prefect ``retry_condition_fn``: retry crashes and I/O hiccups, never bad input.

    Bad input (``ValueError`` and its kin: config, schema, mesh and navigability errors) fails fast;
    anything else (an engine crash, an ``OSError``, a dead worker) is retried with back-off.
    """
    try:
        state.result()
    except DETERMINISTIC_ERRORS:
        return False
    except BaseException:
        return True
    return False


def retrying(t: Task, cfg: TaskRunnerParams) -> Task:
    """``t`` with the retries and back-off of a ``task_runner`` block, only on transient errors."""
    delays = [cfg.retry_delay_s * 2**k for k in range(cfg.retries)] or 0
    return t.with_options(retries=cfg.retries, retry_delay_seconds=delays, retry_condition_fn=retry_if_transient)


class progress:
    """A progress bar on a terminal; on a log (CI, ``dvc repro > log``) one line per 10 % instead."""

    def __init__(self, total: int, desc: str, unit: str):
        self.total, self.desc, self.unit, self.done, self._next = total, desc, unit, 0, 0.1
        self._bar = tqdm(total=total, desc=desc, unit=unit) if sys.stderr.isatty() else None
        self._t0 = time.perf_counter()

    def update(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
        elif self.total and self.done / self.total >= self._next - 1e-9:
            log.info("%s: %d/%d %ss (%.0f%%) after %.0f s", self.desc, self.done, self.total, self.unit,
                     100 * self.done / self.total, time.perf_counter() - self._t0)
            while self._next <= self.done / self.total + 1e-9:
                self._next += 0.1

    def __enter__(self) -> progress:
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()


def map_with_progress(task: Task, items: Sequence[Any], desc: str, unit: str,
                      key: Callable[[Any], str] = str, **kwargs: Any) -> list[Any]:
    """Submit ``task(item, **kwargs)`` for every item, show a progress bar, return results in order.

    A unit that still fails after its retries raises here, naming the unit.
    """
    futures = [task.submit(item, **kwargs) for item in items]
    index = {f.task_run_id: i for i, f in enumerate(futures)}
    results: list[Any] = [None] * len(items)
    with progress(len(items), desc, unit) as bar:
        for fut in as_completed(futures):
            i = index[fut.task_run_id]
            try:
                results[i] = fut.result()
            except Exception as err:
                wait(futures)  # let running units finish before the caller removes their folder
                name = key(items[i])
                if name in str(err):
                    raise
                try:
                    wrapped = type(err)(f"{desc} {name}: {err}")
                except Exception:
                    raise err from None
                raise wrapped from err
            bar.update(1)
    return results


def run_cached_chunks(task: Task, chunks: Sequence[Any], write: Callable[[Any, Any], int], desc: str, unit: str,
                      size: Callable[[Any], int], **kwargs: Any) -> dict[str, int]:
    """Submit ``task(chunk, **kwargs)`` for every chunk and hand each result to ``write(result, chunk)``
    as it arrives (in the flow's process), with a progress bar over ``size(chunk)`` units.

    ``write`` returns the number of rows it wrote.  Returns counts: chunks, chunks served from
    Prefect's result cache (state ``Cached``), chunks computed, rows.  On a failure the other chunks
    are waited for before the error propagates (their staging folder is then removed by the caller).
    """
    submitted = [(task.submit(c, **kwargs), c) for c in chunks]
    by_id = {f.task_run_id: c for f, c in submitted}
    n_cached = n_rows = 0
    with progress(sum(size(c) for c in chunks), desc, unit) as bar:
        for fut in as_completed([f for f, _ in submitted]):
            chunk = by_id[fut.task_run_id]
            try:
                result = fut.result()
            except Exception:
                wait([f for f, _ in submitted])
                raise
            n_cached += fut.state.name == "Cached"
            n_rows += write(result, chunk)
            bar.update(size(chunk))
    return {"n_chunks": len(chunks), "n_chunks_cached": n_cached, "n_chunks_computed": len(chunks) - n_cached,
            "n_rows": n_rows}
