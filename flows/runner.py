"""What every stage flow shares: its params (with overrides) and tags, one-line errors as the run's
state, task runners from params, transient-only retries, and a progress-reporting fan-out.

Names a person sees in the Prefect UI are stable: a flow is named after its stage (``rir``), a task
after its unit (``simulate-chunk``), a task run after the unit's scene and index
(``simulate-chunk-home_0003-2``).  Every run of a stage carries the tags ``stage:<stage>`` and
``params:<hash of its params block>``; every unit's task run also ``scene:<scene_id>``.
"""

from __future__ import annotations

import functools
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

from prefect import Task, tags
from prefect.futures import as_completed, wait
from prefect.states import Failed
from prefect.task_runners import ThreadPoolTaskRunner
from tqdm.auto import tqdm

from anavi.config import Params, TaskRunnerParams, block_hash, load_params
from anavi.io import staged_dir
from anavi.stages.registry import STAGES
from flows import cluster
from flows.api import ApiWatchdog, one_line

log = logging.getLogger("anavi")

#: Errors of bad input (the CLI's exit 2): a stage flow fails with their first line as its state message.
BAD_INPUT: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError, KeyError)


# ------------------------------------------------------------------------------------ flow helpers
def stage_flow(stage: str) -> Callable:
    """Decorator of a stage flow's function (put it under ``@flow``): bad input ends the run ``Failed``
    with the one-line error ``anavi <stage>: error: ...`` as its state message (no traceback in the run's
    logs); the exception stays attached, so a caller in this process gets it raised by ``state.result()``.
    """

    def wrap(fn: Callable) -> Callable:
        @functools.wraps(fn)
        def inner(*args: Any, **kwargs: Any) -> Any:
            try:
                return fn(*args, **kwargs)
            except BAD_INPUT as err:
                line = one_line(err)  # a stage's own one-line error (pipeline) is kept as it is
                message = line if line.startswith("anavi ") and ": error: " in line else f"anavi {stage}: error: {line}"
                return Failed(message=message, data=err)

        return inner

    return wrap


def stage_params(params_path: str, stage: str, overrides: dict[str, Any] | None = None) -> tuple[Params, str]:
    """The validated params of a stage run (``overrides`` merged into block ``stage``) and the tag
    ``params:<hash>`` of that block, which the current flow run gets together with ``stage:<stage>``."""
    params = load_params(params_path, stage, overrides)
    tag = f"params:{block_hash(getattr(params, stage))}"
    tag_flow_run(f"stage:{stage}", tag)
    return params, tag


def tag_flow_run(*new_tags: str) -> None:
    """Add tags to the current flow run (the UI filters by them)."""
    from prefect import get_client
    from prefect.context import FlowRunContext

    ctx = FlowRunContext.get()
    if ctx is None or ctx.flow_run is None:
        return
    merged = list(dict.fromkeys([*(ctx.flow_run.tags or []), *new_tags]))
    try:
        with get_client(sync_client=True) as client:
            client.update_flow_run(ctx.flow_run.id, tags=merged)
        ctx.flow_run.tags = merged
    except Exception as err:  # noqa: BLE001 (tags are for people; a failed update must not fail the stage)
        log.debug("could not tag flow run %s: %s", ctx.flow_run.id, err)


@contextmanager
def stage_run(stage: str, params_tag: str, out_dir: Path,
              task_runner: TaskRunnerParams) -> Iterator[tuple[Path, Any]]:
    """What a stage's units run in: the tags every task run gets (``stage:``, ``params:``), a watchdog
    that stops the stage with one line when its Prefect API goes away (:class:`flows.api.ApiWatchdog`),
    the staging folder of ``out_dir`` (swapped in when the block ends without error,
    :func:`anavi.io.staged_dir`) and the started task runner (:func:`fan_out`).  Yields (staging folder,
    runner)."""
    from prefect.settings import PREFECT_API_URL

    with tags(f"stage:{stage}", params_tag), ApiWatchdog(stage, PREFECT_API_URL.value()), \
            staged_dir(out_dir) as tmp, fan_out(task_runner) as runner:
        yield tmp, runner


# ------------------------------------------------------------------------------------ the shared body
@dataclass(frozen=True)
class StageRun:
    """What :func:`run_stage` did: the validated params, the output folder (absolute), the units' results in
    the plan's order, what the finish function returned and the seconds from the end of the plan to the end
    of the finish."""

    params: Params
    out: Path
    rows: list[Any]
    finished: Any
    seconds: float


