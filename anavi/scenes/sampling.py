"""The paper's robot/listener pose sampling over a navigability grid.

ANAVI (appendix): "We first divide the map into grids to get 100 points.  These points serve as
circle centres to sample a suitable navigable point within 20 metres radius for the robot's location
as the source.  We then use the robot's location as the circle centre and sample a listener location
within 10 metres radius."  This module does that completely and reproducibly (the reference code
used only half of the centre grid and set no seed):

1. :func:`circle_centres`: ``n_centres`` points on a regular grid that spans the bounding box of the
   navigable cells (cell-centred, aspect-matched to the box, trimmed evenly to exactly ``n``).
2. The centres are visited in a seeded random order, cycling until ``n_samples`` rows exist.  On each
   visit the robot is a navigable cell drawn uniformly among those whose centre lies within
   ``robot_radius_from_centre_m`` of the circle centre (a centre without any is skipped).
3. ``listeners_per_robot`` listeners are drawn uniformly without replacement among navigable cells of
   the robot's component whose centre lies within ``listener_radius_m`` (horizontal) of the robot, at
   least ``min_distance_m`` away, with ``|listener_z - source_z| < max_height_diff_m``.  A robot with
   fewer candidates gets them all; one with none is dropped and the next centre is visited.  The
   last pose is cut short so that exactly ``n_samples`` rows come out.

Positions are cell centres plus a uniform jitter within the cell (so that distances are not
quantised to the grid), so every point lies inside its navigable cell; a listener whose jittered
distance would leave ``[min_distance_m, listener_radius_m]`` falls back to its cell centre.  Heights
use the cell's floor: ``source_z = floor_z + source_height_m``, ``listener_z = floor_z +
listener_height_m``, ``camera_z = floor_z + camera_height_m`` (at the robot).

``geodesic_m`` is the shortest 8-connected path over navigable cells between the two cells
(Dijkstra, edges ``cell`` or ``cell*sqrt(2)``), at least the straight distance; an 8-connected
path overestimates the true shortest path by up to 8.2 % (``(sqrt(2) - 1) * sin`` of the heading).
``line_of_sight`` is true when no mesh triangle lies on the segment source -> listener (Embree).
``same_room`` is true when both lie in the same room (``room_id >= 0``).
"""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
from scipy.sparse.csgraph import dijkstra

from anavi.config import PosesParams
from anavi.io import conform
from anavi.quantise import ANGLE_RESOLUTION_DEG, LENGTH_RESOLUTION_M, quantise
from anavi.scenes.navigability import NavGrid, nav_graph, ray_intersector
from anavi.schemas import POSES
from anavi.semantics.mesh import SceneMesh

#: A hit closer than this to the listener (m) does not block the line of sight.
LOS_EPS_M = 1e-3


class SamplingError(ValueError):
    """No robot/listener pair can be drawn from a scene; the message names the scene."""


def circle_centres(grid: NavGrid, n_centres: int) -> np.ndarray:
    """The paper's grid of circle centres over the navigable area.

    A ``nx`` x ``ny`` cell-centred grid over the bounding box of the navigable cell centres, with
    ``nx / ny`` close to the box's aspect ratio and ``nx * ny >= n_centres``; when the product is
    larger, ``n_centres`` of them are kept at evenly spaced positions in row-major order.

    Returns
    -------
    (n_centres, 2) float64 xy, m
    """
    if n_centres < 1:
        raise ValueError(f"n_centres must be >= 1, got {n_centres}")
    rows, cols = np.nonzero(grid.navigable)
    if len(rows) == 0:
        raise SamplingError("circle_centres: the grid has no navigable cell")
    x, y = grid.cell_to_world(rows, cols)
    x0, x1, y0, y1 = x.min(), x.max(), y.min(), y.max()
    w, h = max(x1 - x0, grid.cell_size_m), max(y1 - y0, grid.cell_size_m)
    nx = int(min(n_centres, max(1, round(math.sqrt(n_centres * w / h)))))
    ny = math.ceil(n_centres / nx)
    gx = x0 + (np.arange(nx) + 0.5) / nx * (x1 - x0)
    gy = y0 + (np.arange(ny) + 0.5) / ny * (y1 - y0)
    xx, yy = np.meshgrid(gx, gy)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    if len(pts) > n_centres:
        keep = np.unique(np.round(np.linspace(0, len(pts) - 1, n_centres)).astype(np.int64))
        pts = pts[keep]
    return pts


def _dijkstra_to(graph, src: int, targets: np.ndarray, limit: float) -> np.ndarray:
    d = dijkstra(graph, directed=True, indices=src, limit=limit)[targets]
    if not np.isfinite(d).all():
        d = dijkstra(graph, directed=True, indices=src)[targets]
    return d


