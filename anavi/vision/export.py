"""One stored panorama as ordinary files (``anavi views export``): what a user opens outside anavi.

:func:`view_files` turns a :class:`~anavi.vision.panorama.Panorama` into named file contents:

* ``<pose_id>.rgb.png`` -- the (H, 4W) RGB panorama (left edge looks at 45 degrees, clockwise);
* ``<pose_id>.depth.npy`` -- (H, 4W) float32 metric depth, m, ``inf`` where the ray hits nothing
  (``anavi predict --depth`` reads it as it is);
* ``<pose_id>.material_ids.npy`` / ``.category_ids.npy`` -- (H, 4W) int16 ids (-1: no hit) into
  ``anavi.semantics.materials.MATERIAL_NAMES`` / ``anavi.semantics.categories.MPCAT40``;
* ``<pose_id>.material_ids.png`` / ``.category_ids.png`` -- the same ids in colour (:func:`id_colours`);
* ``<pose_id>.legend.csv`` -- ``kind, id, name, r, g, b, pixels`` for every id in the picture;
* ``<pose_id>.view.json`` -- scene, pose, camera position (m), pitch, sizes and the conventions.
"""

from __future__ import annotations

import colorsys
import csv
import io
import json

import numpy as np

from anavi.png import encode_png

__all__ = ["NO_HIT_RGB", "id_colours", "id_picture", "view_files"]

NO_HIT_RGB = (0, 0, 0)


def id_colours(n: int) -> np.ndarray:
    """(n, 3) uint8 colours, one per id, far apart in hue (golden-ratio steps), fixed for every picture."""
    hues = np.mod(np.arange(int(n)) * 0.618033988749895, 1.0)
    rgb = [colorsys.hsv_to_rgb(h, 0.65 + 0.3 * (i % 2), 0.95 - 0.25 * ((i // 2) % 2)) for i, h in enumerate(hues)]
    return np.round(np.asarray(rgb, dtype=np.float64).reshape(-1, 3) * 255).astype(np.uint8)


def id_picture(ids: np.ndarray, n_ids: int) -> np.ndarray:
    """(H, W, 3) uint8 picture of (H, W) ids in ``[-1, n_ids)``: :func:`id_colours`, -1 (no hit) black."""
    ids = np.asarray(ids)
    if ids.size and (ids.min() < -1 or ids.max() >= n_ids):
        raise ValueError(f"id_picture: ids must lie in [-1, {n_ids}), got {int(ids.min())}..{int(ids.max())}")
    palette = np.vstack([id_colours(n_ids), np.array([NO_HIT_RGB], dtype=np.uint8)])  # index -1 -> last row
    return palette[ids.astype(np.int64)]


def _png(img: np.ndarray) -> bytes:
    return encode_png(np.ascontiguousarray(img))


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def view_files(pano, pose_id: str, meta: dict) -> dict[str, bytes]:
    """The files of one panorama, by name (see the module docstring).

    Parameters
    ----------
    pano : :class:`~anavi.vision.panorama.Panorama` (rgb, depth_m, material_id, category_id)
    pose_id : the robot position's id: the files' common prefix
    meta : extra fields of ``<pose_id>.view.json`` (scene_id, split, camera position, ...)

    Returns
    -------
    dict of file name -> bytes.
    """
    from anavi.semantics.categories import MPCAT40
    from anavi.semantics.materials import MATERIAL_NAMES

    h, w = pano.rgb.shape[:2]
    files = {f"{pose_id}.rgb.png": _png(pano.rgb),
             f"{pose_id}.depth.npy": _npy(np.asarray(pano.depth_m, dtype=np.float32))}
    rows = []
    for kind, ids, names in (("material", pano.material_id, MATERIAL_NAMES), ("category", pano.category_id, MPCAT40)):
        ids = np.asarray(ids, dtype=np.int16)
        files[f"{pose_id}.{kind}_ids.npy"] = _npy(ids)
        files[f"{pose_id}.{kind}_ids.png"] = _png(id_picture(ids, len(names)))
        colours = id_colours(len(names))
        values, counts = np.unique(ids, return_counts=True)
        for v, c in zip(values.tolist(), counts.tolist()):
            rgb = NO_HIT_RGB if v < 0 else tuple(int(x) for x in colours[v])
            rows.append([kind, v, "(no hit)" if v < 0 else names[v], *rgb, c])
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["kind", "id", "name", "r", "g", "b", "pixels"])
    writer.writerows(rows)
    files[f"{pose_id}.legend.csv"] = buf.getvalue().encode()
    depth = np.asarray(pano.depth_m, dtype=np.float64)
    hit = np.isfinite(depth)
    info = {
        "pose_id": pose_id, **meta, "height_px": int(h), "width_px": int(w),
        "depth_m": {"min": float(depth[hit].min()) if hit.any() else None,
                    "max": float(depth[hit].max()) if hit.any() else None, "no_hit_pixels": int((~hit).sum())},
        "conventions": {
            "columns": "left to right clockwise seen from above; the left edge looks at azimuth 45 deg, "
                       "view k faces -90 k deg (0, 270, 180, 90), azimuth counter-clockwise from the scene's +x axis",
            "depth": "metres along each pixel's ray; inf where nothing is hit",
            "ids": "-1 where nothing is hit; legend.csv names every id present",
        },
        "files": sorted([*files, f"{pose_id}.view.json"]),
    }
    files[f"{pose_id}.view.json"] = json.dumps(info, indent=2).encode()
    return files
