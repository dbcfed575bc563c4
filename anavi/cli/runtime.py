"""What the ``cmd_<command>`` functions share with :func:`anavi.cli.main`: the command's Prefect API, running a
stage's flow against it, reading the params file of ``--params`` and picking a run's facts for its run record.
"""

from __future__ import annotations

#: The Prefect API of this command (:func:`flows.api.start_api`), started in ``main`` before any import of
#: Prefect so that a temporary server boots while the command imports the library and its flow.
_API = None


def _run(flow, **parameters):
    """Run a stage's flow against this command's Prefect API; its result (bad input raises)."""
    from flows.api import run

    if _API is not None:
        _API.wait()
    return run(flow, **parameters)


def _params(args):
    from anavi.config import load_params

    return load_params(args.params)


def _facts(summary: dict, *keys: str) -> dict:
    """The facts of a stage run (timings, cache hits) in ``summary`` that go to its run record."""
    return {k: summary[k] for k in keys if k in summary}
