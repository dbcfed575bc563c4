"""Orientation of an imported mesh: the up-axis rotation, and every face's winding turned towards the air.

:func:`up_axis_rotation` takes a file's up axis to +Z; :func:`orient_faces` decides which faces must be
reversed so that their normals point into the air volume (anavi's convention), from closed components
(signed volume, enclosure test) and Embree rays cast from air points above the floor.  The helpers for face
normals and areas (``_face_normals``), the floor-level search (``_lowest_level``), vertex merging and the
watertightness test are shared with :mod:`anavi.scenes.importer`.  Pure numpy / trimesh, nothing is read or
written.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

__all__ = ["orient_faces", "up_axis_rotation"]

# Geometry thresholds of the orientation and the floor search (m, or |cos| for normals).
_HORIZONTAL_NZ = 0.7  # |nz| above this: a horizontal face (within ~45 deg)
_LEVEL_WINDOW_M = 0.05  # faces within this height of each other form one level
_LEVEL_AREA_FRACTION = 0.05  # a level is significant when it holds this share of the candidate area
_SEED_HEIGHT_M = 1.0  # air seed points are lifted this far above the floor (or half-way to what is above)
_N_SEEDS = 64
_N_DIRECTIONS = 128


# -------------------------------------------------------------------------------------- transforms
def up_axis_rotation(up_axis: str) -> np.ndarray:
    """(3, 3) proper rotation that takes the file's ``up_axis`` to +Z.

    ``y`` is the glTF convention: ``(x, y, z) -> (x, -z, y)`` (a +90 deg turn about X), as Blender
    imports glTF.  Raises :class:`ValueError` for an unknown axis.
    """
    table = {
        "z": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "-z": [[1, 0, 0], [0, -1, 0], [0, 0, -1]],
        "y": [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
        "-y": [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
        "x": [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
        "-x": [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],
    }
    if up_axis not in table:
        raise ValueError(f"unknown up_axis {up_axis!r}; expected one of {', '.join(table)}")
    return np.asarray(table[up_axis], dtype=np.float64)


def _face_normals(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) unit normals (zero when degenerate) and (F,) areas, m^2."""
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    unit = np.divide(n, norm[:, None], out=np.zeros_like(n), where=norm[:, None] > 0)
    return unit, 0.5 * norm


def _lowest_level(z: np.ndarray, area: np.ndarray) -> float | None:
    """Lowest height (m) holding a significant share of the area, ``None`` for no faces.

    A level at face height ``z_i`` is significant when the faces within ``_LEVEL_WINDOW_M`` above it
    hold at least ``_LEVEL_AREA_FRACTION`` of ``area.sum()``; this ignores slivers and small ledges
    below the real floor.  Falls back to the lowest height.
    """
    if len(z) == 0:
        return None
    order = np.argsort(z, kind="stable")
    zs, cum = z[order], np.concatenate([[0.0], np.cumsum(area[order])])
    total = cum[-1]
    if total <= 0:
        return float(zs[0])
    end = np.searchsorted(zs, zs + _LEVEL_WINDOW_M, side="right")
    ok = (cum[end] - cum[np.arange(len(zs))]) >= _LEVEL_AREA_FRACTION * total
    return float(zs[np.argmax(ok)] if ok.any() else zs[0])


# ----------------------------------------------------------------------------------- orientation
def _fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = math.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


