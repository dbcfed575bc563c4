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
class Fanned:
    """What a stage's finish function gets (:func:`run_stage`).

    Attributes
    ----------
    params
        The validated params of the run.
    planned
        What the plan function returned (the units, or what they are made of).
    units
        The units that were fanned out, in the plan's order.
    rows
        The units' results in that order; for a stage that writes each result as it arrives (``write``), the
        counts of :func:`run_cached_chunks` instead (chunks, cached, computed, rows, ``fan_out_s``).
    tmp
        The staging folder (absolute) that replaces the output folder when the finish succeeds.
    runner
        The started task runner (for a second fan-out, as ``evaluate``'s maps).
    t0
        ``time.perf_counter()`` before the plan; ``plan_s``: seconds the plan took.
    """

    params: Params
    planned: Any
    units: Sequence[Any]
    rows: Any
    tmp: Path
    runner: Any
    t0: float
    plan_s: float


@dataclass(frozen=True)
class StageRun:
    """What :func:`run_stage` did: the validated params, the output folder (absolute), what the plan returned,
    the units' results (:attr:`Fanned.rows`), what the finish function returned and the seconds from the start
    of the plan to the end of the finish."""

    params: Params
    out: Path
    planned: Any
    rows: Any
    finished: Any
    seconds: float


def run_stage(name: str, task: Task, params_path: str, out_dir: str, overrides: dict[str, Any] | None, *,
              plan: Callable[[Params], Any], unit_kwargs: Callable[[Params, Path, Any], dict[str, Any]],
              finish: Callable[[Fanned], Any], units: Callable[[Any, Params], Sequence[Any]] | None = None,
              key: Callable[[Any], str] = str, scene: Callable[[Any], str | None] | None = None,
              task_runner: Callable[[Params], TaskRunnerParams] | None = None, retry: bool = True,
              write: Callable[[Any, Any, Params, Path], int] | None = None, size: Callable[[Any, Params], int] | None = None,
              computed_facts: Callable[[Any], dict[str, float]] | None = None) -> StageRun:
    """The body of every stage flow that fans tasks out: params -> plan -> run -> map -> finish.

    The stage's registry entry (:data:`anavi.stages.registry.STAGES`) names the progress bar's unit and the
    params field of the task runner (``task_runner`` overrides it).  ``plan(params)`` says what there is to do
    (before the staging folder exists: bad input fails here, before any task) and ``units(planned, params)``
    lists the units (default: the plan itself); ``task(unit, **unit_kwargs(params, staging folder, planned))``
    does one, with the runner's retries on transient errors unless ``retry`` is False.  Results come back in the
    plan's order (:func:`map_with_progress`); with ``write``, each is handed to ``write(result, unit, params,
    staging folder)`` as it arrives instead, counting Prefect cache hits, with a bar over ``size(unit, params)``
    (:func:`run_cached_chunks`).  ``finish(Fanned)`` writes the stage's tables; the staging folder replaces
    ``out_dir`` when every unit and the finish succeeded.
    """
    entry = STAGES[name]
    params, ptag = stage_params(params_path, name, overrides)
    # absolute paths: a task may run in another process or on another machine
    out = Path(out_dir).resolve()
    t0 = time.perf_counter()
    planned = plan(params)
    todo = list(units(planned, params) if units is not None else planned)
    plan_s = time.perf_counter() - t0
    runner_cfg = task_runner(params) if task_runner is not None else _field(params, entry.task_runner)
    with stage_run(name, ptag, out, runner_cfg) as (tmp, runner):
        fn = retrying(task, runner_cfg) if retry else task
        if write is None:
            rows = map_with_progress(runner, fn, todo, name, entry.unit_label, key=key, scene=scene,
                                     **unit_kwargs(params, tmp, planned))
        else:
            rows = run_cached_chunks(runner, fn, todo, lambda result, unit: write(result, unit, params, tmp), name,
                                     entry.unit_label, size=(lambda u: size(u, params)) if size is not None else (lambda _: 1), scene=scene,
                                     computed_facts=computed_facts, **unit_kwargs(params, tmp, planned))
        finished = finish(Fanned(params, planned, todo, rows, tmp, runner, t0, plan_s))
    return StageRun(params, out, planned, rows, finished, time.perf_counter() - t0)