def run_stage(name: str, task: Task, params_path: str, out_dir: str, overrides: dict[str, Any] | None, *,
              plan: Callable[[Params], Sequence[Any]], unit_kwargs: Callable[[Params, Path], dict[str, Any]],
              finish: Callable[[list[Any], Params, Path], Any], key: Callable[[Any], str] = str,
              scene: Callable[[Any], str | None] | None = None,
              task_runner: Callable[[Params], TaskRunnerParams] | None = None, retry: bool = True) -> StageRun:
    """The body of a stage flow that fans one task out per unit: params -> plan -> run -> map -> finish.

    The stage's registry entry (:data:`anavi.stages.registry.STAGES`) names the progress bar's unit and the
    params field of the task runner (``task_runner`` overrides it); ``plan(params)`` lists the units,
    ``task(unit, **unit_kwargs(params, staging folder))`` does one (with the runner's retries on transient
    errors unless ``retry`` is False) and ``finish(results, params, staging folder)`` writes the stage's
    tables; the staging folder replaces ``out_dir`` when every unit and the finish succeeded.
    """
    entry = STAGES[name]
    params, ptag = stage_params(params_path, name, overrides)
    # absolute paths: a task may run in another process or on another machine
    out = Path(out_dir).resolve()
    units = plan(params)
    t0 = time.perf_counter()
    runner_cfg = task_runner(params) if task_runner is not None else _field(params, entry.task_runner)
    with stage_run(name, ptag, out, runner_cfg) as (tmp, runner):
        rows = map_with_progress(runner, retrying(task, runner_cfg) if retry else task, units, name,
                                 entry.unit_label, key=key, scene=scene, **unit_kwargs(params, tmp))
        finished = finish(rows, params, tmp)
    return StageRun(params, out, rows, finished, time.perf_counter() - t0)


def _field(params: Params, dotted: str | None) -> TaskRunnerParams:
    if dotted is None:
        raise ValueError("the stage has no task_runner field in the registry: pass task_runner")
    value: Any = params
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


# ------------------------------------------------------------------------------------ task runners
def make_task_runner(cfg: TaskRunnerParams):
    """The Prefect task runner a ``task_runner`` params block asks for.

    ``sequential`` and ``threads`` use Prefect's thread pool (1 or ``workers`` threads); ``dask``
    uses prefect-dask: a local cluster of ``workers`` single-threaded processes (the one the command
    started early, :mod:`flows.cluster`, when there is one), or the running cluster at ``address``
    (``tcp://host:8786``) for many machines.
    """
    if cfg.kind == "sequential":
        return ThreadPoolTaskRunner(max_workers=1)
    if cfg.kind == "threads":
        return ThreadPoolTaskRunner(max_workers=cfg.workers)
    from prefect_dask import DaskTaskRunner

    if cfg.address:
        return DaskTaskRunner(address=cfg.address)
    if early := cluster.take(cfg.workers):  # started by the command while its API booted (flows.cluster)
        return DaskTaskRunner(address=early)
    cluster.quiet_dask()
    return DaskTaskRunner(
        cluster_kwargs={"n_workers": cfg.workers, "threads_per_worker": 1, "processes": True,
                        "dashboard_address": None},
    )


@contextmanager
def fan_out(cfg: TaskRunnerParams) -> Iterator[Any]:
    """The started task runner of ``cfg``, its workers reporting to this flow run's Prefect API.

    Every worker (thread, local Dask process, or a remote Dask worker: the settings travel with each
    task) uses the API this flow run uses, so none starts a temporary server of its own.  Before the
    workers stop, the events and logs they still queue are sent (else a task's last state could be lost).
    """
    from prefect.context import FlowRunContext
    from prefect.settings import PREFECT_API_URL, temporary_settings

    url = PREFECT_API_URL.value()
    ctx = FlowRunContext.get()
    settings = None
    saved_env = os.environ.get("PREFECT_API_URL")
    if not url and ctx is not None and ctx.client is not None:
        # Prefect started a temporary server for this flow run: share it with the workers
        url = str(ctx.client.api_url).rstrip("/")
        settings = temporary_settings(updates={PREFECT_API_URL: url})
        settings.__enter__()
        os.environ["PREFECT_API_URL"] = url
    t0 = time.perf_counter()
    try:
        with make_task_runner(cfg) as runner:
            log.debug("fan-out: %s task runner started in %.1f s", cfg.kind, time.perf_counter() - t0)
            try:
                yield runner
            finally:
                t1 = time.perf_counter()
                if hasattr(runner, "client") and getattr(runner, "_client", None) is not None:
                    try:
                        runner.client.run(_flush_worker)
                    except Exception as err:  # noqa: BLE001 (a worker already gone has nothing to send)
                        log.debug("could not flush the Dask workers' Prefect queues: %s", err)
                log.debug("fan-out: workers flushed in %.1f s", time.perf_counter() - t1)
                t1 = time.perf_counter()
        log.debug("fan-out: %s task runner stopped in %.1f s", cfg.kind, time.perf_counter() - t1)
    finally:
        if settings is not None:
            settings.__exit__(None, None, None)
            if saved_env is None:
                os.environ.pop("PREFECT_API_URL", None)
            else:
                os.environ["PREFECT_API_URL"] = saved_env


