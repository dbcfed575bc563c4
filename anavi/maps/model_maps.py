"""Acoustic maps predicted by a trained ANP model or a baseline, on the cells of a simulator map.

:func:`model_map` gives the values ``anavi.models.predict.predict_one`` would give cell by cell, in
batches: the same inputs (``dirdis = [direction_deg / 360, distance_m / 10]`` of the listener seen
from the robot; the panorama through ``prepare_image`` and ``normalise_images``), the model in eval
mode, the same conversion to dB (regression: ``128 * y_hat`` clamped to [0, 128]; ``pano_ceM``: the
centroid of the arg-max bin).  Which panorama a cell uses:

* ``fixed_listener`` (robot at every cell): each cell's own panorama, stored by the ``maps`` stage;
* ``fixed_robot`` (robot at the anchor): the anchor's panorama for every cell (encoded once; the
  ``ego`` model crops it towards each cell's listener).

The resized images of a scene's cells are kept in memory per (scene, image size, input kind), so that
the maps of several anchors and models decode each panorama once (about 50 kB per cell at 64 x 256).

Baselines (``heuristic``, ``dislinreg``, ``dirdismlp``) need no images (``maps_dir`` may be None).
"""

from __future__ import annotations

import time
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from anavi.maps.cells import load_cells
from anavi.maps.levelmap import LevelMap, MapError
from anavi.models.baselines import heuristic_db
from anavi.models.batches import outputs_to_db
from anavi.models.bins import DB_RANGE
from anavi.models.data import normalise_images, prepare_image
from anavi.models.gains import gain_features
from anavi.models.nets import IMAGE_MODELS
from anavi.models.predict import load_checkpoint

__all__ = ["heuristic_map", "model_map"]


def heuristic_map(level_map: LevelMap) -> LevelMap:
    """The free-field heuristic ``120 - 20 log10(r)`` on the map's cells (``r``: horizontal distance, m,
    clipped to >= 0.1 m), clamped to the labels' [0, 128] dB as every model's prediction is; same cells
    and anchor, ``source="heuristic"``; with the map's gains, the free-field gains ``-20 log10 r`` per band."""
    db = np.clip(heuristic_db(level_map.distance_m), 0.0, DB_RANGE)
    gains = None
    if level_map.gains_db is not None:  # the free field in every band
        r = np.maximum(level_map.distance_m, 0.1)
        gains = np.repeat((-20.0 * np.log10(r))[:, None], level_map.gains_db.shape[1], axis=1)
    return level_map.with_values(db, "heuristic", gains_db=gains)


def _anchor_index(cells, level_map: LevelMap) -> int:
    if level_map.anchor_ij is not None:
        return cells.index_of(*level_map.anchor_ij)
    d = np.hypot(*(cells.cells_xy - level_map.anchor_xyz[:2]).T)
    k = int(np.argmin(d))
    if d[k] > 1e-6:
        raise MapError(f"model_map {level_map.map_id or level_map.scene_id}: the anchor "
                       f"({level_map.anchor_xyz[0]:.2f}, {level_map.anchor_xyz[1]:.2f}) m is not a coarse cell "
                       "with a stored panorama")
    return k


def _cells_key(maps_dir: str | Path, scene_id: str) -> tuple:
    files = sorted(Path(maps_dir).glob(f"cells/split=*/scene_id={scene_id}/part-*.parquet"))
    return tuple((str(f.resolve()), f.stat().st_mtime_ns, f.stat().st_size) for f in files)


@lru_cache(maxsize=8)
def _prepared(key: tuple, maps_dir: str, scene_id: str, name: str, size: tuple[int, int]):
    """Stored image tensors of every coarse cell of a scene for a non-ego model: (rgb (K, 3, h, w) uint8 or
    None, depth (K, 1, h, w) float16 or None), decoded and resized once per scene, size and input kind."""
    cells = load_cells(maps_dir, scene_id)
    rgbs, deps = [], []
    for pano in cells.iter_panoramas():
        rgb, dep = prepare_image(name, size, rgb=pano.rgb, depth_m=pano.depth_m)
        rgbs.append(rgb)
        deps.append(dep)
    return (None if rgbs[0] is None else torch.stack(rgbs)), (None if deps[0] is None else torch.stack(deps))


def _images(cells, indices, spec, directions) -> torch.Tensor:
    size = (spec.image_height, spec.image_width)
    rgbs, deps = [], []
    for k, d in zip(indices, directions):
        pano = cells.panorama(int(k))
        rgb, dep = prepare_image(spec.name, size, rgb=pano.rgb, depth_m=pano.depth_m, direction_deg=float(d))
        rgbs.append(rgb)
        deps.append(dep)
    return normalise_images(None if rgbs[0] is None else torch.stack(rgbs),
                            None if deps[0] is None else torch.stack(deps))


def _take(feats, rows: torch.Tensor, dev):
    if isinstance(feats, dict):
        return {k: v[rows].to(dev) for k, v in feats.items()}
    return feats[rows].to(dev)


