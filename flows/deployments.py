"""Runs of the deployments of ``prefect.yaml`` (``prefect deploy --all``), started through the API.

:func:`run_deployment` is what ``anavi run-deployment`` does: check that the deployment and its work
pool exist, start a flow run, wait for it and return its final state.  A run against a work pool that
does not exist (deleted after ``prefect deploy``: the deployment then has none) would wait for a worker
forever; instead it is created ``Failed`` at once with a one-line error naming the pool (and how to create
it) as its state message, and nothing runs.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from typing import Any


def parse_parameters(items: Sequence[str]) -> dict[str, Any]:
    """``KEY=VALUE`` options as flow parameters (VALUE parsed as JSON, else kept as a string)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--param {item!r}: expected KEY=VALUE")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def missing_pool_message(deployment: str, pool: str | None) -> str:
    """The one-line error (without its ``anavi run-deployment: error:`` prefix) of a run whose work pool
    does not exist; ``pool`` None: the deployment has none, as when its pool was deleted after deploying."""
    if pool is None:
        return (f"deployment {deployment!r} has no work pool (was it deleted?): "
                "create one with `prefect work-pool create anavi --type process`, deploy again with "
                "`prefect deploy --all` and start a worker with `prefect worker start --pool anavi`")
    return (f"work pool {pool!r} of deployment {deployment!r} does not exist "
            f"(create it with `prefect work-pool create {pool} --type process` and start a worker with "
            f"`prefect worker start --pool {pool}`)")


def run_deployment(name: str, parameters: dict[str, Any] | None = None, timeout_s: float | None = None,
                   poll_s: float = 1.0) -> dict[str, Any]:
    """Start a run of deployment ``name`` (``flow/deployment``) and wait until it ends (or ``timeout_s``).

    Returns
    -------
    dict
        ``flow_run_id``, ``flow_run_name``, ``state`` (``COMPLETED``, ``FAILED``, ..., or the state it
        was in when the wait timed out), ``message`` and ``url`` (the run in the UI).

    Raises
    ------
    ValueError
        No such deployment, parameters it refuses, or a work pool that does not exist (then the flow run
        exists, ``Failed`` with that message).
    """
    from prefect import get_client
    from prefect.exceptions import ObjectNotFound, PrefectHTTPStatusError
    from prefect.settings import PREFECT_UI_URL
    from prefect.states import Failed

    import httpx

    with get_client(sync_client=True) as client:
        try:
            deployment = client.read_deployment_by_name(name)
        except httpx.ConnectError:
            raise ValueError(f"no Prefect server answers at {client.api_url} (start one with `prefect server start` "
                             "and set PREFECT_API_URL to its /api address, then `prefect deploy --all`)") from None
        except ObjectNotFound:
            raise ValueError(f"deployment {name!r} not found (deploy with `prefect deploy --all` in the project "
                             "folder; names are FLOW/DEPLOYMENT, e.g. pipeline/anavi-pipeline)") from None
        pool_missing = not deployment.work_pool_name
        if deployment.work_pool_name:
            try:
                client.read_work_pool(deployment.work_pool_name)
            except ObjectNotFound:
                pool_missing = True
        try:
            run = client.create_flow_run_from_deployment(deployment.id, parameters=parameters or {})
        except PrefectHTTPStatusError as err:
            detail = err.response.json().get("detail", str(err)) if err.response is not None else str(err)
            raise ValueError(f"deployment {name!r}: parameters refused: {str(detail).splitlines()[0]}") from None
        if pool_missing:
            message = missing_pool_message(name, deployment.work_pool_name)
            client.set_flow_run_state(run.id, Failed(message=f"anavi run-deployment: error: {message}"), force=True)
            raise ValueError(message)
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            run = client.read_flow_run(run.id)
            if run.state is not None and run.state.is_final():
                break
            if deadline is not None and time.monotonic() > deadline:
                break
            time.sleep(poll_s)
    state = run.state
    ui = PREFECT_UI_URL.value()
    return {
        "flow_run_id": str(run.id), "flow_run_name": run.name,
        "state": state.type.value if state is not None else "UNKNOWN",
        "message": (state.message or "") if state is not None else "",
        "url": f"{ui}/runs/flow-run/{run.id}" if ui else str(run.id),
        "final": bool(state is not None and state.is_final()),
    }