def _flush_worker() -> None:
    from flows.api import flush_prefect

    if "prefect" in sys.modules:
        flush_prefect()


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
    except BaseException:  # noqa: BLE001 (everything else is worth another try)
        return True
    return False


def retrying(t: Task, cfg: TaskRunnerParams) -> Task:
    """``t`` with the retries and back-off of a ``task_runner`` block, only on transient errors."""
    delays = [cfg.retry_delay_s * 2**k for k in range(cfg.retries)] or 0
    return t.with_options(retries=cfg.retries, retry_delay_seconds=delays, retry_condition_fn=retry_if_transient)


# ----------------------------------------------------------------------------------------- progress
class progress:
    """A progress bar on a terminal; on a log (CI, ``dvc repro > log``) one line per 10 % instead, with
    the seconds since the bar was made (the fan-outs make it before their first submission)."""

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

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.close()


def _submit(runner: Any, task: Task, item: Any, scene: Callable[[Any], str | None] | None, kwargs: dict) -> Any:
    first = _first_parameter(task)
    scene_id = scene(item) if scene is not None else None
    with tags(*([f"scene:{scene_id}"] if scene_id else [])):
        return runner.submit(task, parameters={first: item, **kwargs})


@functools.cache
def _first_parameter_of(fn: Callable) -> str:
    import inspect

    return next(iter(inspect.signature(fn).parameters))


def _first_parameter(task: Task) -> str:
    return _first_parameter_of(task.fn)


def map_with_progress(runner: Any, task: Task, items: Sequence[Any], desc: str, unit: str,
                      key: Callable[[Any], str] = str, scene: Callable[[Any], str | None] | None = None,
                      **kwargs: Any) -> list[Any]:
    """Submit ``task(item, **kwargs)`` for every item to ``runner`` (from :func:`fan_out`), show a
    progress bar, return results in order.  ``scene(item)`` names the item's scene (its tag).

    A unit that still fails after its retries raises here, naming the unit.
    """
    results: list[Any] = [None] * len(items)
    with progress(len(items), desc, unit) as bar:  # timed from the first submission: units run meanwhile
        futures = [_submit(runner, task, item, scene, kwargs) for item in items]
        index = {f.task_run_id: i for i, f in enumerate(futures)}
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
                except Exception:  # noqa: BLE001 (an exception type that takes other arguments)
                    raise err from None
                raise wrapped from err
            bar.update(1)
    return results


def run_cached_chunks(runner: Any, task: Task, chunks: Sequence[Any], write: Callable[[Any, Any], int], desc: str,
                      unit: str, size: Callable[[Any], int], scene: Callable[[Any], str | None] | None = None,
                      computed_facts: Callable[[Any], dict[str, float]] | None = None, **kwargs: Any) -> dict[str, Any]:
    """Submit ``task(chunk, **kwargs)`` for every chunk to ``runner`` and hand each result to
    ``write(result, chunk)`` as it arrives (in the flow's process), with a progress bar over
    ``size(chunk)`` units.

    ``write`` returns the number of rows it wrote.  Returns counts: chunks, chunks served from
    Prefect's result cache (state ``Cached``), chunks computed, rows, and ``fan_out_s`` (wall seconds
    from the first submission to the last result); with ``computed_facts``, also ``computed``: the
    numbers ``computed_facts(result)`` of the computed chunks (not the cached ones), summed (e.g. their
    engine seconds).  On a failure the other chunks are waited for before the error propagates (their
    staging folder is then removed by the caller).
    """
    t0 = time.perf_counter()
    n_cached = n_rows = 0
    computed: dict[str, float] = {}
    with progress(sum(size(c) for c in chunks), desc, unit) as bar:  # timed from the first submission
        submitted = [(_submit(runner, task, c, scene, kwargs), c) for c in chunks]
        by_id = {f.task_run_id: c for f, c in submitted}
        for fut in as_completed([f for f, _ in submitted]):
            chunk = by_id[fut.task_run_id]
            try:
                result = fut.result()
            except Exception:
                wait([f for f, _ in submitted])
                raise
            cached = fut.state.name == "Cached"
            n_cached += cached
            if computed_facts is not None and not cached:
                for k, v in computed_facts(result).items():
                    computed[k] = computed.get(k, 0.0) + v
            n_rows += write(result, chunk)
            bar.update(size(chunk))
    counts: dict[str, Any] = {"n_chunks": len(chunks), "n_chunks_cached": n_cached,
                              "n_chunks_computed": len(chunks) - n_cached, "n_rows": n_rows,
                              "fan_out_s": time.perf_counter() - t0}
    if computed_facts is not None:
        counts["computed"] = computed
    return counts
