"""The one Prefect API of a run, and running a flow against it.

A flow run needs a Prefect API.  When one is configured (``PREFECT_API_URL``, e.g. a ``prefect server
start`` a person watches, or the server of a deployment's worker), every stage and every Dask worker
reports to it.  When none is configured, :func:`start_api` starts **one** temporary server for the
whole command (a stage, or ``anavi pipeline`` with all its stages) and points ``PREFECT_API_URL`` of
this process and of every child process at it (Dask workers, ``dvc repro``, the stages it starts), so
that no worker starts a server of its own.  Its database is ``$PREFECT_HOME/prefect.db``, so a later
``prefect server start`` with the same ``PREFECT_HOME`` shows these runs too.

The server is started *before* Prefect is imported (it boots while this process imports Prefect, the
library and the flow) and stopped cleanly after the run's events and logs have been sent: no
"Error flushing events" at exit.  This module imports Prefect only inside functions.
"""

from __future__ import annotations

import atexit
import logging
import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Self

log = logging.getLogger("anavi")

#: Seconds a temporary server may take to answer (a busy 2-core machine needs far more than Prefect's 20 s).
STARTUP_TIMEOUT_S = float(os.environ.get("ANAVI_API_STARTUP_TIMEOUT_S", "180"))
#: Environment of a stage started by the pipeline flow: its flow run becomes a child of this task run.
PARENT_TASK_RUN_ENV = "ANAVI_PARENT_TASK_RUN_ID"
#: Environment of a stage started by the pipeline flow: extra tags of its flow run (comma separated).
RUN_TAGS_ENV = "ANAVI_RUN_TAGS"


def prefect_defaults(verbose: bool = False) -> None:
    """Environment defaults of a command that runs flows (a user's own settings win); call it before
    Prefect is imported.

    Everything goes to the Prefect API (the run logs a person sees in the UI): Prefect's own lines and
    anavi's, also from Dask workers.  The terminal stays quiet: anavi prints its progress and one line
    per error itself (``verbose`` shows Prefect's lines too; see :func:`quiet_prefect`).
    """
    os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
    os.environ.setdefault("DO_NOT_TRACK", "1")
    os.environ.setdefault("PREFECT_HOME", str(Path.cwd() / ".prefect"))
    os.environ.setdefault("PREFECT_LOGGING_LEVEL", "INFO")
    os.environ.setdefault("PREFECT_LOGGING_HANDLERS_CONSOLE_LEVEL", "INFO" if verbose else "CRITICAL")
    os.environ.setdefault("PREFECT_LOGGING_EXTRA_LOGGERS", "anavi")
    os.environ.setdefault("PREFECT_LOGGING_TO_API_WHEN_MISSING_FLOW", "ignore")
    # a temporary server Prefect starts itself takes over 20 s (Prefect's default limit) on 2 busy cores
    os.environ.setdefault("PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS", "180")
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "warning")


#: Loggers of Prefect's client services that are not under ``prefect.``
_PREFECT_SERVICES = ("EventsWorker", "APILogWorker")


def quiet_prefect(record: logging.LogRecord) -> bool:
    """Console filter: Prefect's records only when critical (they all reach the run logs in the API)."""
    ours = not record.name.startswith("prefect") and record.name not in _PREFECT_SERVICES
    return ours or record.levelno >= logging.CRITICAL


#: URLs of the temporary servers this process started and stopped: Prefect's settings, read when Prefect was
#: imported while one of them was in ``PREFECT_API_URL``, may still name it; it is not a configured API.
_STOPPED_URLS: set[str] = set()


