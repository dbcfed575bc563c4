"""Procedural indoor scenes: homes and offices built from closed boxes, with per-face semantics.

One call of :func:`generate_scene` turns ``(params, kind, scene_id, seed)`` into a :class:`SceneMesh`
and its :class:`SceneLayout`; the same inputs give byte-identical PLY bytes and identical layout JSON
(all randomness comes from one ``numpy.random.default_rng(seed)``; no sets or dict orders are iterated
where they could change the result).

How a scene is made
-------------------
1. *Programme.*  The gross footprint area ``A`` (m^2, measured on the wall centre lines) is drawn
   from ``params.home_area_m2`` / ``office_area_m2``; the number of spaces grows with ``A`` (about one
   per 15 m^2 in homes, one per 55 m^2 in offices, clipped to ``params.n_spaces``) and picks room kinds
   in a fixed order of need (homes: living room, bathroom, bedroom, kitchen, bedroom, dining room, ...;
   offices: open office, bathroom, meeting room, kitchen, private offices, ...), each with a target area.
2. *Plan.*  Up to four spaces are packed by a binary space partition (a "treemap" with area-proportional
   cuts clamped to the minimum room widths).  Larger plans use a *corridor spine*: an optional end zone
   (living room, or an open office) spans the full depth at one end -- deeper than the wing for an L or
   T shaped footprint -- and a wing with a corridor along its length and one or two bands of rooms on
   its sides.  Cuts snap to a 5 cm grid.  A plan is accepted only if every room meets its kind's
   minimum width (2.6 m on the centre lines; 1.9 m bathrooms and halls, 1.6 m storage), area range
   (bathrooms 3.8-9 m^2, ...) and aspect ratio, the rooms that can hold a door form one connected
   graph, the public rooms (living, dining, kitchen, hall, corridor, open office, meeting room) are
   connected among themselves and every private room (bedroom, bathroom, storage, office) touches one
   of them; otherwise another plan is drawn (25 tries per room count, then one room fewer or more
   within ``n_spaces``; the least bad plan is kept if none passes, which the tests never see).
3. *Walls.*  One thickness per scene (``params.wall_thickness_m``) for all walls, centred on the
   partition lines, full height up to the ceiling; horizontal (x-running) walls own the junctions so
   that wall boxes tile the wall region without air-facing duplicate faces.  Floor and ceiling slabs
   per room (0.2 m, up to the wall centre lines) so that each room has its own floor and ceiling.
   The footprint's outer wall faces start at (0, 0); the floor's top surface is z = 0.
4. *Doors.*  A minimum spanning tree over the room adjacency graph with random weights biased towards
   corridors, halls and living rooms (bathrooms and bedrooms open onto circulation) makes every room
   reachable; a few extra doors between public rooms make loops.  About ``closed_door_fraction`` of the
   doors get a 4 cm wooden panel: first doors whose closing keeps the open-door graph connected, then
   the doors of leaf rooms (bathroom, bedroom, storage, office) that are then simply unreachable.
   Room 0 is the circulation hub (corridor, else living room or open office) and is never cut off.
5. *Windows* on exterior wall segments with probability ``window_probability`` (sill 0.9 m, top
   2.1 m; bathrooms 1.3 m sill; offices get rows of windows) with a 12 mm glass pane; when that leaves
   a habitable room (not bathroom, storage, corridor, hall) with an outside wall unlit, it gets one
   window on its longest outside wall (unless ``window_probability`` is 0).  Curtains beside
   living-room and bedroom windows in some scenes.
6. *Materials* are drawn per scene (one wall material per scene with some per-room accents, floors per
   room kind, office ceilings mostly acoustic tiles) from ``candidates(category)``.
7. *Furniture* by room kind, built from boxes (tables with legs, chairs with seat/back/legs, sofas
   with back and arms, ...), mostly against walls and never inside a 1 m deep clear zone in front of
   either side of a door.  Finally a 0.1 m occupancy grid (walls, door panels and everything below
   1.0 m, dilated by a 0.25 m robot radius, 4-connected) must keep every open door of the rooms reachable
   from room 0 in one component, with at least half of each such room's free cells in it.  Pieces
   are placed in order of importance (bed before nightstands, table before its chairs); when the
   check fails they are re-added one by one and those that break it are dropped, with the pieces
   that belong to them (a table's chairs).  The grid constants are the ``poses`` defaults (0.1 m
   cells, 0.25 m radius, 1.0 m robot height); the generator does not see ``PosesParams``.

Everything is metres, Z up.  The steps live in :mod:`.programme` (1), :mod:`.floor_plan` (2),
:mod:`.structure` (3-6), :mod:`.furniture` and :mod:`.reachability` (7); this module puts them together.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from anavi.config import ScenesParams
from anavi.scenes.geometry import BoxSet, Rect
from anavi.scenes.layout import FurnitureItem, Opening, Room, SceneLayout
from anavi.scenes.procedural.floor_plan import _make_floor_plan
from anavi.scenes.procedural.furniture import _furnish
from anavi.scenes.procedural.programme import (
    DOOR_CLEAR_M,
    GRID_CELL_M,
    OBSTACLE_TOP_M,
    ROBOT_RADIUS_M,
    SceneGenerationError,
)
from anavi.scenes.procedural.reachability import _keep_reachable
from anavi.scenes.procedural.structure import (
    _build_structure,
    _choose_doors,
    _choose_room_materials,
    _choose_windows,
    _Door,
    _Frame3,
    _junctions,
    _Materials,
    _wall_segments,
    _Window,
)
from anavi.semantics.mesh import SceneMesh

__all__ = ["DOOR_CLEAR_M", "GENERATOR_VERSION", "GRID_CELL_M", "OBSTACLE_TOP_M", "ROBOT_RADIUS_M",
           "SceneGenerationError", "generate_scene"]


GENERATOR_VERSION: str = "1"
"""Bump whenever the output for a given (params, kind, seed) changes."""


# ======================================================================================= entry point
def generate_scene(params: ScenesParams, kind: Literal["home", "office"], scene_id: str,
                   seed: int) -> tuple[SceneMesh, SceneLayout]:
    """Generate one procedural home or office.

    Parameters
    ----------
    params : the ``scenes`` params block (areas in m^2, heights and widths in m, see ScenesParams)
    kind : ``"home"`` or ``"office"``
    scene_id : name recorded in the layout
    seed : seed of the one ``numpy.random.default_rng`` that drives every random choice

    Returns
    -------
    mesh : SceneMesh
        Closed boxes with outward normals (so every normal faces the air), per-face Matterport3D
        category and material; metres, Z up, footprint from (0, 0), floor top at z = 0.
    layout : SceneLayout
        Rooms (interior rectangles, room 0 is the circulation hub), doors (closed flag, the two rooms),
        windows (room, -1), furniture bounding boxes and the wall thickness.

    Raises
    ------
    SceneGenerationError
        When ``kind`` is not home/office or ``seed`` is negative.
    """
    if kind not in ("home", "office"):
        raise SceneGenerationError(f"generate_scene: kind must be 'home' or 'office', got {kind!r}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SceneGenerationError(f"generate_scene: seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    area = float(rng.uniform(*(params.home_area_m2 if kind == "home" else params.office_area_m2)))
    height = round(float(rng.uniform(*params.ceiling_height_m)), 2)
    t_lo, t_hi = params.wall_thickness_m
    t_mm = int(np.clip(round(float(rng.uniform(t_lo, t_hi)) * 1000), math.ceil(t_lo * 1000), math.floor(t_hi * 1000)))
    door_h = float(params.door_height_m)

    floor_plan = _make_floor_plan(params, kind, area, t_mm, rng)
    walls = _wall_segments(floor_plan)
    _junctions(walls, t_mm)
    doors = _choose_doors(floor_plan, walls, params, t_mm, rng)
    windows = _choose_windows(floor_plan, walls, kind, params, t_mm, height, rng)
    mats = _Materials(rng)
    rmats, exterior = _choose_room_materials(kind, floor_plan, mats)

    boxes = BoxSet()
    static: list[tuple[tuple, tuple]] = []
    _build_structure(boxes, floor_plan, walls, rmats, exterior, t_mm, height, door_h, static)

    m = _Frame3(t_mm)
    half = t_mm / 2000.0
    centre_rects = [Rect(m(r.x0), m(r.y0), m(r.x1), m(r.y1)) for r in floor_plan]
    interiors = [r.grown(-half) for r in centre_rects]
    placed = _furnish(floor_plan, walls, doors, windows, interiors, mats, height, t_mm, kind, params, rng)
    kept = _keep_reachable(floor_plan, doors, centre_rects, interiors, static, placed, m)
    for p in kept:
        for lo, hi, cat, mat in p.parts:
            boxes.add(lo, hi, cat, mat)
    mesh = boxes.to_mesh()

    layout = SceneLayout(
        scene_id=scene_id,
        kind=kind,
        rooms=[Room(i, r.kind, _round4(ir.x0), _round4(ir.y0), _round4(ir.x1), _round4(ir.y1), 0.0, height, rm.floor, rm.wall, rm.ceiling)
               for i, (r, ir, rm) in enumerate(zip(floor_plan, interiors, rmats))],
        openings=[_opening(d, m, 0.0, door_h, d.closed, (d.wall.lo, d.wall.hi)) for d in doors]
        + [_opening(w, m, w.z0, w.z1, False, (max(w.wall.lo, w.wall.hi), -1)) for w in windows],
        furniture=[FurnitureItem(p.item.category, p.item.material,
                                 tuple(_round4(v) for v in (p.rect.x0, p.rect.y0, p.zmin)),  # type: ignore[arg-type]
                                 tuple(_round4(v) for v in (p.rect.x1, p.rect.y1, p.zmax)),  # type: ignore[arg-type]
                                 p.room_id) for p in kept],
        wall_thickness_m=t_mm / 1000.0,
    )
    return mesh, layout


def _round4(v: float) -> float:
    return round(float(v), 4)


def _opening(o: _Door | _Window, m: _Frame3, z0: float, z1: float, closed: bool,
             rooms: tuple[int, int]) -> Opening:
    w = o.wall
    if w.orient == "h":
        x0, y0, x1, y1 = m(o.u0), m(w.c), m(o.u1), m(w.c)
    else:
        x0, y0, x1, y1 = m(w.c), m(o.u0), m(w.c), m(o.u1)
    return Opening("door" if isinstance(o, _Door) else "window", _round4(x0), _round4(y0), _round4(x1), _round4(y1), _round4(z0), _round4(z1),
                   bool(closed), (int(rooms[0]), int(rooms[1])))
