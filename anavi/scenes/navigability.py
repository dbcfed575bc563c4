"""Navigability grid of a scene: where a ground robot can stand, and which cells connect.

The grid is a regular raster over the xy bounds of the scene's floor, ``cell_size_m`` wide, with
cell centres at ``(k + 0.5) * cell_size_m`` (half-integer multiples, so that round-number walls
never pass through a cell centre).  Row index runs along +y, column index along +x.

How a grid is computed (:func:`compute_navigability`)
-----------------------------------------------------
1. **Floor.**  Faces of category ``floor`` whose unit normal has ``nz > 0.7`` are floor surfaces.
   A vertical ray is cast down through every cell centre (Embree through trimesh) and every floor
   hit is a candidate.  A candidate is *covered* when the first surface straight above it (more than
   ``floor_clearance_m`` up) faces upwards, i.e. the candidate lies inside a solid: the mesh
   contract has normals pointing into the air, so a surface seen from its back is seen from
   inside.  The cell's floor is the lowest uncovered candidate; when every candidate is covered
   (under a wall, a sofa resting on the floor) it is the lowest one and the cell is an obstacle.
   **Single-storey assumption:** one floor level per cell; where storeys overlap, only the lowest
   is kept.  Raised floors that are separate surfaces (a 1 m platform) are their own level.
2. **Obstacles** are all geometry (every face except the floor surfaces of step 1) between
   ``floor_z + floor_clearance_m`` and ``floor_z + robot_height_m`` of a cell, found three ways:

   (a) horizontal cross-sections of the mesh at several heights in that band, densely rasterised;
   each section segment is nudged 1 mm into the solid side of its face, so a wall face lying on a
   cell boundary marks the cell inside the wall.  Faces of category ``floor`` are left out of the
   sections: the sides of a raised floor are judged by the floor-step rule of step 3, so a 0.1 m
   step stays climbable when ``max_step_m >= 0.1``;
   (b) a vertical ray from the band's bottom: any hit below the band's top (table tops, shelves);
   (c) solid interiors: four horizontal rays (+-x, +-y) from the band's middle; a cell whose hits
   are mostly surfaces seen from their back is inside a solid (thick walls, columns).
3. **Inflation.**  Obstacles, cells without floor and cells beside a floor step higher than
   ``max_step_m`` (a cliff, a platform's edge) are dilated by ``robot_radius_m`` (Euclidean distance
   transform between cell centres).  ``navigable = has floor & not inflated``.
4. **Components**: 8-connected navigable cells whose floor heights differ by at most
   ``max_step_m``; relabelled by size so that 0 is the largest.
5. **Rooms.**  With a layout that has rooms, ``room_id = layout.room_at(cell centres)``.  Without
   (imported meshes), a geometric segmentation: free floor (floor and not obstacle, before robot
   inflation) is eroded by :data:`ROOM_EROSION_M` so that doorways (up to 1.0 m) close, the remaining
   cores of at least :data:`MIN_ROOM_CORE_M2` are labelled (8-connected, in scan order), and every
   floor cell takes the label of its nearest core cell (``distance_transform_edt`` indices).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.ndimage as ndi
import scipy.sparse as sp
import trimesh
from scipy.sparse.csgraph import connected_components

from anavi.config import PosesParams
from anavi.io import atomic_write_bytes
from anavi.quantise import FLOOR_RESOLUTION_M, quantise
from anavi.scenes.layout import SceneLayout
from anavi.semantics.categories import category_id
from anavi.semantics.mesh import SceneMesh

#: Erosion radius of free floor before labelling rooms geometrically, m (closes doorways up to 1.0 m).
ROOM_EROSION_M = 0.5
#: Smallest eroded core that becomes a room in the geometric segmentation, m^2.
MIN_ROOM_CORE_M2 = 0.5
#: Faces with a unit normal z above this are floor surfaces (when of category ``floor``).
FLOOR_NORMAL_Z = 0.7

_NPZ_KEYS = ("origin_xy", "cell_size_m", "floor_z", "navigable", "component", "room_id")
# The four forward neighbour offsets (drow, dcol) of an 8-connected grid.
_FORWARD = ((0, 1), (1, 0), (1, 1), (1, -1))


class NavigabilityError(ValueError):
    """A scene without usable floor, or an unreadable grid file; the message names the scene/file."""


@dataclass(frozen=True, eq=False)
class NavGrid:
    """A navigability raster.

    Attributes
    ----------
    origin_xy : (x, y) of the centre of cell (row 0, col 0), m
    cell_size_m : edge of a square cell, m
    floor_z : (R, C) float64 floor height of each cell, m; NaN where the cell has no floor
    navigable : (R, C) bool, a robot centred on the cell fits
    component : (R, C) int32 connected-component id, -1 where not navigable; 0 is the largest
    room_id : (R, C) int32 room of each cell, -1 outside rooms
    """

    origin_xy: tuple[float, float]
    cell_size_m: float
    floor_z: np.ndarray
    navigable: np.ndarray
    component: np.ndarray
    room_id: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin_xy", (float(self.origin_xy[0]), float(self.origin_xy[1])))
        object.__setattr__(self, "cell_size_m", float(self.cell_size_m))
        object.__setattr__(self, "floor_z", np.asarray(self.floor_z, dtype=np.float64))
        object.__setattr__(self, "navigable", np.asarray(self.navigable, dtype=bool))
        object.__setattr__(self, "component", np.asarray(self.component, dtype=np.int32))
        object.__setattr__(self, "room_id", np.asarray(self.room_id, dtype=np.int32))
        shape = self.floor_z.shape
        if len(shape) != 2 or any(a.shape != shape for a in (self.navigable, self.component, self.room_id)):
            raise NavigabilityError(
                f"NavGrid: floor_z, navigable, component and room_id must share one (R, C) shape, got "
                f"{[a.shape for a in (self.floor_z, self.navigable, self.component, self.room_id)]}"
            )

    # ------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        """(R, C): rows along y, columns along x."""
        return self.floor_z.shape  # type: ignore[return-value]

    @property
    def has_floor(self) -> np.ndarray:
        """(R, C) bool, the cell has a floor."""
        return np.isfinite(self.floor_z)

    def cell_to_world(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """Centre (x, y) of cells (row, col) (arrays of equal shape), m."""
        x = self.origin_xy[0] + np.asarray(col, dtype=np.float64) * self.cell_size_m
        y = self.origin_xy[1] + np.asarray(row, dtype=np.float64) * self.cell_size_m
        return x, y

    def world_to_cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Cell (row, col) containing points (x, y) (m); int64, may lie outside the grid."""
        col = np.floor((np.asarray(x, dtype=np.float64) - self.origin_xy[0]) / self.cell_size_m + 0.5)
        row = np.floor((np.asarray(y, dtype=np.float64) - self.origin_xy[1]) / self.cell_size_m + 0.5)
        return row.astype(np.int64), col.astype(np.int64)

    def in_bounds(self, row, col) -> np.ndarray:
        """Whether cells (row, col) lie inside the grid."""
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.shape[0]) & (col >= 0) & (col < self.shape[1])

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, C) x and (R, C) y of every cell centre, m."""
        rows, cols = np.indices(self.shape)
        return self.cell_to_world(rows, cols)

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the grid's outer cell edges, m (for ``imshow``)."""
        h = self.cell_size_m / 2
        x0, y0 = self.origin_xy
        return (x0 - h, x0 + (self.shape[1] - 1) * self.cell_size_m + h,
                y0 - h, y0 + (self.shape[0] - 1) * self.cell_size_m + h)

    # --------------------------------------------------------------- areas
    @property
    def cell_area_m2(self) -> float:
        return self.cell_size_m**2

    @property
    def n_floor_cells(self) -> int:
        return int(self.has_floor.sum())

    @property
    def n_navigable_cells(self) -> int:
        return int(self.navigable.sum())

    @property
    def floor_area_m2(self) -> float:
        return self.n_floor_cells * self.cell_area_m2

    @property
    def navigable_area_m2(self) -> float:
        return self.n_navigable_cells * self.cell_area_m2

    @property
    def n_components(self) -> int:
        return int(self.component.max()) + 1 if self.navigable.any() else 0

    def component_sizes(self) -> np.ndarray:
        """(n_components,) number of cells of each component."""
        return np.bincount(self.component[self.navigable], minlength=self.n_components)

    @property
    def largest_component_m2(self) -> float:
        sizes = self.component_sizes()
        return float(sizes.max()) * self.cell_area_m2 if len(sizes) else 0.0

    def stats(self) -> dict:
        """The grid's columns of :data:`anavi.schemas.NAVIGABILITY` (everything but ids and paths)."""
        return {
            "cell_size_m": self.cell_size_m,
            "origin_x": self.origin_xy[0],
            "origin_y": self.origin_xy[1],
            "n_rows": int(self.shape[0]),
            "n_cols": int(self.shape[1]),
            "n_floor_cells": self.n_floor_cells,
            "n_navigable_cells": self.n_navigable_cells,
            "navigable_area_m2": self.navigable_area_m2,
            "n_components": self.n_components,
            "largest_component_m2": self.largest_component_m2,
        }

    # ------------------------------------------------------------------ I/O
    def to_npz_bytes(self) -> bytes:
        """The grid as a compressed NPZ (deterministic bytes for equal grids)."""
        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            origin_xy=np.asarray(self.origin_xy, dtype=np.float64),
            cell_size_m=np.float64(self.cell_size_m),
            floor_z=self.floor_z,
            navigable=self.navigable,
            component=self.component,
            room_id=self.room_id,
        )
        return buf.getvalue()

    def save_npz(self, path: str | Path) -> Path:
        """Write the grid atomically as NPZ."""
        return atomic_write_bytes(path, self.to_npz_bytes())

    @classmethod
    def load_npz(cls, path: str | Path) -> NavGrid:
        """Read a grid written by :meth:`save_npz`.

        Raises
        ------
        NavigabilityError
            When the file is missing, is not an NPZ, or lacks one of the grid's arrays.
        """
        from anavi.io.npz import read_npz

        d = read_npz(path, _NPZ_KEYS, "navigability grid", NavigabilityError)
        return cls(
            origin_xy=tuple(d["origin_xy"].tolist()),
            cell_size_m=float(d["cell_size_m"]),
            floor_z=d["floor_z"],
            navigable=d["navigable"],
            component=d["component"],
            room_id=d["room_id"],
        )