def model_map(model, spec, maps_dir: str | Path | None, level_map: LevelMap, batch_size: int = 32,
              name: str | None = None) -> LevelMap:
    """A model's map on the cells and anchor of ``level_map`` (usually the simulator's).

    Parameters
    ----------
    model : torch ``nn.Module`` from :func:`anavi.models.predict.load_checkpoint` (or built by
        ``build_model``), or the path of a checkpoint (then ``spec`` may be None)
    spec : its :class:`~anavi.config.ModelSpec` (name and image size)
    maps_dir : the ``maps`` stage folder holding the cells' panoramas; None for non-visual models
    level_map : the map whose cells, anchor and kind to predict
    batch_size : panoramas per encoder batch
    name : ``source`` of the result (default: ``spec.name``)

    Returns
    -------
    LevelMap: same cells and anchor, ``max_db`` (K,) predicted dB in [0, 128], ``source`` = ``name``,
    ``meta`` with the spec and ``seconds``; ``gains_db`` (K, B) the model's predicted octave gains
    (:mod:`anavi.models.gains`) when it has a gain head that reads what the cells give (not the oracle), else None.

    Raises
    ------
    MapError
        An image model without ``maps_dir``, or a cell/anchor without a stored panorama.
    """
    if isinstance(model, (str, Path)):
        model, spec = load_checkpoint(model)
    if spec is None:
        raise MapError("model_map: spec is required with a model object")
    t0 = time.perf_counter()
    head = getattr(model, "gain_head", None)
    gains: list[np.ndarray] = []
    direction, distance = level_map.polar()
    dirdis = torch.from_numpy(np.stack([direction / 360.0, distance / 10.0], 1).astype(np.float32))
    m = getattr(model, "n_bins", 0)
    model.eval()
    dev = next((p.device for p in model.parameters()), torch.device("cpu"))
    bs = max(1, int(batch_size))
    with torch.no_grad():
        if spec.name in IMAGE_MODELS:
            from anavi.maps.cells import load_cells

            if maps_dir is None:
                raise MapError(f"model_map: model {spec.name} needs the panoramas of a maps folder (maps_dir)")
            from anavi.models.data import normalise_images

            cells = load_cells(maps_dir, level_map.scene_id)
            if level_map.kind == "fixed_listener":
                idx = np.array([cells.index_of(r, c) for r, c in level_map.cells_ij], dtype=np.int64)
            else:
                idx = np.full(len(level_map), _anchor_index(cells, level_map), dtype=np.int64)
            if spec.name == "ego":  # the crop follows each cell's direction
                outs = []
                for i in range(0, len(idx), bs):
                    img = _images(cells, idx[i:i + bs], spec, direction[i:i + bs]).to(dev)
                    outs.append(model(dirdis[i:i + bs].to(dev), img))
            else:
                from anavi.models.features import encode_batches
                from anavi.models.nets import image_channels

                size = (int(spec.image_height), int(spec.image_width))
                group = {1: "pano_depth", 4: "pano_rgbd"}.get(image_channels(spec.name), "pano")
                rgb, dep = _prepared(_cells_key(maps_dir, level_map.scene_id), str(maps_dir), level_map.scene_id,
                                     group, size)
                uniq, inverse = np.unique(idx, return_inverse=True)  # each panorama encoded once

                def images(sel: torch.Tensor) -> torch.Tensor:
                    t = torch.from_numpy(uniq[sel.numpy()])
                    return normalise_images(None if rgb is None else rgb[t], None if dep is None else dep[t])

                feats = encode_batches(model, images, len(uniq), dev)  # the stored precision
                rows = torch.from_numpy(inverse.astype(np.int64))
                outs = [model.head(_take(feats, rows[i:i + bs], dev), dirdis[i:i + bs].to(dev))
                        for i in range(0, len(idx), bs)]
                if head is not None and head.kind == "look":
                    gains = [head.predict_features(gain_features(
                        model, head.kind, {"dirdis": dirdis[i:i + bs], "features": _take(feats, rows[i:i + bs], dev)},
                        dev), dirdis[i:i + bs]) for i in range(0, len(idx), bs)]
        else:
            outs = [model(dirdis[i:i + bs].to(dev)) for i in range(0, len(dirdis), bs)]
            if head is not None and head.kind != "oracle":  # the oracle reads map geometry the cells lack
                gains = [head.predict_features(gain_features(model, head.kind, {"dirdis": dirdis}, dev), dirdis)]
    db = outputs_to_db(torch.cat(outs), m) if outs else np.zeros(0)
    g = np.concatenate(gains) if gains else None
    if g is not None and level_map.gains_db is not None and g.shape[1] != level_map.gains_db.shape[1]:
        g = None  # a model of other bands than the map's
    return level_map.with_values(db, name or spec.name, gains_db=g, spec=spec.model_dump(),
                                 seconds=round(time.perf_counter() - t0, 3))
