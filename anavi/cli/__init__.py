"""The ``anavi`` command: one subcommand per pipeline stage, plus predictions, plan queries and exports.

Each stage subcommand runs its stage's Prefect flow (``flows/<stage>.py``), which reads ``params.yaml``
(``--params``) and writes the ``data/<stage>/`` folder, and writes the run record ``data/<stage>.run.json``
beside it (timings, host, cache hits: what the folder must not hold, so that its bytes depend on the code,
params and inputs alone); ``anavi pipeline`` runs the DVC pipeline as one flow.  The runs report to the
Prefect API of ``PREFECT_API_URL`` when one is set (``prefect server start``), else to one temporary server
per command (:mod:`flows.api`).  Errors in the input are printed as one line naming the file, row or field,
and the command exits with status 2 leaving no partial output.

The package:

* :mod:`anavi.cli` (this file) -- :func:`main`: the Prefect API and Dask prestart, logging, the run record,
  one-line errors and exit codes;
* :mod:`anavi.cli.parser` -- :func:`~anavi.cli.parser.build_parser`: every subcommand, its options and help;
* :mod:`anavi.cli.commands` -- the ``cmd_<command>`` functions of the stages and of ``scenes import``,
  ``materials fit``, ``views export``, ``plan``, ``pipeline`` and ``run-deployment``;
* :mod:`anavi.cli.predict` -- ``anavi predict``: reading panoramas and depth, the ``--grid`` heatmap;
* :mod:`anavi.cli.runtime` -- what the commands share with :func:`main`: the command's Prefect API, running a
  flow on it, reading the params.

The ``cmd_<command>`` functions import their stage's code inside the function: ``anavi --help`` stays fast, and
``tests/code_deps.py`` reads each stage's code from those imports.
"""

from __future__ import annotations

import logging
import os
import re
import sys
import time

from anavi.cli import runtime
from anavi.cli.parser import build_parser
from anavi.cli.runtime import _params

EXIT_BAD_INPUT = 2


def _environment(verbose: bool = False) -> None:
    """Quiet, local defaults for Prefect and DVC (a user's own settings win; Prefect's:
    :func:`flows.api.prefect_defaults`)."""
    from flows.api import prefect_defaults

    os.environ.setdefault("DVC_NO_ANALYTICS", "1")
    prefect_defaults(verbose)


def _logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
    )
    if not verbose:
        from flows.api import quiet_prefect

        for handler in logging.getLogger().handlers:
            handler.addFilter(quiet_prefect)
    for noisy in ("distributed", "trimesh", "matplotlib", "PIL", "asyncio", "httpx", "EventsWorker"):
        logging.getLogger(noisy).setLevel(logging.WARNING)


def _prestart(args) -> None:
    """Start the stage's local Dask cluster now, while the API boots, when its params ask for one
    (:mod:`flows.cluster`; bad params are left to the flow, which reports them)."""
    from anavi.config import ConfigError, Params

    if args.command not in Params.model_fields:
        return
    try:
        cfg = getattr(getattr(_params(args), args.command), "task_runner", None)
    except (ConfigError, OSError):
        return
    if cfg is not None and cfg.kind == "dask" and not cfg.address:
        from flows.cluster import prestart, stage_modules

        prestart(cfg.workers, stage_modules(args.command))


def _uses_prefect(args) -> bool:
    """Whether the command runs a Prefect flow (``train`` and ``pretrain`` only with a configured API; see
    flows/train.py)."""
    if args.command in ("predict", "materials", "schema") or getattr(args, "scenes_command", None) == "import":
        return False
    if (args.command == "plan" and args.scene is not None) or getattr(args, "views_command", None) == "export":
        return False
    if args.command in ("train", "pretrain"):
        from flows.api import configured_api_url

        return configured_api_url() is not None
    return True


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _environment(args.verbose)
    t0, started = time.perf_counter(), time.time()
    try:
        if _uses_prefect(args):
            from flows.api import start_api

            runtime._API = start_api()
            _prestart(args)
        _logging(args.verbose)
        done = args.func(args)
        if isinstance(done, tuple):  # a stage: its run record beside its output folder
            from anavi.io.runs import write_run_record

            stage = " ".join(str(v) for v in (args.command, getattr(args, "model", None)) if v)
            try:
                write_run_record(done[0], stage, done[1], started)
            except OSError as err:  # the stage's output is complete: a missing record is not a failure
                logging.getLogger("anavi").warning("anavi %s: no run record: %s", args.command, err)
    except KeyboardInterrupt:
        print(f"anavi {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `anavi schema labels | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error when stdout is flushed
        return 0
    except (ValueError, FileNotFoundError, KeyError) as err:
        if args.traceback:
            raise
        text = str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)  # KeyError quotes its str
        msg = text.strip().splitlines()[0] if text.strip() else type(err).__name__
        if not re.match(r"anavi [\w-]+: error: ", msg):  # a stage's own line (pipeline) is kept as it is
            msg = f"anavi {args.command}: error: {msg}"
        print(msg, file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:  # the file system refused a write (disk full, read-only): name the file, no traceback
        if args.traceback:
            raise
        msg = (f"{err.filename}: {err.strerror}" if err.filename and err.strerror
               else str(err).removeprefix(f"[Errno {err.errno}] ").strip().splitlines()[0])
        print(f"anavi {args.command}: error: {msg}", file=sys.stderr)
        return 1
    except Exception as err:
        if args.traceback:
            raise
        msg = str(err).strip().splitlines()[0] if str(err).strip() else ""
        print(f"anavi {args.command}: failed: {type(err).__name__}: {msg} (re-run with --traceback)",
              file=sys.stderr)
        return 1
    finally:
        api, runtime._API = runtime._API, None
        if api is not None:
            from flows import cluster

            t1 = time.perf_counter()
            cluster.shutdown()
            logging.getLogger("anavi").debug("early Dask clusters stopped in %.1f s", time.perf_counter() - t1)
            api.close()
    logging.getLogger("anavi").info("anavi %s finished in %.1f s", args.command, time.perf_counter() - t0)
    return 0
