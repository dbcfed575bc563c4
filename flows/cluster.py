"""Local Dask clusters started early: at the start of a command, while its Prefect API boots.

A stage on a local Dask cluster would otherwise start it only once its flow runs, after the API
answers, and each worker would import Prefect and the stage's libraries only at its first task.
:func:`prestart` starts the cluster in a background thread at once and has each worker import the
stage's modules; :func:`take` hands its address to the flow's task runner (``flows.runner``), which
then connects to it instead of starting another; :func:`shutdown` stops what was started.  No Prefect
here, so that the cluster starts before Prefect is imported.

A command that starts other commands (``python -m flows.api dvc repro``, what ``make repro`` runs) can
start the clusters once for all of them: :func:`share` starts them, warms their workers with every Dask
stage's modules and names them in ``ANAVI_DASK_CLUSTERS`` (``<workers>=<address>@<working directory>``,
comma separated) for its children.  A stage started there with the same number of workers and the same
working directory (relative paths in its units resolve alike) connects to that cluster: no workers to
start and warm per stage.  What a unit computes does not depend on the cluster that runs it.
"""

from __future__ import annotations

import importlib
import logging
import os
import threading
import time
from collections.abc import Sequence

log = logging.getLogger("anavi")

_STARTED: dict[int, _Early] = {}
_LOCK = threading.Lock()

#: Environment naming the clusters a parent command shares with its children (:func:`share`).
SHARED_ENV = "ANAVI_DASK_CLUSTERS"
#: The stages that run on Dask in the embedded default: what a shared cluster's workers import at once.
DASK_STAGES = ("rir", "views", "maps")


def stage_modules(stage: str) -> list[str]:
    """The modules a stage's Dask tasks need (a worker imports them before its first task)."""
    return [f"flows.{stage}", f"anavi.stages.{stage}"]


def shared(workers: int) -> str | None:
    """The scheduler address of a cluster of ``workers`` processes that a parent command shares
    (``ANAVI_DASK_CLUSTERS``) for this working directory, or None."""
    for entry in filter(None, (e.strip() for e in os.environ.get(SHARED_ENV, "").split(","))):
        size, _, rest = entry.partition("=")
        address, _, cwd = rest.rpartition("@")
        if size.strip() == str(workers) and address and cwd == os.getcwd():
            return address
    return None


#: Dask settings of the clusters started here: no statistical profiler (10 ms samples), a 1 s event-loop tick
#: and a 5 s system monitor (both feed only the dashboard and its warnings), memory checked every second, no
#: active memory manager (units share no data).  Idle, 2 workers and their scheduler then take about 1.5 % of
#: one core instead of 14 %: what a cluster shared by a whole ``make repro`` costs the stages beside it.
QUIET_DASK = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.active-memory-manager.start": False,
}


def quiet_dask() -> None:
    """Apply :data:`QUIET_DASK` where not set otherwise: in this process's Dask config (the nannies pass it on
    to their workers) and in the environment (``DASK_*``, read by every process started from here)."""
    import dask

    for key, value in QUIET_DASK.items():
        env = "DASK_" + key.upper().replace(".", "__").replace("-", "_")
        if env not in os.environ:
            os.environ[env] = str(value)
            dask.config.set({key: value})


def _warm(modules: Sequence[str]) -> None:
    """On a worker: import what the stage's tasks need (their first task then starts at once)."""
    for name in ("prefect.task_engine", *modules):
        importlib.import_module(name)


class _Early:
    def __init__(self, workers: int, warm: Sequence[str]):
        self.workers, self.warm = workers, tuple(warm)
        self.cluster = None
        self.error: BaseException | None = None
        self._t0 = time.perf_counter()
        self.thread = threading.Thread(target=self._start, name="anavi-prestart-dask", daemon=True)
        self.thread.start()

    def _start(self) -> None:
        try:
            from distributed import Client, LocalCluster

            quiet_dask()
            self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None)
            with Client(self.cluster) as client:
                workers = list(client.scheduler_info()["workers"])
                client.gather([client.submit(_warm, self.warm, workers=[w], allow_other_workers=False, pure=False)
                               for w in workers])
            log.debug("prestart: %d Dask workers up and warm after %.1f s", self.workers,
                      time.perf_counter() - self._t0)
        except Exception as err:  # noqa: BLE001 (the flow then starts its own cluster, and reports errors)
            self.error = err
            log.debug("prestart: no early Dask cluster: %s", err)

    def address(self) -> str | None:
        self.thread.join()
        return self.cluster.scheduler_address if self.cluster is not None and self.error is None else None


def prestart(workers: int, warm: Sequence[str] = ()) -> None:
    """Start a local cluster of ``workers`` single-threaded processes in the background, each worker
    importing the modules ``warm`` (nothing when a parent command shares one of that size)."""
    if shared(workers):
        return
    with _LOCK:
        if workers not in _STARTED:
            _STARTED[workers] = _Early(workers, warm)


def take(workers: int) -> str | None:
    """The scheduler address of the shared or early cluster of ``workers`` processes (waiting for it), or
    None."""
    if address := shared(workers):
        return address
    with _LOCK:
        early = _STARTED.get(workers)
    return early.address() if early is not None else None


def share(sizes: Sequence[int], warm: Sequence[str] = ()) -> dict[int, str]:
    """Start a local cluster per worker count in ``sizes`` (in the background, as :func:`prestart`) and
    name them in ``ANAVI_DASK_CLUSTERS`` of this process, so that the commands it starts use them.
    Returns {workers: scheduler address} of those that started (a cluster that fails to start is left
    out: its stages then start their own).  Stop them with :func:`shutdown`."""
    sizes = sorted(set(sizes) - {n for n in sizes if shared(n)})
    for n in sizes:
        prestart(n, warm)
    addresses = {n: a for n in sizes if (a := take(n))}
    entries = [e for e in os.environ.get(SHARED_ENV, "").split(",") if e]
    os.environ[SHARED_ENV] = ",".join([*entries, *(f"{n}={a}@{os.getcwd()}" for n, a in addresses.items())])
    return addresses


def shutdown() -> None:
    """Stop every early cluster."""
    with _LOCK:
        started = list(_STARTED.values())
        _STARTED.clear()
    for early in started:
        early.thread.join()
        if early.cluster is not None:
            early.cluster.close()
