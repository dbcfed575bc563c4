"""The whole ``params.yaml`` (``Params``, one block per stage) and its readers: ``parse_params``,
``apply_overrides``, ``load_params``, and ``block_dict`` / ``block_hash`` (a block's result settings as JSON
data and as a cache key), ``result_keys`` (the keys DVC lists as a stage's params).

Execution settings (every ``TaskRunnerParams`` field: runner kind, workers, cluster address, retries) say how
the work is spread, never what it computes.  They stay out of ``block_dict`` and ``block_hash`` and so out of
every output byte (Parquet metadata, checkpoints, the report) and of DVC's params deps: pointing ``rir`` at a
cluster or changing its worker count reruns nothing and rewrites nothing.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from anavi.config.base import ConfigError, TaskRunnerParams, _Block
from anavi.config.dataset import LabelsParams, PosesParams, RirParams, ScenesParams, ViewsParams
from anavi.config.downstream import MapsParams, PlanParams, RecordingsParams, ReportParams
from anavi.config.learning import EvaluateParams, PretrainParams, TrainParams


class Params(_Block):
    """The whole ``params.yaml``: one block per stage."""

    scenes: ScenesParams = ScenesParams()
    poses: PosesParams = PosesParams()
    rir: RirParams = RirParams()
    labels: LabelsParams = LabelsParams()
    views: ViewsParams = ViewsParams()
    maps: MapsParams = MapsParams()
    pretrain: PretrainParams = PretrainParams()
    train: TrainParams = TrainParams()
    recordings: RecordingsParams = RecordingsParams()
    evaluate: EvaluateParams = EvaluateParams()
    report: ReportParams = ReportParams()
    plan: PlanParams = PlanParams()


def _format_error(source: str, err: ValidationError, prefix: str = "") -> str:
    first = err.errors()[0]
    loc = ".".join(str(p) for p in (prefix, *first["loc"]) if p != "")
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    more = len(err.errors()) - 1
    tail = f" (and {more} more error{'s' if more > 1 else ''})" if more else ""
    return f"{source}: {loc or '<top>'}: {msg}{tail}"


def parse_params(data: Any, source: str = "params") -> Params:
    """Validate a parsed params mapping.

    Raises
    ------
    ConfigError
        One line naming ``source`` and the dotted key, e.g. ``params.yaml: scenes.n_scenes: ...``.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the top level must be a mapping of stage blocks")
    try:
        return Params.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(source, err)) from None


def apply_overrides(data: dict[str, Any], block: str, overrides: dict[str, Any] | None,
                    source: str = "params") -> dict[str, Any]:
    """``data`` (a parsed params mapping) with ``overrides`` merged into its block ``block``.

    ``overrides`` maps keys of the block to new values; a key may be dotted (``"task_runner.workers"``)
    or a nested mapping (``{"task_runner": {"workers": 1}}``), which is merged into the block's mapping
    of that name instead of replacing it.  The result is validated like the file itself, so an unknown
    key fails naming it (``params.yaml: rir.foo: unknown key``).  ``data`` is not changed.

    Raises
    ------
    ConfigError
        When ``block`` is no stage block or ``overrides`` is not a mapping with string keys.
    """
    if not overrides:
        return data
    if block not in Params.model_fields:
        raise ConfigError(f"{source}: {block}: no such params block (blocks: {', '.join(Params.model_fields)})")
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: {block}: overrides must be a mapping of keys to values")

    def merge(base: Any, extra: dict[str, Any], where: str) -> dict[str, Any]:
        out = dict(base) if isinstance(base, dict) else {}
        for key, value in extra.items():
            if not isinstance(key, str) or not key:
                raise ConfigError(f"{source}: {where}: override keys must be non-empty strings, got {key!r}")
            head, _, rest = key.partition(".")
            if rest:
                value = {rest: value}
            if isinstance(value, dict) and isinstance(out.get(head, {}), dict):
                out[head] = merge(out.get(head, {}), value, f"{where}.{head}")
            else:
                out[head] = value
        return out

    data = dict(data or {})
    data[block] = merge(data.get(block) or {}, overrides, block)
    return data


def load_params(path: str | Path = "params.yaml", block: str | None = None,
                overrides: dict[str, Any] | None = None) -> Params:
    """Read and validate a params file, optionally with ``overrides`` of its block ``block``
    (see :func:`apply_overrides`).

    Raises
    ------
    ConfigError
        When the file is missing, is not YAML, or holds a bad key or value (the message names it),
        also when an override names an unknown key or gives a bad value.
    """
    if str(path) == "":
        raise ConfigError("params file: the path is empty (give --params FILE, e.g. params.yaml)")
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read params file ({err.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    if data is None:
        raise ConfigError(f"{path}: params file is empty (it needs stage blocks such as `scenes:` and `train:`)")
    if not overrides:
        return parse_params(data, str(path))
    if block is None:
        raise ConfigError(f"{path}: overrides need the name of the block they change")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of stage blocks")
    parse_params(data, str(path))  # the file's own errors name the file
    # errors that only the overrides bring name them, not the file
    source = f"overrides (on {path})"
    return parse_params(apply_overrides(data, block, overrides, source), source)


def is_execution_field(block_type: type[BaseModel], name: str) -> bool:
    """Whether field ``name`` of a block type is an execution setting (a ``TaskRunnerParams``)."""
    return type_is_runner(block_type.model_fields[name].annotation)


def type_is_runner(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, TaskRunnerParams)


def _drop_execution(model: Any, data: Any) -> Any:
    """``data`` (the JSON dump of ``model``) without the execution settings of ``model`` or of any block
    nested in it (blocks, mappings and lists of blocks)."""
    if isinstance(model, BaseModel):
        return {name: _drop_execution(getattr(model, name), data[name]) for name in type(model).model_fields
                if name in data and not isinstance(getattr(model, name), TaskRunnerParams)}
    if isinstance(model, dict):
        return {k: _drop_execution(model[k], data[k]) for k in data}
    if isinstance(model, (list, tuple)):
        return [_drop_execution(m, d) for m, d in zip(model, data)]
    return data


def block_dict(block: BaseModel) -> dict[str, Any]:
    """A params block's result settings as plain JSON-able data (what goes into Parquet metadata, checkpoints
    and the report): every field but the execution settings (:func:`is_execution_field`), at any depth."""
    return _drop_execution(block, json.loads(block.model_dump_json()))


def result_keys(block_type: type[BaseModel]) -> list[str]:
    """The top-level keys of a block type that change results (all but its execution settings), in
    declaration order: what ``dvc.yaml`` lists as the params of the block's stage."""
    return [name for name in block_type.model_fields if not is_execution_field(block_type, name)]


def block_hash(block: BaseModel) -> str:
    """SHA-256 (hex, 16 chars) of a block's canonical JSON without its execution settings: a cache key for
    the settings that change results."""
    canon = json.dumps(block_dict(block), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]