def geodesic_m(grid: NavGrid, max_step_m: float, src_rc: tuple[int, int], dst_rc) -> np.ndarray:
    """Shortest 8-connected path length over navigable cells from one cell to others, m.

    Parameters
    ----------
    grid : the navigability grid
    max_step_m : largest floor step an edge may climb, m
    src_rc : (row, col) of the start cell (navigable)
    dst_rc : (K, 2) (row, col) of the end cells

    Returns
    -------
    (K,) float64 path lengths between cell centres, m (inf where unreachable)
    """
    graph, node_of = nav_graph(grid, max_step_m)
    dst = np.atleast_2d(np.asarray(dst_rc, dtype=np.int64))
    s, t = node_of[src_rc[0], src_rc[1]], node_of[dst[:, 0], dst[:, 1]]
    if s < 0 or (t < 0).any():
        raise ValueError("geodesic_m: start and end cells must be navigable")
    return dijkstra(graph, directed=True, indices=int(s))[t]


def line_of_sight(mesh_or_rmi, a: np.ndarray, b: np.ndarray, eps_m: float = LOS_EPS_M) -> np.ndarray:
    """Whether no triangle lies on each segment ``a[i] -> b[i]``.

    Parameters
    ----------
    mesh_or_rmi : a :class:`SceneMesh` or an Embree intersector from :func:`ray_intersector`
    a, b : (N, 3) segment ends, m
    eps_m : hits within this distance of ``b`` do not count, m

    Returns
    -------
    (N,) bool
    """
    rmi = ray_intersector(mesh_or_rmi.to_trimesh()) if isinstance(mesh_or_rmi, SceneMesh) else mesh_or_rmi
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    out = np.ones(len(a), dtype=bool)
    if len(a) == 0:
        return out
    d = b - a
    length = np.linalg.norm(d, axis=1)
    ok = length > eps_m
    dirs = d[ok] / length[ok, None]
    _, ray, loc = rmi.intersects_id(a[ok], dirs, multiple_hits=False, return_locations=True)
    t = np.einsum("ij,ij->i", loc - a[ok][ray], dirs[ray])
    idx = np.flatnonzero(ok)[ray]
    out[idx[t < length[idx] - eps_m]] = False
    return out


