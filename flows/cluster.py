"""Local Dask clusters started early: at the start of a command, while its Prefect API boots.

A stage on a local Dask cluster would otherwise start it only once its flow runs, after the API
answers, and each worker would import Prefect and the stage's libraries only at its first task.
:func:`prestart` starts the cluster in a background thread at once and has each worker import the
stage's modules; :func:`take` hands its address to the flow's task runner (``flows.runner``), which
then connects to it instead of starting another; :func:`shutdown` stops what was started.  No Prefect
here, so that the cluster starts before Prefect is imported.
"""

from __future__ import annotations

import importlib
import logging
import threading
import time
from collections.abc import Sequence

log = logging.getLogger("anavi")

_STARTED: dict[int, _Early] = {}
_LOCK = threading.Lock()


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
    importing the modules ``warm``."""
    with _LOCK:
        if workers not in _STARTED:
            _STARTED[workers] = _Early(workers, warm)


def take(workers: int) -> str | None:
    """The scheduler address of the early cluster of ``workers`` processes (waiting for it), or None."""
    with _LOCK:
        early = _STARTED.get(workers)
    return early.address() if early is not None else None


def shutdown() -> None:
    """Stop every early cluster."""
    with _LOCK:
        started = list(_STARTED.values())
        _STARTED.clear()
    for early in started:
        early.thread.join()
        if early.cluster is not None:
            early.cluster.close()
