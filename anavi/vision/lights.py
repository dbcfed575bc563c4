"""Ceiling lights of a scene for the renderer: a grid per room of the layout, or derived from the mesh.

:func:`ceiling_lights` places about one light per 20 m^2 in each room of a layout (``LIGHT_BELOW_CEILING_M``
below its ceiling); for a layout without rooms (imported scenes) :func:`lights_from_mesh` derives them from
the mesh's ceiling faces.  Positions in m, Z up.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from anavi.scenes.layout import SceneLayout
from anavi.semantics.categories import MPCAT40
from anavi.semantics.mesh import SceneMesh
from anavi.vision.panorama import RenderError

__all__ = ["LIGHT_BELOW_CEILING_M", "LIGHT_SPACING_M", "ceiling_lights", "lights_from_mesh"]

LIGHT_BELOW_CEILING_M = 0.2
LIGHT_SPACING_M = math.sqrt(20.0)  # one light per ~20 m^2 of ceiling


def ceiling_lights(mesh: SceneMesh | None, layout: SceneLayout | None,
                   spacing_m: float = LIGHT_SPACING_M) -> np.ndarray:
    """Ceiling light positions of a scene: a grid of about one light per 20 m^2 in each room.

    Parameters
    ----------
    mesh : SceneMesh or None
        Used (:func:`lights_from_mesh`) when the layout has no rooms (imported scenes).
    layout : SceneLayout or None
        Rooms with interiors ``x0..x1`` x ``y0..y1`` and ``ceiling_z`` (m).
    spacing_m : float
        Target distance between lights, m.

    Returns
    -------
    (L, 3) float64 light positions, m, ``LIGHT_BELOW_CEILING_M`` below each room's ceiling.

    Raises
    ------
    RenderError
        When neither a layout with rooms nor a mesh is given.
    """
    rooms = list(layout.rooms) if layout is not None else []
    if not rooms:
        if mesh is None:
            raise RenderError("ceiling_lights: need a layout with rooms or a mesh")
        return lights_from_mesh(mesh, spacing_m)
    out = []
    for room in rooms:
        w, h = room.x1 - room.x0, room.y1 - room.y0
        nx, ny = max(1, round(w / spacing_m)), max(1, round(h / spacing_m))
        xs = room.x0 + (np.arange(nx) + 0.5) * w / nx
        ys = room.y0 + (np.arange(ny) + 0.5) * h / ny
        z = room.ceiling_z - LIGHT_BELOW_CEILING_M
        out += [(x, y, z) for x in xs for y in ys]
    return np.asarray(out, dtype=np.float64).reshape(-1, 3)


def lights_from_mesh(mesh: SceneMesh, spacing_m: float = LIGHT_SPACING_M) -> np.ndarray:
    """Derive ceiling lights from the mesh: about one per ``spacing_m^2`` of each ceiling.

    Downward-facing faces of category ``ceiling`` (or, when there are none, every downward face in the
    top quarter of the bounding box) are split into connected pieces (by shared vertices; for triangle
    soups by vertices merged at 1 mm), so that each room's ceiling slab of a procedural scene gets its
    own light(s).  Each piece of at least 1 m^2 (the
    largest piece when none is) is sampled at about 1 point per m^2, its points are binned on a
    ``spacing_m`` grid, and each bin gets one light at its sample point nearest to the bin's
    area-weighted mean, ``LIGHT_BELOW_CEILING_M`` below the ceiling.

    Returns
    -------
    (L, 3) float64, m.  When the mesh has no downward faces at all, one light 0.2 m below the top of
    the bounding box at its centre.
    """
    lo, hi = mesh.bounds
    tri = mesh.vertices[mesh.faces]
    normals = mesh.face_normals()
    area = mesh.face_areas()
    down = (normals[:, 2] < -0.7) & (area > 1e-9)
    ceil = down & (mesh.category_id == MPCAT40.index("ceiling"))
    if not ceil.any():
        ceil = down & (tri[:, :, 2].mean(axis=1) > lo[2] + 0.75 * (hi[2] - lo[2]))
    if not ceil.any():
        return np.array([[(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] - LIGHT_BELOW_CEILING_M]])
    faces = np.flatnonzero(ceil)

    def pieces(vid: np.ndarray) -> np.ndarray:
        _, vid = np.unique(vid.reshape(-1, 3 if vid.ndim == 3 else 1), axis=0, return_inverse=True)
        vid = vid.reshape(-1, 3)
        edges = np.concatenate([vid[:, [0, 1]], vid[:, [1, 2]]])
        n_v = int(vid.max()) + 1
        graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n_v, n_v))
        return connected_components(graph, directed=False)[1][vid[:, 0]]

    # connected pieces of the ceiling: by shared vertices (procedural scenes: one slab per room) or, for
    # triangle soups, by vertices merged at 1 mm
    piece = pieces(mesh.faces[faces])
    piece_area = np.bincount(piece, weights=area[faces])
    if piece_area[piece_area >= 1.0].sum() < 0.5 * piece_area.sum():
        piece = pieces(np.round(mesh.vertices[mesh.faces[faces]] * 1000).astype(np.int64))
        piece_area = np.bincount(piece, weights=area[faces])
    keep = piece_area >= 1.0
    if not keep.any():
        keep[np.argmax(piece_area)] = True
    lights = []
    for pc in np.flatnonzero(keep):
        pts, wts = [], []
        for f in faces[piece == pc]:
            t, a = tri[f], area[f]
            k = int(min(30, max(1, math.ceil(math.sqrt(a)))))
            i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
            lower, upper = (i + j) < k, (i + j) < k - 1
            bary = np.concatenate([np.stack([(i[lower] + 1 / 3) / k, (j[lower] + 1 / 3) / k], 1),
                                   np.stack([(i[upper] + 2 / 3) / k, (j[upper] + 2 / 3) / k], 1)])
            pts.append(t[0] + bary[:, :1] * (t[1] - t[0]) + bary[:, 1:] * (t[2] - t[0]))
            wts.append(np.full(len(bary), a / (k * k)))
        p, w = np.concatenate(pts), np.concatenate(wts)
        span = p[:, :2].max(axis=0) - p[:, :2].min(axis=0)
        n_cells = np.maximum(1, np.round(span / spacing_m)).astype(np.int64)
        cell = np.minimum((n_cells * (p[:, :2] - p[:, :2].min(axis=0)) / np.maximum(span, 1e-9)).astype(np.int64),
                          n_cells - 1)
        key = cell[:, 0] * n_cells[1] + cell[:, 1]
        for c in np.unique(key):
            sel = key == c
            mean = np.average(p[sel], axis=0, weights=w[sel])
            best = p[sel][np.argmin(np.linalg.norm(p[sel] - mean, axis=1))]
            lights.append(best - [0.0, 0.0, LIGHT_BELOW_CEILING_M])
    return np.asarray(lights, dtype=np.float64)