def sample_poses(
    grid: NavGrid,
    mesh: SceneMesh,
    params: PosesParams,
    n_samples: int,
    rng: np.random.Generator,
    scene_id: str,
    split: str,
) -> pa.Table:
    """Draw ``n_samples`` robot/listener pairs the paper's way (see the module docstring).

    Parameters
    ----------
    grid : the scene's navigability grid
    mesh : the scene (for line of sight)
    params : the ``poses`` block (radii, heights, counts)
    n_samples : number of rows to return, >= 0
    rng : the only source of randomness
    scene_id, split : written into every row and the ids

    Returns
    -------
    pyarrow.Table conforming to :data:`anavi.schemas.POSES`, ``n_samples`` rows, ordered by pose then
    listener.

    Raises
    ------
    SamplingError
        When the grid has no navigable cell or no robot/listener pair satisfies the constraints.
    """
    where = f"{scene_id}: sample_poses"
    if n_samples < 0:
        raise ValueError(f"{where}: n_samples must be >= 0, got {n_samples}")
    if n_samples == 0:
        return POSES.empty_table()
    cs = grid.cell_size_m
    rows, cols = np.nonzero(grid.navigable)
    if len(rows) == 0:
        raise SamplingError(f"{where}: the grid has no navigable cell")
    nx_, ny_ = grid.cell_to_world(rows, cols)
    xy = np.column_stack([nx_, ny_])
    comp = grid.component[rows, cols]
    fz = grid.floor_z[rows, cols]
    by_comp = np.argsort(comp, kind="stable")
    members = np.split(by_comp, np.flatnonzero(np.diff(comp[by_comp])) + 1)  # cells of each component
    graph, node_of = nav_graph(grid, float(params.max_step_m))
    node = node_of[rows, cols]

    centres = circle_centres(grid, int(params.n_centres))
    r_centre = float(params.robot_radius_from_centre_m)
    near = [np.flatnonzero(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) <= r_centre) for cx, cy in centres]
    order = [int(c) for c in rng.permutation(len(centres)) if len(near[c])]
    if not order:
        raise SamplingError(f"{where}: no navigable cell within robot_radius_from_centre_m of any circle centre")

    R, rmin = float(params.listener_radius_m), float(params.min_distance_m)
    dz0 = float(params.listener_height_m) - float(params.source_height_m)
    k_max = int(params.listeners_per_robot)
    max_fail = max(1000, 10 * len(order))

    out_src, out_lst, out_srcxy, out_lstxy, out_centre, out_pose, out_l, out_geo = [], [], [], [], [], [], [], []
    total, pose, visit, fails = 0, 0, 0, 0
    while total < n_samples:
        c = order[visit % len(order)]
        visit += 1
        s = int(near[c][rng.integers(len(near[c]))])
        sxy = xy[s] + rng.uniform(-cs / 2, cs / 2, size=2)
        cand = members[comp[s]]
        d = np.hypot(xy[cand, 0] - sxy[0], xy[cand, 1] - sxy[1])
        ok = (d >= rmin) & (d <= R) & (np.abs(fz[cand] - fz[s] + dz0) < params.max_height_diff_m)
        cand = cand[ok]
        if len(cand) == 0:
            fails += 1
            if fails >= max_fail:
                raise SamplingError(
                    f"{where}: no robot/listener pair found in {fails} tries (navigable components too small "
                    f"for min_distance_m={rmin} within listener_radius_m={R}?)"
                )
            continue
        fails = 0
        k = min(k_max, len(cand), n_samples - total)
        lst = cand[rng.choice(len(cand), size=k, replace=False)]
        lxy = xy[lst] + rng.uniform(-cs / 2, cs / 2, size=(k, 2))
        dl = np.hypot(*(lxy - sxy).T)
        back = (dl < rmin) | (dl > R)
        lxy[back] = xy[lst[back]]
        dl = np.hypot(*(lxy - sxy).T)
        limit = 1.5 * float(dl.max()) + 4 * cs + 1.0
        geo = _dijkstra_to(graph, int(node[s]), node[lst], limit)
        out_src.append(np.full(k, s))
        out_lst.append(lst)
        out_srcxy.append(np.tile(sxy, (k, 1)))
        out_lstxy.append(lxy)
        out_centre.append(np.full(k, c))
        out_pose.append(np.full(k, pose))
        out_l.append(np.arange(k))
        out_geo.append(geo)
        total += k
        pose += 1

    src, lst = np.concatenate(out_src), np.concatenate(out_lst)
    sxy, lxy = np.concatenate(out_srcxy), np.concatenate(out_lstxy)
    pose_i, l_i = np.concatenate(out_pose), np.concatenate(out_l)
    s_floor, l_floor = fz[src], fz[lst]
    # the same bytes on every CPU (anavi/quantise.py): positions and lengths on a 1 um grid, directions on a
    # 1e-6 degree grid, each derived value computed from the rounded positions and then rounded itself
    sxy, lxy = quantise(sxy, LENGTH_RESOLUTION_M), quantise(lxy, LENGTH_RESOLUTION_M)
    sz = quantise(s_floor + params.source_height_m, LENGTH_RESOLUTION_M)
    lz = quantise(l_floor + params.listener_height_m, LENGTH_RESOLUTION_M)
    dxy = lxy - sxy
    dist = quantise(np.hypot(dxy[:, 0], dxy[:, 1]), LENGTH_RESOLUTION_M)
    direction = quantise(np.mod(np.degrees(np.arctan2(dxy[:, 1], dxy[:, 0])), 360.0), ANGLE_RESOLUTION_DEG)
    direction[direction >= 360.0] = 0.0
    geo = quantise(np.maximum(np.concatenate(out_geo), dist), LENGTH_RESOLUTION_M)
    a = np.column_stack([sxy, sz])
    b = np.column_stack([lxy, lz])
    los = line_of_sight(ray_intersector(mesh.to_trimesh()), a, b)
    s_room = grid.room_id[rows[src], cols[src]]
    l_room = grid.room_id[rows[lst], cols[lst]]
    pose_ids = np.array([f"{scene_id}-p{p:05d}" for p in range(pose)], dtype=object)
    pid = pose_ids[pose_i]
    sample_ids = [f"{p}-l{li:02d}" for p, li in zip(pid, l_i.tolist())]
    n = len(src)
    table = {
        "sample_id": sample_ids,
        "scene_id": [scene_id] * n,
        "split": [split] * n,
        "pose_id": pid.tolist(),
        "centre_index": np.concatenate(out_centre).astype(np.int32),
        "source_x": sxy[:, 0],
        "source_y": sxy[:, 1],
        "source_z": sz,
        "listener_x": lxy[:, 0],
        "listener_y": lxy[:, 1],
        "listener_z": lz,
        "camera_z": quantise(s_floor + params.camera_height_m, LENGTH_RESOLUTION_M),
        "source_floor_z": s_floor,
        "listener_floor_z": l_floor,
        "source_row": rows[src].astype(np.int32),
        "source_col": cols[src].astype(np.int32),
        "listener_row": rows[lst].astype(np.int32),
        "listener_col": cols[lst].astype(np.int32),
        "component_id": comp[src].astype(np.int32),
        "distance_m": dist,
        "direction_deg": direction,
        "height_diff_m": quantise(lz - sz, LENGTH_RESOLUTION_M),
        "geodesic_m": geo,
        "line_of_sight": los,
        "source_room_id": s_room.astype(np.int32),
        "listener_room_id": l_room.astype(np.int32),
        "same_room": (s_room == l_room) & (s_room >= 0),
    }
    return conform(table, POSES, where)