def _merge_ids(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merged vertices (1 um grid) and the (V,) map from the original vertex ids."""
    key = np.round(v / 1e-6).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return v[first], inverse.ravel()


def _components(fm: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """(F,) connected-component label of each face; components never cross groups."""
    labels = np.empty(len(fm), dtype=np.int64)
    base = 0
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        adj = trimesh.graph.face_adjacency(faces=fm[idx])
        lab = trimesh.graph.connected_component_labels(adj, node_count=len(idx))
        labels[idx] = lab + base
        base += int(lab.max()) + 1
    return labels


def _is_watertight(faces: np.ndarray) -> bool:
    """Every undirected edge shared by exactly two faces."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool(len(counts)) and bool((counts == 2).all())


def orient_faces(vertices: np.ndarray, faces: np.ndarray, groups: np.ndarray,
                 locked_up: np.ndarray, locked_down: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
    """Decide, per face, whether its winding must be reversed so that its normal faces the air.

    Method (vertices merged on a 1 um grid; components are face-connected parts of one group):

    1. The whole mesh is one closed component (a room as a closed surface, e.g. the STL): make the
       winding consistent and flip everything if the signed volume is positive, so that the normals
       face the enclosed air (the signed volume is then negative).
    2. Otherwise each closed (watertight) component is made consistent and given positive volume
       (outward normals: a solid wall slab, floor slab or piece of furniture), unless it *encloses*
       the rest (at least half of the other faces' centroids lie inside it): then it is a room
       shell and gets inward normals.
    3. Open components: faces marked ``locked_up``/``locked_down`` (horizontal faces of mapped floor /
       ceiling groups) are turned to face +Z / -Z.  Every other face is oriented by a vote of
       Embree rays cast in 128 directions from up to 64 air points (floor points lifted by 1 m, or
       half-way to what is above them; points inside closed solids or outside every enclosure are
       dropped): a face hit first by a ray must face the ray's origin.  Faces no ray reaches follow
       their component's summed vote, or keep the file's winding when no face of the component is
       reached.

    Limits: surfaces seen from the air on both sides (single-sheet partitions, open boxes) follow
    the majority of the rays; a scene whose floor cannot be found (no floor group and no horizontal
    faces) gets no air points and keeps the file's winding for open parts.

    Parameters
    ----------
    vertices : (V, 3) float64, m, Z up
    faces : (F, 3) int vertex ids
    groups : (F,) int group id of each face
    locked_up, locked_down : (F,) bool, faces that must face +Z / -Z

    Returns
    -------
    flip : (F,) bool, faces whose winding must be reversed
    info : dict with ``orientation``, ``n_enclosures``, ``n_air_seeds``
    """
    n_faces = len(faces)
    vm, vid = _merge_ids(vertices)
    fm = vid[faces]
    labels = _components(fm, groups)
    n_comp = int(labels.max()) + 1
    normals, areas = _face_normals(vertices, faces)
    centroids = vertices[faces].mean(axis=1)
    flip = np.zeros(n_faces, dtype=bool)

    comp_faces = [np.flatnonzero(labels == c) for c in range(n_comp)]
    closed = np.array([_is_watertight(fm[idx]) for idx in comp_faces])

    def consistent_flip(idx: np.ndarray, outward: bool) -> np.ndarray:
        mesh = trimesh.Trimesh(vm, fm[idx], process=False, validate=False)
        trimesh.repair.fix_winding(mesh)
        new_n, _ = _face_normals(vm, np.asarray(mesh.faces))
        f = np.einsum("ij,ij->i", new_n, normals[idx]) < 0
        if (mesh.volume > 0) != outward:
            f = ~f
        return f

    if n_comp == 1 and closed[0]:
        flip[:] = consistent_flip(comp_faces[0], outward=False)
        return flip, {"orientation": "signed_volume", "n_enclosures": 1, "n_air_seeds": 0}

    # 2. closed components: solids (outward) or enclosures (inward)
    solids: list[trimesh.Trimesh] = []
    enclosures: list[trimesh.Trimesh] = []
    stride = max(1, n_faces // 2000)
    for c in np.flatnonzero(closed):
        idx = comp_faces[c]
        flip[idx] = consistent_flip(idx, outward=True)
        f_out = faces[idx].copy()
        f_out[flip[idx]] = f_out[flip[idx]][:, ::-1]
        body = trimesh.Trimesh(vertices, f_out, process=False, validate=False)
        others = centroids[labels != c][::stride]
        lo, hi = vertices[faces[idx]].reshape(-1, 3).min(0), vertices[faces[idx]].reshape(-1, 3).max(0)
        in_box = np.all((others >= lo) & (others <= hi), axis=1)
        encloses = len(others) > 0 and in_box.mean() >= 0.5 and \
            RayMeshIntersector(body).contains_points(others[in_box]).sum() >= 0.5 * len(others)
        if encloses:
            flip[idx] = ~flip[idx]
            enclosures.append(body)
        else:
            solids.append(body)

    # 3a. locked horizontal faces of open components
    open_face = ~closed[labels]
    lock = open_face & (locked_up | locked_down)
    flip[open_face & locked_up] = normals[open_face & locked_up, 2] < 0
    flip[open_face & locked_down] = normals[open_face & locked_down, 2] > 0
    cur_n = np.where(flip[:, None], -normals, normals)

    free = open_face & ~lock
    n_seeds = 0
    if free.any():
        seeds = _air_seeds(vertices, faces, cur_n, centroids, areas, locked_up, closed[labels],
                           solids, enclosures)
        n_seeds = len(seeds)
        vote = np.zeros(n_faces)
        if n_seeds:
            dirs = _fibonacci_sphere(_N_DIRECTIONS)
            origins = np.repeat(seeds, len(dirs), axis=0)
            dir_all = np.tile(dirs, (len(seeds), 1))
            hit = RayMeshIntersector(trimesh.Trimesh(vertices, faces, process=False, validate=False)) \
                .intersects_first(origins, dir_all)
            ok = hit >= 0
            np.add.at(vote, hit[ok], -np.einsum("ij,ij->i", cur_n[hit[ok]], dir_all[ok]))
        comp_vote = np.bincount(labels, weights=vote, minlength=n_comp)
        decided = np.where(np.abs(vote) > 1e-9, vote, comp_vote[labels])
        flip[free] = decided[free] < 0
    info = {"orientation": "components_and_rays", "n_enclosures": len(enclosures), "n_air_seeds": n_seeds}
    return flip, info


def _air_seeds(vertices, faces, cur_n, centroids, areas, floor_up, face_closed, solids, enclosures):
    """(S, 3) points in the air: above floor faces, out of solids, inside an enclosure if any."""
    up = cur_n[:, 2] > _HORIZONTAL_NZ
    cand = floor_up & up
    if not cand.any():
        # no mapped floor: the lowest significant level of the horizontal faces (open parts either way up)
        horiz = np.where(face_closed, up, np.abs(cur_n[:, 2]) > _HORIZONTAL_NZ)
        level = _lowest_level(centroids[horiz, 2], areas[horiz])
        if level is None:
            return np.empty((0, 3))
        cand = horiz & (np.abs(centroids[:, 2] - level) <= _LEVEL_WINDOW_M)
    idx = np.flatnonzero(cand & (areas > 0))
    if len(idx) == 0:
        return np.empty((0, 3))
    rng = np.random.default_rng(0)  # geometry must not depend on the material seed
    pick = rng.choice(idx, size=4 * _N_SEEDS, p=areas[idx] / areas[idx].sum())
    r1, r2 = np.sqrt(rng.random(len(pick))), rng.random(len(pick))
    tri = vertices[faces[pick]]
    pts = (1 - r1)[:, None] * tri[:, 0] + (r1 * (1 - r2))[:, None] * tri[:, 1] + (r1 * r2)[:, None] * tri[:, 2]
    base = pts + np.array([0.0, 0.0, 1e-3])
    ray = RayMeshIntersector(trimesh.Trimesh(vertices, faces, process=False, validate=False))
    loc, index_ray, _ = ray.intersects_location(base, np.tile([0.0, 0.0, 1.0], (len(base), 1)),
                                                multiple_hits=False)
    dist = np.full(len(base), np.inf)
    dist[index_ray] = loc[:, 2] - base[index_ray, 2]
    keep = dist > 0.02
    seeds = base + np.minimum(_SEED_HEIGHT_M, 0.5 * dist)[:, None] * np.array([0.0, 0.0, 1.0])
    seeds = seeds[keep]
    for body in solids:
        if len(seeds):
            seeds = seeds[~RayMeshIntersector(body).contains_points(seeds)]
    if enclosures and len(seeds):
        inside = np.zeros(len(seeds), dtype=bool)
        for body in enclosures:  # enclosures face inward: test against an outward copy
            inside |= RayMeshIntersector(trimesh.Trimesh(body.vertices, body.faces[:, ::-1], process=False,
                                                         validate=False)).contains_points(seeds)
        seeds = seeds[inside]
    return seeds[:_N_SEEDS]