# ---------------------------------------------------------------------------------- graph
def nav_graph(grid: NavGrid, max_step_m: float) -> tuple[sp.csr_matrix, np.ndarray]:
    """The 8-connected graph of navigable cells.

    Two navigable cells are joined when they are 8-neighbours and their floor heights differ by at
    most ``max_step_m``; edges weigh ``cell_size_m`` (side) or ``cell_size_m * sqrt(2)`` (diagonal).

    Returns
    -------
    graph : (N, N) symmetric ``scipy.sparse.csr_matrix`` of edge lengths, m, over the N navigable cells
    node_of : (R, C) int64, node index of each cell (row-major order of navigable cells), -1 elsewhere
    """
    nav = grid.navigable
    R, C = nav.shape
    node_of = np.full(nav.shape, -1, dtype=np.int64)
    node_of[nav] = np.arange(int(nav.sum()))
    z = np.where(nav, grid.floor_z, np.nan)
    src, dst, w = [], [], []
    for dr, dc in _FORWARD:
        r0, r1 = 0, R - dr
        c0, c1 = max(0, -dc), C - max(0, dc)
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        with np.errstate(invalid="ignore"):
            ok = nav[a] & nav[b] & (np.abs(z[a] - z[b]) <= max_step_m + 1e-9)
        ia, ib = node_of[a][ok], node_of[b][ok]
        length = grid.cell_size_m * (np.sqrt(2.0) if dr and dc else 1.0)
        src += [ia, ib]
        dst += [ib, ia]
        w += [np.full(2 * len(ia), length)]
    n = int(nav.sum())
    graph = sp.csr_matrix(
        (np.concatenate(w) if w else np.zeros(0), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)
    )
    return graph, node_of