def configured_api_url() -> str | None:
    """The Prefect API this process is configured for (environment, Prefect profile or Prefect's settings
    context), or None.  Imports Prefect only when it is imported already or a profiles file exists.  A
    temporary server this process has stopped (a second command in one process, e.g. a test) is not one."""
    if "prefect" not in sys.modules:
        if os.environ.get("PREFECT_API_URL"):
            return os.environ["PREFECT_API_URL"]
        home = Path(os.environ.get("PREFECT_HOME") or "~/.prefect").expanduser()
        if not Path(os.environ.get("PREFECT_PROFILES_PATH") or home / "profiles.toml").expanduser().is_file():
            return None
    from prefect.settings import PREFECT_API_URL

    url = PREFECT_API_URL.value() or None
    return None if url in _STOPPED_URLS else url


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _die_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` that has the child get SIGTERM when its parent dies (Linux ``PR_SET_PDEATHSIG``),
    or None elsewhere.  libc is loaded here, in the parent: the child only makes the call."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes
    import signal

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    pr_set_pdeathsig, sigterm = 1, int(signal.SIGTERM)

    def preexec() -> None:
        prctl(pr_set_pdeathsig, sigterm)

    return preexec


def _healthy(url: str) -> bool:
    try:
        with urllib.request.urlopen(f"{url}/health", timeout=2) as r:
            return r.status == 200
    except (urllib.error.URLError, OSError, ValueError):
        return False


#: How often the watchdog of a stage asks the API whether it is there (s), and after how many failed
#: answers in a row the stage stops.
WATCH_INTERVAL_S = float(os.environ.get("ANAVI_API_WATCH_INTERVAL_S", "1.0"))
WATCH_FAILURES = 3


class ApiWatchdog:
    """Stops a stage with one line when its Prefect API goes away mid-run.

    Without it, Prefect's client keeps trying (task states, concurrency leases, logs, events) for minutes
    and prints a screenful of errors before the stage fails.  A thread asks ``<api>/health`` every
    :data:`WATCH_INTERVAL_S` s.  At the first failed answer it mutes the process's stderr (Prefect's error
    lines); when :data:`WATCH_FAILURES` answers in a row have failed it prints one line (``anavi <stage>:
    error: the Prefect API at <url> stopped answering ...``) on the real stderr, stops this process's
    child processes (local Dask workers) and exits with status 1 at once.  Nothing is swapped into the
    output folder (the staging folder is removed by the next run); every unit that had finished is in the
    result cache, so the next run computes only the rest.  An answer in between unmutes stderr.
    """

    def __init__(self, stage: str, url: str | None):
        import threading

        self.stage, self.url = stage, url
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="anavi-api-watchdog", daemon=True)
        self._muted_fd: int | None = None

    def __enter__(self) -> Self:
        if self.url and _healthy(self.url):  # watch only an API that is there now
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self._unmute()

    def _mute(self) -> None:
        if self._muted_fd is None:
            sys.stderr.flush()
            self._muted_fd = os.dup(2)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 2)
            os.close(devnull)

    def _unmute(self) -> None:
        if self._muted_fd is not None:
            os.dup2(self._muted_fd, 2)
            os.close(self._muted_fd)
            self._muted_fd = None

    def _watch(self) -> None:
        failures = 0
        while not self._stop.wait(WATCH_INTERVAL_S):
            if _healthy(self.url):
                failures = 0
                self._unmute()
                continue
            failures += 1
            self._mute()
            if failures >= WATCH_FAILURES and not self._stop.is_set():
                self._abort()

    def _abort(self) -> None:
        import multiprocessing

        msg = (f"anavi {self.stage}: error: the Prefect API at {self.url} stopped answering; the stage stopped "
               "and wrote nothing (its finished units are in the result cache: run it again)\n")
        os.write(self._muted_fd if self._muted_fd is not None else 2, msg.encode())
        for child in multiprocessing.active_children():  # local Dask nannies and their workers
            child.kill()
        os._exit(1)


class LocalApi:
    """A temporary Prefect API server (uvicorn running Prefect's server app, as Prefect's own temporary
    server does) on a free loopback port, started in the background.

    ``url`` is known at once; :meth:`wait` blocks until the server answers.  ``close`` sends what the
    Prefect clients of this process still hold (events, logs) and stops the server.
    """

    def __init__(self, timeout_s: float = STARTUP_TIMEOUT_S):
        self.timeout_s = timeout_s
        self.process: subprocess.Popen | None = None
        self._ready = self._closed = False
        self._settings_ctx = None
        self._stderr = None
        self._saved_env = os.environ.get("PREFECT_API_URL")
        self._t0 = time.perf_counter()
        self._launch()
        os.environ["PREFECT_API_URL"] = self.url  # this process (if Prefect is not imported yet) and children
        atexit.register(self.close)

    def _launch(self) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}/api"
        import importlib.util

        spec = importlib.util.find_spec("prefect")
        app_dir = str(Path(spec.origin).parent.parent) if spec and spec.origin else None
        env = {k: v for k, v in os.environ.items() if k != "PREFECT_API_URL"}
        # what Prefect's own temporary server sets: no UI; server-side services of an ephemeral server
        env.update(PREFECT_UI_ENABLED="0", PREFECT__SERVER_EPHEMERAL="1", PREFECT__SERVER_FINAL="1")
        env.setdefault("PREFECT_API_BLOCKS_REGISTER_ON_START", "false")  # no block types: saves seconds
        cmd = [sys.executable, "-m", "uvicorn", *(["--app-dir", app_dir] if app_dir else []), "--factory",
               "prefect.server.api.server:create_app", "--host", "127.0.0.1", "--port", str(self.port),
               "--log-level", "error", "--lifespan", "on"]
        import tempfile

        if self._stderr is not None:
            self._stderr.close()
        # its messages go to a file (a pipe nobody reads could fill up and stall the server in a long run)
        self._stderr = tempfile.TemporaryFile()  # noqa: SIM115 (open as long as the server runs)
        # a session of its own, so that Ctrl-C stops the command (which then records the run as crashed and
        # stops the server) rather than the server first; told (Linux) to stop when this process dies
        self.process = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                        stderr=self._stderr, start_new_session=True,
                                        preexec_fn=_die_with_parent())  # noqa: PLW1509 (one libc call)

    def wait(self) -> str:
        """Block until the server answers; its API URL.  RuntimeError when it does not start in time."""
        if self._ready:
            return self.url
        deadline = time.perf_counter() + self.timeout_s
        while not _healthy(self.url):
            code = self.process.poll() if self.process else None
            if code == 3:  # uvicorn: the port was taken meanwhile; another one
                self._launch()
                os.environ["PREFECT_API_URL"] = self.url
                continue
            if code is not None:
                self._stderr.seek(0)
                err = self._stderr.read().decode(errors="replace").strip().splitlines()
                self.process = None
                raise RuntimeError(f"the temporary Prefect server exited with status {code}"
                                   + (f": {err[-1]}" if err else ""))
            if time.perf_counter() > deadline:
                self.close()
                raise RuntimeError(f"the temporary Prefect server did not answer within {self.timeout_s:.0f} s "
                                   "(set ANAVI_API_STARTUP_TIMEOUT_S, or PREFECT_API_URL to a running server)")
            time.sleep(0.05)
        self._ready = True
        if "prefect" in sys.modules:  # imported before the URL was known (e.g. in a test session)
            from prefect.settings import PREFECT_API_URL, get_current_settings, temporary_settings

            if get_current_settings().api.url != self.url:
                self._settings_ctx = temporary_settings(updates={PREFECT_API_URL: self.url})
                self._settings_ctx.__enter__()
        log.debug("temporary Prefect API at %s after %.1f s", self.url, time.perf_counter() - self._t0)
        return self.url

    def close(self) -> None:
        """Send the events and logs still queued in this process, then stop the server."""
        if self._closed:
            return
        self._closed = True
        _STOPPED_URLS.add(self.url)
        t0 = time.perf_counter()
        if self._ready and self.process is not None and self.process.poll() is None:  # (Ctrl-C stops it too)
            flush_prefect()
        t1 = time.perf_counter()
        proc, self.process = self.process, None
        if proc is not None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self._stderr.close()
        log.debug("temporary Prefect API: flushed in %.1f s, stopped in %.1f s", t1 - t0, time.perf_counter() - t1)
        if self._settings_ctx is not None:
            self._settings_ctx.__exit__(None, None, None)
            self._settings_ctx = None
        if self._saved_env is None:
            os.environ.pop("PREFECT_API_URL", None)
        else:
            os.environ["PREFECT_API_URL"] = self._saved_env
        atexit.unregister(self.close)


class ConfiguredApi:
    """A Prefect API that runs anyway (``PREFECT_API_URL``): nothing to start or stop."""

    def __init__(self, url: str):
        self.url = url

    def wait(self) -> str:
        return self.url

    def close(self) -> None:
        if "prefect" in sys.modules:
            flush_prefect()


def start_api() -> LocalApi | ConfiguredApi:
    """The configured Prefect API, or a temporary one started now in the background (see module doc)."""
    url = configured_api_url()
    return ConfiguredApi(url) if url else LocalApi()


def flush_prefect() -> None:
    """Send everything this process's Prefect clients still queue (events, run logs), waiting for it.

    Safe in a thread that runs an event loop (a Dask worker's): the wait then happens in a helper thread.
    """
    import asyncio
    import threading

    try:
        asyncio.get_running_loop()
    except RuntimeError:
        _drain()
        return
    helper = threading.Thread(target=_drain, name="anavi-flush-prefect")
    helper.start()
    helper.join(timeout=60)


def _drain() -> None:
    from prefect.events.worker import EventsWorker
    from prefect.logging.handlers import APILogWorker

    for worker in (APILogWorker, EventsWorker):
        try:
            worker.drain_all(timeout=30)
        except Exception as err:  # noqa: BLE001 (a server already gone must not fail a finished run)
            log.debug("could not flush Prefect %s: %s", worker.__name__, err)


def run(flow, **parameters: Any) -> Any:
    """Run ``flow`` with ``parameters`` in this process and return its result.

    A failed run raises its exception (a bad input: the one-line error its state message shows).  Under
    the pipeline flow (:data:`PARENT_TASK_RUN_ENV` set) the run is created as a child of the pipeline's
    task run and tagged with :data:`RUN_TAGS_ENV`, so the UI shows it inside the pipeline run.
    """
    parent = os.environ.get(PARENT_TASK_RUN_ENV)
    extra_tags = [t for t in os.environ.get(RUN_TAGS_ENV, "").split(",") if t]
    if not parent:
        from prefect import tags

        with tags(*extra_tags):
            state = flow(**parameters, return_state=True)
        return state.result()
    from uuid import UUID

    from prefect import get_client
    from prefect.flow_engine import run_flow_sync

    with get_client(sync_client=True) as client:
        flow_run = client.create_flow_run(flow, parameters=flow.serialize_parameters(parameters),
                                          tags=extra_tags, parent_task_run_id=UUID(parent))
    state = run_flow_sync(flow, flow_run=flow_run, parameters=parameters, return_type="state")
    return state.result()


def script(entrypoint: str, argv: Sequence[str] | None = None, present: Callable[[Any], str] | None = None) -> int:
    """``python -m flows.<stage>``: run the flow ``module:name`` with its parameters given as
    ``--name value`` options (``--overrides`` as JSON); one-line errors, exit 2 on bad input.

    The flow is imported by its module's name (not as ``__main__``), so that its tasks reach Dask
    workers by reference.  Returns the exit status.
    """
    import argparse
    import importlib
    import inspect
    import json

    prefect_defaults()  # before Prefect is imported (with the flow's module)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)-7s %(name)s: %(message)s",
                        datefmt="%H:%M:%S")
    for handler in logging.getLogger().handlers:
        handler.addFilter(quiet_prefect)
    api = start_api()  # boots while the flow's module is imported
    try:
        module, _, name = entrypoint.partition(":")
        flow = getattr(importlib.import_module(module), name)
        parser = argparse.ArgumentParser(prog=f"python -m {module}",
                                         description=(flow.description or "").split("\n")[0])
        for pname, p in inspect.signature(flow.fn).parameters.items():
            default = None if p.default is inspect.Parameter.empty else p.default
            structured = any(t in str(p.annotation) for t in ("dict", "list", "bool"))
            kind = json_argument if structured or isinstance(default, (dict, list, bool)) else str
            if isinstance(default, (int, float)) and not isinstance(default, bool):
                kind = type(default)
            parser.add_argument(f"--{pname.replace('_', '-')}", dest=pname, type=kind, default=default,
                                required=p.default is inspect.Parameter.empty,
                                help=f"default: {json.dumps(default)}" + (" (JSON)" if kind is json_argument else ""))
        args = vars(parser.parse_args(argv))
        api.wait()
        result = run(flow, **args)
    except (ValueError, FileNotFoundError, KeyError) as err:
        line = one_line(err)
        print(line if line.startswith("anavi ") else f"anavi {flow.name}: error: {line}", file=sys.stderr)
        return 2
    finally:
        api.close()
    print(present(result) if present else f"{flow.name}: {json.dumps(result, default=str)[:2000]}")
    return 0


def json_argument(text: str) -> Any:
    """An option's value read as JSON (``--overrides '{"bootstrap": 100}'``); argparse's one-line error
    (the option, what JSON wanted, an example) otherwise."""
    import argparse
    import json

    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not JSON ({err.msg} at character {err.pos} of {text!r}); "
                                         "give e.g. '{\"bootstrap\": 100}' or 'null'") from None


def one_line(err: BaseException) -> str:
    """The first line of an error's message (its type's name when it has none)."""
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def with_api(argv: Sequence[str]) -> int:
    """``python -m flows.api CMD [ARG ...]``: run the command ``CMD`` with one Prefect API for every flow
    run it starts (``make repro`` runs ``dvc repro`` so: its stages then share one temporary server instead
    of booting one each).  A configured API (``PREFECT_API_URL``) is used as it is.  When ``./params.yaml``
    asks for local Dask clusters, they are started once too, their workers warm with every Dask stage's
    modules, and shared with the stages (:func:`flows.cluster.share`).  Returns the command's exit status
    (127 when it cannot be started, 2 without a command)."""
    if not argv:
        print("usage: python -m flows.api CMD [ARG ...]  (run CMD with one Prefect API for all its stages)",
              file=sys.stderr)
        return 2
    from flows import cluster

    prefect_defaults()
    api = start_api()
    saved = os.environ.get(cluster.SHARED_ENV)
    try:
        sizes = dask_worker_counts(Path("params.yaml"))
        if sizes:  # started while the server boots; their workers get PREFECT_API_URL from this environment
            t0 = time.perf_counter()
            shared = cluster.share(sizes, [m for s in cluster.DASK_STAGES for m in cluster.stage_modules(s)])
            log.debug("flows.api: Dask clusters %s up and warm in %.1f s", shared, time.perf_counter() - t0)
        url = api.wait()
        log.debug("flows.api: %s reports to %s", argv[0], url)
        try:
            return subprocess.call(list(argv))  # PREFECT_API_URL is in this process's environment
        except OSError as err:
            print(f"python -m flows.api: error: cannot run {argv[0]!r}: {err.strerror or err}", file=sys.stderr)
            return 127
    except RuntimeError as err:  # the temporary server did not start
        print(f"python -m flows.api: error: {one_line(err)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        cluster.shutdown()
        if saved is None:
            os.environ.pop(cluster.SHARED_ENV, None)
        else:
            os.environ[cluster.SHARED_ENV] = saved
        api.close()


def dask_worker_counts(params_path: Path) -> list[int]:
    """The worker counts of the local Dask clusters the stages of a params file ask for (``task_runner``
    blocks of kind ``dask`` without an ``address``); none when the file is missing or invalid (each stage
    then reports its own params error)."""
    if not params_path.is_file():
        return []
    from anavi.config import ConfigError, Params, load_params

    try:
        params = load_params(params_path)
    except (ConfigError, OSError, ValueError):
        return []
    runners = [getattr(getattr(params, name), "task_runner", None) for name in Params.model_fields]
    return sorted({r.workers for r in runners if r is not None and r.kind == "dask" and not r.address})


if __name__ == "__main__":
    sys.exit(with_api(sys.argv[1:]))
