"""Glue of ``anavi ablations`` (``make ablations``): the models of ``params/ablations.yaml``, trained and
evaluated beside the default pipeline's, into ``data/ablations/``.

The ablations are an overlay of ``params.yaml`` (:func:`overlay`): their ``train.models`` are added to the
default's, everything else (data, pretrained encoder, seeds, statistics) is the default's.  They are not part
of ``dvc repro`` (the default pipeline's time budget) and not pre-registered: the evaluate stage reports each
against the claims' reference (the distance-only model of lowest validation MAE, trained by the default
pipeline and copied here) with the same scene-level statistics and no verdict.

* :func:`ablation_params` -- the merged params and the ablation model keys;
* :func:`prepare_ablations` -- ``data/ablations/params.yaml`` (the merged params, ``evaluate`` limited to the
  reference candidates and the ablations, no maps) and the reference candidates' runs copied into
  ``data/ablations/train``.

Outputs (``data/ablations/``): ``params.yaml``, ``train/<key>/`` (one run per model, as ``data/train``),
``evaluate/`` (the evaluate stage's outputs on those runs; the report reads ``evaluation.json``).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import yaml

from anavi.config import ConfigError, Params, parse_params

__all__ = ["ABLATIONS_FILE", "ablation_params", "overlay", "prepare_ablations"]

#: the overlay ``make ablations`` runs
ABLATIONS_FILE = "params/ablations.yaml"


def overlay(base: Any, extra: Any) -> Any:
    """``extra`` merged into ``base``: mappings key by key (recursively), anything else replaced."""
    if isinstance(base, dict) and isinstance(extra, dict):
        return {**base, **{k: overlay(base.get(k), v) for k, v in extra.items()}}
    return extra


def _yaml(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        raise ConfigError(f"{path}: cannot read params file ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of stage blocks")
    return data


def ablation_params(params_path: str | Path, overlay_path: str | Path) -> tuple[dict[str, Any], Params, list[str]]:
    """(merged params data, its validated :class:`Params`, the overlay's model keys in order).

    Raises
    ------
    anavi.config.ConfigError
        A file is missing or malformed, the merge does not validate (names the key), the overlay has no
        ``train.models``, or one of its keys is already a model of ``params_path`` (names it).
    """
    base, extra = _yaml(Path(params_path)), _yaml(Path(overlay_path))
    keys = list(((extra.get("train") or {}).get("models") or {}))
    if not keys:
        raise ConfigError(f"{overlay_path}: train.models: no ablation model")
    clash = [k for k in keys if k in ((base.get("train") or {}).get("models") or {})]
    if clash:
        raise ConfigError(f"{overlay_path}: train.models.{clash[0]}: already a model of {params_path}")
    data = overlay(base, extra)
    return data, parse_params(data, str(overlay_path)), keys


def prepare_ablations(params_path: str | Path, overlay_path: str | Path, train_dir: str | Path,
                      out_dir: str | Path) -> tuple[Path, list[str]]:
    """Write ``out_dir/params.yaml`` and copy the reference candidates' runs of ``train_dir`` into
    ``out_dir/train``; returns (that params file, the ablation model keys).

    Raises
    ------
    FileNotFoundError
        A reference candidate has no ``best.pt`` in ``train_dir`` (run ``dvc repro`` first; names the file).
    """
    data, params, keys = ablation_params(params_path, overlay_path)
    out = Path(out_dir)
    cands = list(params.evaluate.reference_candidates)
    for run in cands:
        src = Path(train_dir) / run
        if not (src / "best.pt").is_file():
            raise FileNotFoundError(f"{src / 'best.pt'}: no checkpoint of the reference candidate {run!r} "
                                    "(run the default pipeline first: dvc repro)")
        shutil.copytree(src, out / "train" / run, dirs_exist_ok=True)
    data["evaluate"] = {**(data.get("evaluate") or {}), "models": cands + keys, "primary": [], "map_models": []}
    parse_params(data, str(overlay_path))
    path = out / "params.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# written by anavi ablations: {params_path} with {overlay_path} merged in\n"
                    + yaml.safe_dump(data, sort_keys=False))
    return path, keys
