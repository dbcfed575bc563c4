"""Typed model of ``params.yaml``: the only reader of params files.

Each pipeline stage has one block of the same name (``scenes``, ``poses``, ...).  Every block is a
pydantic model with ``extra="forbid"``, so an unknown key or a wrong type is an error that names the
key, e.g. ``params.yaml: poses.robot_radius_m: Input should be greater than 0``.

Units are in the field names: ``_m`` metres, ``_m2`` square metres, ``_deg`` degrees, ``_s`` seconds.

* :mod:`anavi.config.base` -- :class:`ConfigError`, the frozen block base, number types, ``SPLITS``,
  :class:`TaskRunnerParams` and :class:`SplitCounts` (shared by many blocks).
* :mod:`anavi.config.dataset` -- the dataset stages: ``scenes``, ``poses``, ``rir``, ``labels``, ``views``.
* :mod:`anavi.config.learning` -- :class:`ModelSpec` and the ``pretrain``, ``train`` and ``evaluate`` blocks.
* :mod:`anavi.config.downstream` -- the ``recordings``, ``maps``, ``plan`` and ``report`` blocks.
* :mod:`anavi.config.params` -- :class:`Params` (the whole file), :func:`parse_params`,
  :func:`apply_overrides`, :func:`load_params`, :func:`block_dict`, :func:`block_hash`, :func:`result_keys`.
* :mod:`anavi.config.departures` -- where ``params.yaml`` and ``params-paper.yaml`` depart from the code
  defaults and why (:data:`EMBEDDED_OVERRIDES`, :data:`PAPER_OVERRIDES`), :func:`departures`, :func:`check_table`.

Every public name is importable from ``anavi.config`` itself.
"""

from __future__ import annotations

from anavi.config.base import (
    SPLITS,
    ConfigError,
    NonNegFloat,
    NonNegInt,
    PositiveFloat,
    PositiveInt,
    SplitCounts,
    TaskRunnerParams,
)
from anavi.config.dataset import (
    FidelityParams,
    ImportSpec,
    LabelsParams,
    MaterialRandomisation,
    PosesParams,
    PyroomacousticsParams,
    RirChecksParams,
    RirParams,
    RlrParams,
    ScenesParams,
    ViewRandomisation,
    ViewsParams,
)
from anavi.config.departures import (
    EMBEDDED_OVERRIDES,
    OVERRIDE_TABLES,
    PAPER_OVERRIDES,
    check_table,
    departures,
)
from anavi.config.downstream import (
    MapAnchor,
    MapsParams,
    PlanActionParams,
    PlanParams,
    RecordingsCompareParams,
    RecordingsParams,
    RecordingsTrimParams,
    ReportParams,
)
from anavi.config.learning import EvaluateParams, ModelName, ModelSpec, PretrainParams, TrainParams
from anavi.config.params import (
    Params,
    apply_overrides,
    block_dict,
    block_hash,
    load_params,
    parse_params,
    result_keys,
)

__all__ = [
    "EMBEDDED_OVERRIDES",
    "OVERRIDE_TABLES",
    "PAPER_OVERRIDES",
    "SPLITS",
    "ConfigError",
    "EvaluateParams",
    "FidelityParams",
    "ImportSpec",
    "LabelsParams",
    "MapAnchor",
    "MapsParams",
    "MaterialRandomisation",
    "ModelName",
    "ModelSpec",
    "NonNegFloat",
    "NonNegInt",
    "Params",
    "PlanActionParams",
    "PlanParams",
    "PosesParams",
    "PositiveFloat",
    "PositiveInt",
    "PretrainParams",
    "PyroomacousticsParams",
    "RecordingsCompareParams",
    "RecordingsParams",
    "RecordingsTrimParams",
    "ReportParams",
    "RirChecksParams",
    "RirParams",
    "RlrParams",
    "ScenesParams",
    "SplitCounts",
    "TaskRunnerParams",
    "TrainParams",
    "ViewRandomisation",
    "ViewsParams",
    "apply_overrides",
    "block_dict",
    "block_hash",
    "check_table",
    "departures",
    "load_params",
    "parse_params",
    "result_keys",
]
