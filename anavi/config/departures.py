"""Where the shipped params files depart from the code defaults, and why: one table per file.

The pydantic models (:class:`~anavi.config.params.Params` and its blocks) hold every default: the paper's
value where the paper states it (85 scenes split 59/11/15, 5,000/500/500 pairs per scene, sources on the floor,
SoundSpaces' engine settings, 256 x 256 views), else the one value chosen.  A params
file still lists every key (``dvc.yaml`` names them, and DVC needs each one present), but a value that differs
from the default must be a decision written down here with its reason:

* :data:`EMBEDDED_OVERRIDES` -- ``params.yaml``, the embedded default that ``make repro`` runs (small enough
  for a 2-core machine);
* :data:`PAPER_OVERRIDES` -- ``params-paper.yaml``, the paper's sizes.

A key is dotted (``scenes.n_scenes``) and covers every leaf below it (``train.models`` covers each model's
fields).  :func:`departures` lists the leaves where a file differs from the defaults; ``tests/test_params_files.py``
checks that each table covers exactly those (no undocumented override, no stale entry).
"""

from __future__ import annotations

from typing import Any

from anavi.config.params import Params

#: params.yaml's departures from the code defaults: dotted key -> why
EMBEDDED_OVERRIDES: dict[str, str] = {
    "scenes.n_scenes": "61 procedural scenes instead of the paper's 85: `make repro` on a 2-core machine",
    "scenes.split_ratios": "30/8/23 instead of the paper's 59/11/15: more test scenes for the claims' scene-level "
                           "intervals, fewer train scenes",
    "scenes.imports": "the imported real living room (data/imports/pffdtd_living_room) as one more test scene",
    "poses.source_height_m": "0.3 m instead of the paper's floor: a robot's noise sources sit above the floor, and "
                             "a source on the floor lowers same-room labels by 1-3.7 dB",
    "poses.samples_per_scene": "84/50/24 pairs per scene instead of the paper's 5000/500/500: the RIR budget of "
                               "`make repro`",
    "views.width_px": "128 px pinhole views (128 x 512 panoramas) instead of the paper's 256: the models read "
                      "64 x 256",
    "views.height_px": "as views.width_px",
    "train.models": "the embedded model set: baselines, pano and ego on the pretrained encoder (frozen), and the "
                    "direction-aware look_* models",
    "recordings.compare.model": "compare the recordings with a trained model (the default needs none: heuristic)",
    "recordings.compare.checkpoint": "the pre-registered look_rgb model",
    "evaluate.map_models": "the maps of look_rgbd (a model of this set) instead of the paper's pano",
    "plan.model": "plan with look_rgbd (a model of this set) instead of the paper's pano",
}

#: params-paper.yaml's departures from the code defaults: dotted key -> why
PAPER_OVERRIDES: dict[str, str] = {
    "scenes.imports": "as params.yaml: the imported real living room as one more test scene",
    "rir.fidelities": "the paper's labels: one engine call at SoundSpaces' 5,000 rays (the default: cheap training "
                      "labels, averaged test labels)",
    "rir.split_fidelity": "that one fidelity for every split",
    "rir.checks": "one fidelity, so no calibration pairs; 100 test pairs with 2 more calls measure the labels' noise",
    "rir.chunk_poses": "8 robot positions per task: fewer, larger tasks for ~308k RIRs",
    "train.models": "the paper's models (ImageNet ResNet-18 fine-tuned on 256 x 1024 panoramas) and the look_* models",
    "recordings.compare.model": "as params.yaml: compare the recordings with a trained model",
    "recordings.compare.checkpoint": "as params.yaml: the pre-registered look_rgb model",
    "evaluate.map_models": "as params.yaml: the maps of look_rgbd",
    "plan.model": "as params.yaml: plan with look_rgbd",
}

#: file -> its table (the files ``tests/test_params_files.py`` checks)
OVERRIDE_TABLES: dict[str, dict[str, str]] = {"params.yaml": EMBEDDED_OVERRIDES,
                                              "params-paper.yaml": PAPER_OVERRIDES}


def _leaves(data: Any, path: tuple[str, ...] = ()) -> dict[str, Any]:
    """The leaves of JSON data by dotted key; a non-empty mapping is descended into, anything else is a leaf."""
    if isinstance(data, dict) and data:
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(_leaves(value, (*path, str(key))))
        return out
    return {".".join(path): data}


_ABSENT = "<absent>"


def departures(params: Params, defaults: Params | None = None) -> dict[str, tuple[Any, Any]]:
    """The leaves where ``params`` differs from ``defaults`` (the code defaults: ``Params()``).

    Returns
    -------
    dict
        dotted key -> (value in ``params``, default), JSON data; ``"<absent>"`` where one side has no such leaf
        (a model of ``train.models`` that the defaults do not have).
    """
    a = _leaves(params.model_dump(mode="json"))
    b = _leaves((defaults or Params()).model_dump(mode="json"))
    return {k: (a.get(k, _ABSENT), b.get(k, _ABSENT)) for k in sorted(set(a) | set(b))
            if a.get(k, _ABSENT) != b.get(k, _ABSENT)}


def covers(key: str, leaf: str) -> bool:
    """Whether table key ``key`` covers ``leaf`` (the same key or a key below it)."""
    return leaf == key or leaf.startswith(key + ".")


def check_table(params: Params, table: dict[str, str], source: str = "params") -> list[str]:
    """What is wrong with ``table`` as the list of ``params``' departures from the defaults: one line per
    undocumented departure and per stale entry (a key under which nothing differs); empty when it is exact."""
    diff = departures(params)
    lines = [f"{source}: {leaf}: {value!r} differs from the code default {default!r}, with no reason in the "
             "table (add one, or change the default)"
             for leaf, (value, default) in diff.items() if not any(covers(k, leaf) for k in table)]
    lines += [f"{source}: {key}: in the table but equal to the code default (remove the entry)"
              for key in table if not any(covers(key, leaf) for leaf in diff)]
    return lines
