"""The tiny params every test runs on: one overlay, ``tests/data/params-tiny.yaml``, and named variants of it.

The overlay (the base) holds the settings of the end-to-end smoke run (``dvc repro`` of every stage of
``dvc.yaml`` in copies of the repository, tests/integration/test_smoke.py).  Each other set of tiny params a
test needs is a :class:`Variant`: explicit overrides of that overlay (:data:`UNSET` drops one of its keys) and
what the result is merged onto.  :func:`tiny_params` is the one helper that resolves a variant;
:func:`merge` is the one merge rule (mappings key by key, anything else replaced).

- ``smoke``: the overlay as is, merged into the repository's ``params.yaml`` (``train.models`` replaced: the
  models to train).
- ``pipeline``: smaller settings (16 px views, 200 rays) for the runs of the DVC pipeline through a Prefect
  flow or deployment (tests/test_prefect_deployment.py, tests/test_flows.py, docs/prefect-ui.png); merged into
  ``params.yaml`` with ``train.models`` merged into its models (every model of ``params.yaml`` stays).
- ``stages``: the stages run one by one with ``anavi STAGE`` in one project (tests/integration/conftest.py);
  the params file holds the result alone, the code's defaults fill in the rest.
- ``maps``: the maps tests on box scenes (tests/maps), also alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[2]
#: The tiny-params overlay (the base of every variant).
TINY_PARAMS = ROOT / "tests" / "data" / "params-tiny.yaml"
#: The keys whose mapping an overlay replaces instead of merging into (the models to train).
REPLACED = frozenset({("train", "models")})


class _Unset:
    def __repr__(self) -> str:
        return "UNSET"


#: An override value that drops the key from the mapping it is merged into.
UNSET: Any = _Unset()


def merge(base: Any, over: Any, path: tuple[str, ...] = (), replaced: frozenset = REPLACED) -> Any:
    """``over`` merged into ``base``: mappings key by key (except the keys ``replaced``, :data:`REPLACED`
    unless given), anything else replaced; a value :data:`UNSET` drops its key."""
    if isinstance(base, dict) and isinstance(over, dict) and path not in replaced:
        out = dict(base)
        for k, v in over.items():
            if v is UNSET:
                out.pop(k, None)
            else:
                out[k] = merge(base.get(k), v, (*path, k), replaced) if k in base else v
        return out
    return over


@dataclass(frozen=True)
class Variant:
    """A named set of tiny params: ``overrides`` of the overlay and what the result is merged onto."""

    overrides: dict[str, Any] = field(default_factory=dict)
    #: merged into the repository's ``params.yaml`` (False: the result alone; the code's defaults fill in)
    onto_params_yaml: bool = True
    #: the keys of ``params.yaml`` the result replaces instead of merging into
    replaced: frozenset = REPLACED


_RETRY = {"retries": 1, "retry_delay_s": 0.2}
_PIPELINE_IMAGE = {"frozen": True, "epochs": 2, "image_height": 16, "image_width": 64}
_STAGES_IMAGE = {"frozen": True, "epochs": 3, "image_height": 32, "image_width": 128}

VARIANTS: dict[str, Variant] = {
    "smoke": Variant(),
    "pipeline": Variant({
        "scenes": {"split_ratios": UNSET, "seed": 7, "task_runner": _RETRY},
        "poses": {"samples_per_scene": {"train": 8, "val": 4, "test": 4}, "listeners_per_robot": 2,
                  "n_centres": 20, "task_runner": _RETRY},
        "rir": {"rlr": {"source_ray_count": UNSET, "direct_ray_count": UNSET},
                "fidelities": {"cheap": {"ray_depth": UNSET, "rays": 200},
                               "reference": {"calls": UNSET, "rays": 200}},
                "checks": {"calibration_pairs": 2, "noise_pairs": 2}, "task_runner": {"retry_delay_s": 0.2}},
        "views": {"width_px": 16, "height_px": 16, "chunk_poses": 8, "task_runner": _RETRY},
        "recordings": {"compare": {"checkpoint": UNSET, "model": "heuristic"}},
        "maps": {"max_cells_per_scene": 8, "listeners_per_scene": 1, "indirect_ray_count": 200,
                 "reciprocity_checks": 1, "chunk_cells": 8, "task_runner": _RETRY},
        "train": {"models": {
            "dirdismlp": {"epochs": 3},
            **{m: _PIPELINE_IMAGE
               for m in ("pano", "ego", "pano_depth", "pano_rgbd", "pano_ce16", "pano_ce64", "pano_ce128")},
        }},
        "evaluate": {"primary": ["pano", "pano_depth"], "reference_candidates": ["dirdismlp"],
                     "map_models": ["heuristic"]},
        "plan": {"min_start_goal_m": UNSET, "model": UNSET, "cost_sources": ["simulator", "distance"]},
    }, replaced=frozenset()),
    "stages": Variant({
        "recordings": UNSET,
        "scenes": {
            "split_ratios": UNSET, "seed": 7, "n_spaces": [2, 4], "home_area_m2": [30, 45],
            "imports": [{
                "path": "data/imports/pffdtd_living_room/pffdtd_living_room.obj",
                "scene_id": "pffdtd_living_room", "split": "test", "units": "m", "up_axis": "z",
                "mapping": "data/imports/pffdtd_living_room/mapping.yaml",
            }],
        },
        "poses": {"preview_pairs": UNSET, "samples_per_scene": {"train": 24, "val": 12, "test": 12}},
        "rir": {"rlr": {"source_ray_count": UNSET, "direct_ray_count": UNSET, "max_ir_length_s": 1.0},
                "fidelities": {"reference": {"rays": 500}},
                "checks": {"calibration_pairs": 6, "noise_pairs": 6, "noise_extra_calls": 2},
                "task_runner": {"retry_delay_s": 0.2}},
        "views": {"preview_scenes": UNSET, "width_px": 64, "height_px": 64},
        "maps": {"spacing_m": UNSET, "chunk_cells": UNSET, "max_cells_per_scene": 8, "listeners_per_scene": 1,
                 "indirect_ray_count": 200, "reciprocity_checks": 1},
        "evaluate": {"primary": UNSET, "reference_candidates": UNSET, "map_models": ["heuristic"]},
        "plan": {"min_start_goal_m": UNSET, "model": UNSET, "n_triples": 2, "lambda_grid": [0.1, 10.0]},
        "train": {"models": {
            "heuristic": {}, "dislinreg": {}, "distance_law": {}, "oracle_geometry": {},
            "dirdismlp": {"epochs": 5, "n_seeds": 2},
            **{m: _STAGES_IMAGE
               for m in ("ego", "pano_depth", "pano_rgbd", "pano_ce16", "pano_ce64", "pano_ce128")},
            "pano": {**_STAGES_IMAGE, "weights": "sim"},
            **{m: {**_STAGES_IMAGE, "weights": "sim", "n_seeds": 2, "aux_weight": 0.3, "batch_size": 32}
               for m in ("look_rgb", "look_depth", "look_rgbd")},
        }},
    }, onto_params_yaml=False),
    "maps": Variant({
        **{block: UNSET for block in ("scenes", "poses", "recordings", "train", "pretrain", "evaluate", "plan")},
        "rir": {"fidelities": UNSET, "checks": UNSET, "chunk_poses": UNSET, "task_runner": UNSET,
                "rlr": {"source_ray_count": UNSET, "direct_ray_count": UNSET, "indirect_ray_count": 300,
                        "max_ir_length_s": 0.3}},
        "views": {"preview_scenes": UNSET, "task_runner": UNSET, "width_px": 16, "height_px": 16},
        "maps": {"n_scenes": UNSET, "max_cells_per_scene": 14, "chunk_cells": 8,
                 "task_runner": {"workers": UNSET, "kind": "sequential"}},
    }, onto_params_yaml=False),
}


def _copy(value: Any) -> Any:
    """A copy of nested mappings and lists sharing no object (so that ``yaml.safe_dump`` writes no aliases)."""
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


def tiny_params(variant: str = "smoke", **overrides: Any) -> dict:
    """The tiny params of ``variant`` (see the module docstring) with ``overrides`` (blocks of keys) merged in;
    validated (a stale overlay fails here, naming the key).  A new mapping each call."""
    from anavi.config import parse_params

    v = VARIANTS[variant]
    overlay = merge(yaml.safe_load(TINY_PARAMS.read_text()), v.overrides)
    base = yaml.safe_load((ROOT / "params.yaml").read_text()) if v.onto_params_yaml else {}
    data = _copy(merge(merge(base, overlay, replaced=v.replaced), overrides))
    parse_params(data, f"{TINY_PARAMS.relative_to(ROOT)} ({variant})")
    return data


def pipeline_params() -> dict:
    """The ``pipeline`` variant (:func:`tiny_params`)."""
    return tiny_params("pipeline")


def maps_params(**maps: Any):
    """The ``maps`` variant parsed (:class:`anavi.config.Params`), with ``maps`` merged into its maps block."""
    from anavi.config import parse_params

    return parse_params(tiny_params("maps", maps=maps), "tiny")


#: The ``stages`` variant, and the models it trains (in params order).
TINY = tiny_params("stages")
TINY_MODELS = tuple(TINY["train"]["models"])