# ------------------------------------------------------------------------------------ a flow from the registry
def import_dotted(dotted: str) -> Any:
    """The object of a dotted name ``package.module.name`` (or ``package.module:name``)."""
    import importlib

    module, _, name = dotted.replace(":", ".").rpartition(".")
    return getattr(importlib.import_module(module), name)


def _unit_scene(unit: Any) -> str | None:
    """The scene a unit belongs to (its ``scene_id`` key or attribute), for its tag and its task run's name."""
    return unit.get("scene_id") if isinstance(unit, dict) else getattr(unit, "scene_id", None)


def uniform_flow(name: str) -> Any:
    """The Prefect flow of a stage whose registry entry names its plan / unit / finish functions and which
    follows their plain form (``flows/uniform.py`` holds these flows; a new stage needs no flow code):

    * ``plan(cfg, **dirs) -> list of units`` -- ``cfg`` the stage's params block, ``dirs`` the absolute paths
      of the folders it reads, by flow parameter (``scenes_dir=...``);
    * ``unit(unit, cfg=cfg, out_dir=staging folder, **dirs) -> row`` -- one unit (a task, with retries);
    * ``finish(rows, cfg, staging folder) -> summary`` -- the stage's tables.

    The flow's parameters are ``params_path``, one ``<input>_dir`` per input of the entry (default: its
    folder), ``out_dir`` (default: the entry's output folder) and ``overrides``; it returns what ``finish``
    returned.  The task is named after the unit function (``build-poses``), its runs after the unit's scene.
    """
    import inspect

    from prefect import flow, task

    entry = STAGES[name]
    if not (entry.plan and entry.unit and entry.finish):
        raise ValueError(f"stage {name!r} names no plan/unit/finish functions in the registry")
    unit_fn = import_dotted(entry.unit)
    task_name = unit_fn.__name__.replace("_", "-")

    def run_name() -> str:
        from prefect.runtime import task_run

        first = next(iter(task_run.parameters.values()), None)
        scene_id = _unit_scene(first)
        return f"{task_name}-{scene_id}" if scene_id else task_name

    unit_task = task(unit_fn, name=task_name, task_run_name=run_name)
    inputs = [inp for inp in entry.inputs if inp.flow]

    def body(params_path: str = "params.yaml", out_dir: str = entry.out, overrides: dict[str, Any] | None = None,
             **dirs: str) -> Any:
        # absolute paths: a task may run in another process or on another machine
        folders = {inp.param: str(Path(dirs.get(inp.param, inp.path)).resolve()) for inp in inputs}
        run = run_stage(name, unit_task, params_path, out_dir, overrides,
                        plan=lambda p: import_dotted(entry.plan)(getattr(p, name), **folders),
                        unit_kwargs=lambda p, tmp, _: {"cfg": getattr(p, name), "out_dir": str(tmp), **folders},
                        finish=lambda done: import_dotted(entry.finish)(done.rows, getattr(done.params, name),
                                                                        done.tmp),
                        key=lambda u: _unit_scene(u) or str(u), scene=_unit_scene)
        log.info("%s: %d %ss into %s in %.1f s", name, len(run.rows), entry.unit_label or "unit", run.out,
                 run.seconds)
        return run.finished

    P = inspect.Parameter
    body.__signature__ = inspect.Signature(
        [P("params_path", P.POSITIONAL_OR_KEYWORD, default="params.yaml", annotation=str),
         # keyword-only: Prefect passes them by name, into ``**dirs`` where they are folders
         *(P(inp.param, P.KEYWORD_ONLY, default=inp.path, annotation=str) for inp in inputs),
         P("out_dir", P.KEYWORD_ONLY, default=entry.out, annotation=str),
         P("overrides", P.KEYWORD_ONLY, default=None, annotation=dict[str, Any] | None)],
        return_annotation=Any)
    body.__name__ = body.__qualname__ = name
    body.__module__ = "flows.uniform"
    body.__doc__ = (f"The ``{name}`` stage: {entry.help_text}.\n\nParameters: ``params_path`` (its ``{name}`` "
                    f"block), {', '.join(f'``{i.param}``' for i in inputs) or 'no input folders'}, ``out_dir`` "
                    f"(default {entry.out}; replaced only when every unit succeeded) and ``overrides`` (keys of the "
                    f"``{name}`` block for this run).")
    return flow(name=name)(stage_flow(name)(body))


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