def _components(grid_like: NavGrid, max_step_m: float) -> np.ndarray:
    graph, _ = nav_graph(grid_like, max_step_m)
    out = np.full(grid_like.shape, -1, dtype=np.int32)
    n = graph.shape[0]
    if n == 0:
        return out
    _, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels)
    first = np.full(len(sizes), n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n))
    order = np.lexsort((first, -sizes))  # largest first, ties by first cell in scan order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    out[grid_like.navigable] = rank[labels].astype(np.int32)
    return out


# ------------------------------------------------------------------------------- geometry
def ray_intersector(mesh: trimesh.Trimesh):
    """An Embree ray intersector for a trimesh (raises if embreex is missing)."""
    if not trimesh.ray.has_embree:
        raise ImportError("anavi needs embreex for ray casting (pip install embreex)")
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    return RayMeshIntersector(mesh, scale_to_box=False)


def _first_hits(rmi, origins: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First hit of each ray: (N,) triangle id (-1: miss) and (N,) distance (inf: miss)."""
    n = len(origins)
    tri = np.full(n, -1, dtype=np.int64)
    dist = np.full(n, np.inf)
    if n == 0:
        return tri, dist
    dirs = np.broadcast_to(np.asarray(direction, dtype=np.float64), origins.shape)
    t, r, loc = rmi.intersects_id(origins, dirs, multiple_hits=False, return_locations=True)
    tri[r] = t
    dist[r] = np.einsum("ij,ij->i", loc - origins[r], dirs[r])
    return tri, dist


def _rasterise_segments(seg: np.ndarray, origin: np.ndarray, cs: float, shape) -> tuple[np.ndarray, np.ndarray]:
    """Cells touched by 2D segments (S, 2, 2), sampled every cs/4; returns unique (rows, cols)."""
    if len(seg) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    a, b = seg[:, 0], seg[:, 1]
    n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / (cs / 4)).astype(np.int64), 1) + 1
    idx = np.repeat(np.arange(len(seg)), n)
    start = np.cumsum(n) - n
    t = (np.arange(int(n.sum())) - start[idx]) / (n[idx] - 1)
    pts = a[idx] + (b - a)[idx] * t[:, None]
    col = np.floor((pts[:, 0] - origin[0]) / cs + 0.5).astype(np.int64)
    row = np.floor((pts[:, 1] - origin[1]) / cs + 0.5).astype(np.int64)
    ok = (row >= 0) & (row < shape[0]) & (col >= 0) & (col < shape[1])
    flat = np.unique(row[ok] * shape[1] + col[ok])
    return flat // shape[1], flat % shape[1]


def _disk_free(mask: np.ndarray, radius_m: float, cs: float) -> np.ndarray:
    """Cells whose centre lies more than ``radius_m`` from every True cell centre of ``mask``."""
    if not mask.any():
        return np.ones(mask.shape, dtype=bool)
    return ndi.distance_transform_edt(~mask, sampling=cs) > radius_m + 1e-9


def _geometric_rooms(free: np.ndarray, has_floor: np.ndarray, cs: float) -> np.ndarray:
    room = np.full(free.shape, -1, dtype=np.int32)
    if not free.any():
        return room
    core = ndi.distance_transform_edt(np.pad(free, 1), sampling=cs)[1:-1, 1:-1] > ROOM_EROSION_M
    labels, n = ndi.label(core, structure=np.ones((3, 3), dtype=bool))
    if n == 0:
        return room
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    keep = sizes * cs * cs >= MIN_ROOM_CORE_M2
    keep[0] = False
    new_id = np.full(n + 1, -1, dtype=np.int32)
    new_id[keep] = np.arange(int(keep.sum()), dtype=np.int32)
    labels = new_id[labels]
    if not (labels >= 0).any():
        return room
    _, (ri, ci) = ndi.distance_transform_edt(labels < 0, return_indices=True)
    grown = labels[ri, ci]
    room[has_floor] = grown[has_floor]
    return room


def compute_navigability(
    mesh: SceneMesh, layout: SceneLayout | None, params: PosesParams, where: str = "scene"
) -> NavGrid:
    """Rasterise where a robot of ``params`` fits in ``mesh`` (see the module docstring).

    Parameters
    ----------
    mesh : the scene (m, Z up, normals into the air)
    layout : its floor plan; rooms give ``room_id`` (``None`` or no rooms: geometric segmentation)
    params : ``cell_size_m``, ``robot_radius_m``, ``robot_height_m``, ``floor_clearance_m``, ``max_step_m``
    where : the scene's name, for error messages

    Returns
    -------
    NavGrid over the floor's xy bounds plus one cell of margin.

    Raises
    ------
    NavigabilityError
        When the mesh has no floor faces, or no cell is navigable.
    """
    cs = float(params.cell_size_m)
    clear, height = float(params.floor_clearance_m), float(params.robot_height_m)
    if params.doors_passable:  # closed doors open for the robot: their panels are no obstacle
        is_door = mesh.category_id == category_id("door")
        if is_door.any() and not is_door.all():
            mesh = mesh.select(~is_door)
    normals = mesh.face_normals()
    is_floor = (mesh.category_id == category_id("floor")) & (normals[:, 2] > FLOOR_NORMAL_Z)
    if not is_floor.any():
        down = (mesh.category_id == category_id("floor")) & (normals[:, 2] < -FLOOR_NORMAL_Z)
        hint = "; its floor faces point down: are the normals flipped?" if down.any() else ""
        raise NavigabilityError(
            f"{where}: the mesh has no floor faces (category 'floor' with an upward normal, "
            f"nz > {FLOOR_NORMAL_Z}){hint}"
        )

    # ---- grid over the floor's xy bounds, one empty cell of margin, centres at (k + 0.5) * cs
    fxy = mesh.vertices[np.unique(mesh.faces[is_floor])][:, :2]
    k0 = np.floor(fxy.min(axis=0) / cs - 0.5).astype(np.int64) - 1
    k1 = np.ceil(fxy.max(axis=0) / cs - 0.5).astype(np.int64) + 1
    origin = (k0 + 0.5) * cs
    n_cols, n_rows = (k1 - k0 + 1).tolist()
    shape = (n_rows, n_cols)
    rows, cols = np.indices(shape)
    cx = origin[0] + cols.ravel() * cs
    cy = origin[1] + rows.ravel() * cs
    n_cells = cx.size

    tm_all = mesh.to_trimesh()
    rmi_all = ray_intersector(tm_all)
    face_nz = normals[:, 2]
    z_top = float(mesh.vertices[:, 2].max()) + 1.0

    # ---- 1. floor candidates (every floor hit under each cell centre), lowest uncovered one wins
    floor_tm = trimesh.Trimesh(mesh.vertices, mesh.faces[is_floor], process=False, validate=False)
    down = np.column_stack([cx, cy, np.full(n_cells, z_top)])
    _, ray_idx, loc = ray_intersector(floor_tm).intersects_id(
        down, np.tile([0.0, 0.0, -1.0], (n_cells, 1)), multiple_hits=True, max_hits=32, return_locations=True
    )
    # Embree's float32 hits differ in their last bits between ISAs: heights on a 1 mm grid (anavi/quantise.py)
    cand_z = quantise(loc[:, 2], FLOOR_RESOLUTION_M) if len(loc) else np.zeros(0)
    floor_z = np.full(n_cells, np.nan)
    if len(cand_z):
        order = np.lexsort((cand_z, ray_idx))
        ray_idx, cand_z = ray_idx[order], cand_z[order]
        up_org = np.column_stack([cx[ray_idx], cy[ray_idx], cand_z + 1e-3])
        tri, dist = _first_hits(rmi_all, up_org, np.array([0.0, 0.0, 1.0]))
        covered = (tri >= 0) & (face_nz[np.maximum(tri, 0)] > 1e-6) & (dist > clear)
        lowest = np.unique(ray_idx, return_index=True)
        floor_z[lowest[0]] = cand_z[lowest[1]]
        free = np.unique(ray_idx[~covered], return_index=True)
        floor_z[free[0]] = cand_z[~covered][free[1]]
        solid_on_floor = np.ones(n_cells, dtype=bool)
        solid_on_floor[free[0]] = False
    has_floor = np.isfinite(floor_z)
    fc = np.flatnonzero(has_floor)

    # cells whose every floor surface is covered by a solid (walls, a sofa resting on the floor)
    obstacle = has_floor & solid_on_floor if len(cand_z) else np.zeros(n_cells, dtype=bool)
    # ---- 2b. vertical ray from the bottom of the band: anything below its top is an obstacle
    band_org = np.column_stack([cx[fc], cy[fc], floor_z[fc] + clear])
    _, dist = _first_hits(rmi_all, band_org, np.array([0.0, 0.0, 1.0]))
    obstacle[fc[dist < height - clear]] = True

    # ---- 2c. inside a solid: horizontal rays from the band's middle mostly see back faces
    todo = fc[~obstacle[fc]]
    mid = np.column_stack([cx[todo], cy[todo], floor_z[todo] + 0.5 * (clear + height)])
    n_back = np.zeros(len(todo), dtype=np.int64)
    n_front = np.zeros(len(todo), dtype=np.int64)
    for d in ((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0)):
        d = np.array(d)
        tri, _ = _first_hits(rmi_all, mid, d)
        hit = tri >= 0
        facing = normals[np.maximum(tri, 0)] @ d
        n_back += hit & (facing > 1e-6)
        n_front += hit & (facing < -1e-6)
    obstacle[todo[(n_back >= 2) & (n_back > n_front)]] = True

    # ---- 2a. horizontal cross-sections through the band, rasterised densely
    # floor-category faces are left out: a floor's risers are judged by the floor-step rule of step 3
    is_floor_cat = mesh.category_id == category_id("floor")
    sect = ~is_floor_cat & (np.abs(face_nz) < 0.99) & (mesh.face_areas() > 1e-12)
    floor_grid = floor_z.reshape(shape)
    if sect.any():
        sect_tm = trimesh.Trimesh(mesh.vertices, mesh.faces[sect], process=False, validate=False)
        sect_n = normals[sect]
        levels = np.unique(np.round(floor_z[fc] / 0.05) * 0.05)
        n_planes = max(3, int(np.ceil((height - clear) / 0.15)) + 1)
        offsets = np.linspace(clear + 0.01, height - 0.01, n_planes)
        heights = np.unique(np.round((levels[:, None] + offsets[None, :]).ravel() / 0.02) * 0.02)
        zmin, zmax = mesh.vertices[:, 2].min(), mesh.vertices[:, 2].max()
        for h in heights[(heights > zmin) & (heights < zmax)]:
            lines, fidx = trimesh.intersections.mesh_plane(
                sect_tm, plane_normal=[0, 0, 1], plane_origin=[0, 0, h], return_faces=True
            )
            if len(lines) == 0:
                continue
            nudge = -sect_n[fidx, :2]
            nn = np.linalg.norm(nudge, axis=1, keepdims=True)
            nudge = np.divide(nudge, nn, out=np.zeros_like(nudge), where=nn > 0) * 1e-3
            seg = lines[:, :, :2] + nudge[:, None, :]
            r, c = _rasterise_segments(seg, origin, cs, shape)
            fz = floor_grid[r, c]
            in_band = ~np.isfinite(fz) | ((h >= fz + clear - 1e-6) & (h <= fz + height + 1e-6))
            obstacle[r[in_band] * n_cols + c[in_band]] = True

    # ---- 3. inflate obstacles, no-floor cells and floor steps by the robot radius
    obstacle = obstacle.reshape(shape)
    has_floor = has_floor.reshape(shape)
    step = np.zeros(shape, dtype=bool)
    zpad = np.pad(floor_grid, 1, constant_values=np.nan)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            nb = zpad[1 + dr : 1 + dr + n_rows, 1 + dc : 1 + dc + n_cols]
            with np.errstate(invalid="ignore"):
                step |= has_floor & np.isfinite(nb) & (np.abs(nb - floor_grid) > params.max_step_m)
    blocked_src = obstacle | ~has_floor | step
    navigable = has_floor & _disk_free(blocked_src, float(params.robot_radius_m), cs)
    if not navigable.any():
        raise NavigabilityError(
            f"{where}: no navigable cell ({has_floor.sum() * cs * cs:.1f} m2 of floor, all of it within "
            f"robot_radius_m={params.robot_radius_m} of an obstacle or edge)"
        )

    # ---- 5. rooms
    if layout is not None and layout.rooms:
        room = layout.room_at(cx, cy).reshape(shape).astype(np.int32)
    else:
        room = _geometric_rooms(has_floor & ~obstacle & ~step, has_floor, cs)

    # ---- 4. components
    tmp = NavGrid(tuple(origin.tolist()), cs, floor_grid, navigable, np.zeros(shape, np.int32), room)
    component = _components(tmp, float(params.max_step_m))
    return NavGrid(tuple(origin.tolist()), cs, floor_grid, navigable, component, room)
