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

Everything is metres, Z up.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Literal

import networkx as nx
import numpy as np
from scipy import ndimage

from anavi.config import ScenesParams
from anavi.scenes.geometry import BoxSet, Frame, LocalBox, Rect
from anavi.scenes.layout import FurnitureItem, Opening, Room, SceneLayout
from anavi.semantics.materials import candidates
from anavi.semantics.mesh import SceneMesh

GENERATOR_VERSION: str = "1"
"""Bump whenever the output for a given (params, kind, seed) changes."""

GRID_CELL_M: float = 0.1
"""Cell size of the navigation check, m."""
ROBOT_RADIUS_M: float = 0.25
"""Robot radius used to dilate obstacles in the navigation check, m."""
OBSTACLE_TOP_M: float = 1.0
"""Geometry whose bottom lies below this height (m) blocks the robot."""
DOOR_CLEAR_M: float = 1.0
"""Depth of the furniture-free zone in front of each side of a door, m."""

SLAB_M = 0.2  # floor / ceiling slab thickness, m
_GRID_MM = 50  # plan cuts snap to this grid, mm
_DOOR_MARGIN_MM = 100  # door edge to the face of the perpendicular wall, mm


class SceneGenerationError(ValueError):
    """Bad arguments to the procedural generator (the message names the argument)."""


# ======================================================================================= programme
_HOME_SEQ = ("living_room", "bathroom", "bedroom", "kitchen", "bedroom", "dining_room", "bathroom",
             "bedroom", "storage", "bedroom", "hall", "bathroom")
_OFFICE_SEQ = ("open_office", "bathroom", "meeting_room", "kitchen", "office", "office", "open_office",
               "storage", "meeting_room", "office", "bathroom", "hall")
_BASE_AREA = {
    "home": {"living_room": (18.0, 26.0), "bathroom": (4.5, 6.5), "bedroom": (10.0, 15.0),
             "kitchen": (7.0, 11.0), "dining_room": (9.0, 14.0), "storage": (3.0, 5.0), "hall": (5.0, 8.0)},
    "office": {"open_office": (60.0, 120.0), "bathroom": (5.5, 7.5), "meeting_room": (16.0, 28.0),
               "kitchen": (12.0, 20.0), "office": (10.0, 15.0), "storage": (5.0, 9.0), "hall": (12.0, 20.0)},
}
# how strongly each flexible kind absorbs extra area
_FLEX = {"home": {"living_room": 1.4, "bedroom": 1.0, "dining_room": 0.8, "kitchen": 0.6},
         "office": {"open_office": 1.0}}
_MIN_SIDE_MM = {"bathroom": 1900, "storage": 1600, "hall": 1900, "corridor": 1200}
_DEFAULT_MIN_SIDE_MM = 2600
_AREA_RANGE = {  # centre-line area, m^2
    "bathroom": (3.8, 9.0), "storage": (2.5, 14.0), "bedroom": (7.0, 30.0), "living_room": (12.0, 70.0),
    "kitchen": (5.0, 40.0), "dining_room": (7.0, 35.0), "hall": (3.5, 40.0), "office": (7.0, 30.0),
    "meeting_room": (10.0, 60.0), "open_office": (25.0, 450.0), "corridor": (0.0, 1e9),
}
_MAX_ASPECT = {"open_office": 4.0, "hall": 4.0, "storage": 3.5, "bathroom": 2.6, "corridor": 1e9}
_PUBLIC = ("living_room", "dining_room", "kitchen", "hall", "corridor", "open_office", "meeting_room")
_PRIVATE_LEAF = ("bathroom", "bedroom", "storage", "office")


def _min_side(kind: str) -> int:
    return _MIN_SIDE_MM.get(kind, _DEFAULT_MIN_SIDE_MM)


def _snap(x_m: float) -> int:
    """Metres to millimetres on the plan grid."""
    return round(x_m * 1000.0 / _GRID_MM) * _GRID_MM


@dataclass
class _PRoom:
    """A room on the plan: centre-line rectangle in integer millimetres."""

    kind: str
    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def area_m2(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0) / 1e6


def _n_spaces(params: ScenesParams, kind: str, area: float, rng: np.random.Generator) -> int:
    lo, hi = params.n_spaces
    if kind == "home":
        est, cap = 2.0 + (area - 30.0) / 15.5, int(area // 7.0)
    else:
        est, cap = 4.0 + (area - 150.0) / 56.0, int(area // 12.0)
    n = round(est + rng.normal(0.0, 0.6))
    return int(np.clip(n, lo, max(lo, min(hi, cap))))


def _programme(kind: str, n_rooms: int, area_avail: float, rng: np.random.Generator) -> list[tuple[str, float]]:
    """Room kinds and target areas (m^2) of ``n_rooms`` rooms (corridor excluded)."""
    seq = _HOME_SEQ if kind == "home" else _OFFICE_SEQ
    kinds = [seq[i % len(seq)] for i in range(n_rooms)]
    base = [float(rng.uniform(*_BASE_AREA[kind][k])) for k in kinds]
    flex = _FLEX[kind]
    fixed = sum(a for k, a in zip(kinds, base) if k not in flex)
    flex_base = sum(a for k, a in zip(kinds, base) if k in flex)
    if flex_base <= 0:
        return list(zip(kinds, base))
    s = max(0.5, (area_avail - fixed) / flex_base)
    grown = [a * (1.0 + (s - 1.0) * flex[k]) if k in flex else a for k, a in zip(kinds, base)]
    g_flex = sum(a for k, a in zip(kinds, grown) if k in flex)
    norm = max(0.5 * flex_base, area_avail - fixed) / g_flex
    return [(k, a * norm if k in flex else a) for k, a in zip(kinds, grown)]


def _cuts(lo: int, hi: int, weights: list[float], mins: list[int] | None = None) -> list[int]:
    """Snapped cut positions splitting ``lo..hi`` (mm) in proportion to ``weights``, giving each part at
    least its entry of ``mins`` (mm) where the total allows."""
    n = len(weights)
    total_len = float(hi - lo)
    mins_f = [float(m) for m in (mins or [0] * n)]
    widths = [0.0] * n
    fixed = [False] * n
    for _ in range(n):
        free_len = total_len - sum(w for w, f in zip(widths, fixed) if f)
        free_w = sum(w for w, f in zip(weights, fixed) if not f)
        for i in range(n):
            if not fixed[i]:
                widths[i] = free_len * weights[i] / free_w if free_w > 0 else 0.0
        short = [i for i in range(n) if not fixed[i] and widths[i] < mins_f[i]]
        if not short or sum(mins_f) > total_len:
            break
        for i in short:
            widths[i], fixed[i] = mins_f[i], True
    out, acc = [lo], 0.0
    for w in widths[:-1]:
        acc += w
        cut = lo + math.ceil(acc / _GRID_MM - 1e-9) * _GRID_MM
        out.append(min(max(cut, out[-1]), hi))
    out.append(hi)
    return out


def _treemap(rect: tuple[int, int, int, int], items: list[tuple[str, float]], rng: np.random.Generator,
             out: list[_PRoom]) -> bool:
    """Binary space partition of ``rect`` (mm) into ``items`` (kind, target area), area-proportional cuts
    clamped to minimum widths; appends to ``out``; False when no cut is feasible."""
    x0, y0, x1, y1 = rect
    if len(items) == 1:
        out.append(_PRoom(items[0][0], x0, y0, x1, y1))
        return True
    total = sum(a for _, a in items)
    options = []
    for axis in (0, 1):
        length = (x1 - x0) if axis == 0 else (y1 - y0)
        other = (y1 - y0) if axis == 0 else (x1 - x0)
        for k in range(1, len(items)):
            wa = sum(a for _, a in items[:k])
            need_a = max(_min_side(kd) for kd, _ in items[:k])
            need_b = max(_min_side(kd) for kd, _ in items[k:])
            want = _snap(length / 1000.0 * wa / total)
            lo = -(-need_a // _GRID_MM) * _GRID_MM
            hi = ((length - need_b) // _GRID_MM) * _GRID_MM
            if lo > hi:
                continue
            pos = int(min(max(want, lo), hi))
            bad = 0.0
            for part_len, m in ((pos, k), (length - pos, len(items) - k)):
                r = max(part_len / other, other / part_len)
                bad += r if m == 1 else 0.5 * abs(math.log(r / m)) + 1.0
            bad += 4.0 * abs(pos - want) / length + float(rng.uniform(0.0, 0.3))
            options.append((bad, axis, k, pos))
    if not options:
        return False
    _, axis, k, pos = min(options)
    if axis == 0:
        parts = ((x0, y0, x0 + pos, y1), (x0 + pos, y0, x1, y1))
    else:
        parts = ((x0, y0, x1, y0 + pos), (x0, y0 + pos, x1, y1))
    return _treemap(parts[0], items[:k], rng, out) and _treemap(parts[1], items[k:], rng, out)


def _treemap_plan(area: float, kind: str, programme: list[tuple[str, float]],
                  rng: np.random.Generator) -> list[_PRoom] | None:
    aspect = float(rng.uniform(1.0, 1.8))
    depth = math.sqrt(area / aspect)
    width_mm, depth_mm = _snap(area / depth), _snap(depth)
    hub = int(np.argmax([a for _, a in programme]))
    rest = [programme[i] for i in rng.permutation(len(programme)) if i != hub]
    items = [programme[hub]] + rest
    rooms: list[_PRoom] = []
    if not _treemap((0, 0, width_mm, depth_mm), items, rng, rooms):
        return None
    hub = next((i for i, r in enumerate(rooms) if r.kind in ("living_room", "open_office")), 0)
    return [rooms[hub]] + rooms[:hub] + rooms[hub + 1:]


def _spine_plan(area: float, kind: str, programme: list[tuple[str, float]], t_mm: int,
                rng: np.random.Generator) -> list[_PRoom] | None:
    """A corridor wing with one or two bands of rooms, plus end zones that span the full depth.

    Band depths come from the rooms they hold (cellular rooms 2.8-4.5 m, open offices up to 16 m), the
    wing length from the band areas, the end-zone widths from their areas; finally the x extents are
    scaled so that the footprint has the target ``area``.
    """
    home = kind == "home"
    corr_int = float(rng.uniform(1.2, 1.5) if home else rng.uniform(1.6, 2.0))  # interior width, m
    corr_mm = math.ceil((corr_int * 1000 + t_mm) / _GRID_MM) * _GRID_MM
    e0: list[tuple[str, float]] = []
    e1: list[tuple[str, float]] = []
    south: list[tuple[str, float]] = []
    north: list[tuple[str, float]] = []
    deep = False  # the north band holds open offices
    if home:
        living_end = rng.random() < 0.8
        for kd, a in programme:
            starts_end = living_end and kd == "living_room" and not e0
            joins_end = bool(e0) and kd in ("kitchen", "dining_room") and rng.random() < 0.4 and len(e0) < 3
            if starts_end or joins_end:
                e0.append((kd, a))
            elif kd in ("bathroom", "storage", "kitchen", "hall"):
                south.append((kd, a))
            else:
                north.append((kd, a))
    else:
        opens = [it for it in programme if it[0] == "open_office"]
        others = [it for it in programme if it[0] != "open_office"]
        if opens and rng.random() < 0.35:
            e0.append(opens.pop(0))
            if opens and rng.random() < 0.3:
                e1.append(opens.pop(0))
        north = opens
        deep = bool(north)
        for kd, a in others:
            if deep and kd == "kitchen" and rng.random() < 0.3:
                north.append((kd, a))
            else:
                south.append((kd, a))
    members = south + north
    if not south or not members:
        return None
    # two bands when there are enough rooms: homes from 3, offices from 4 (always with open offices)
    two = len(members) >= 3 and (home or deep or len(members) >= 4)
    if two and not deep:  # balance two cellular bands by moving rooms between them
        south, north = list(south), list(north)
        target = 0.5
        for _ in range(len(members)):
            tot = sum(a for _, a in south + north)
            share = sum(a for _, a in north) / tot if tot else 0.5
            src, dst = (north, south) if share > target else (south, north)
            if len(src) <= 1:
                break
            gap = abs(share - target) * tot
            j = int(np.argmin([abs(a - gap) for _, a in src]))
            if src[j][1] > 2 * gap:
                break
            dst.append(src.pop(j))
        if not south or not north:
            two = False
    if not two:
        south, north = south + north, []
    cell_lo, cell_hi = (2.8, 4.2) if home else (3.4, 4.5)
    d_s = float(rng.uniform(cell_lo, cell_hi))
    sum_s, sum_n = sum(a for _, a in south), sum(a for _, a in north)
    if north:
        if deep:
            length = sum_s / d_s
            d_n = float(np.clip(sum_n / length, 4.0, 16.0))
        else:
            d_n = float(rng.uniform(cell_lo, cell_hi + 0.5))
            length = (sum_s + sum_n) / (d_s + d_n)
            d_s = float(np.clip(sum_s / length, 2.6, 4.6))
            d_n = float(np.clip(sum_n / length, 2.6, 5.0 if home else 6.0))
        length = max(sum_s / d_s, sum_n / d_n)
    else:
        d_n = 0.0
        length = sum_s / d_s
    corr = corr_mm / 1000.0
    depth = d_s + corr + d_n
    depth0 = depth
    if e0 and rng.random() < (0.3 if home else 0.15):
        depth0 = depth * float(rng.uniform(1.2, 1.5))
    a0 = sum(a for _, a in e0) / depth0
    a1 = sum(a for _, a in e1) / depth
    scale = area / (a0 * depth0 + a1 * depth + length * depth)
    a0, a1, length = a0 * scale, a1 * scale, length * scale
    xa = _snap(a0) if e0 else 0
    xb = xa + _snap(length)
    xc = xb + (_snap(a1) if e1 else 0)
    ds_mm, dn_mm = _snap(d_s), (_snap(d_n) if north else 0)
    d_mm = ds_mm + corr_mm + dn_mm
    d0_mm = _snap(depth0) if depth0 > depth else d_mm
    off = _snap((depth0 - depth) * float(rng.choice([0.0, 0.5, 1.0]))) if d0_mm > d_mm else 0
    off = min(off, d0_mm - d_mm)
    rooms: list[_PRoom] = []
    if north:
        ys, yc = off + ds_mm, off + ds_mm + corr_mm
        bands = [(south, off, ys), (north, yc, off + d_mm)]
        rooms.append(_PRoom("corridor", xa, ys, xb, yc))
    else:
        bands = [(south, off + corr_mm, off + d_mm)]
        rooms.append(_PRoom("corridor", xa, off, xb, off + corr_mm))
    for zone, x_lo, x_hi, y_lo, y_hi in ((e0, 0, xa, 0, d0_mm), (e1, xb, xc, off, off + d_mm)):
        if zone:
            order = [zone[i] for i in rng.permutation(len(zone))]
            cuts = _cuts(y_lo, y_hi, [a for _, a in order], [_min_side(k) for k, _ in order])
            for (kd, _), ya, yb in zip(order, cuts[:-1], cuts[1:]):
                rooms.append(_PRoom(kd, x_lo, ya, x_hi, yb))
    for band, ya, yb in bands:
        order = [band[i] for i in rng.permutation(len(band))]
        if home:  # kitchen and dining next to the living room end
            order.sort(key=lambda it: 0 if it[0] in ("kitchen", "dining_room") else 1)
        xs = _cuts(xa, xb, [a for _, a in order], [_min_side(k) for k, _ in order])
        for (kd, _), xl, xr in zip(order, xs[:-1], xs[1:]):
            rooms.append(_PRoom(kd, xl, ya, xr, yb))
    return rooms


def _plan_problems(rooms: list[_PRoom], t_mm: int, door_mm: int) -> list[str]:
    """Why a plan is not acceptable (empty list: fine)."""
    problems = []
    for r in rooms:
        w, h = r.x1 - r.x0, r.y1 - r.y0
        if min(w, h) <= 0:
            problems.append(f"{r.kind}: empty")
            continue
        if min(w, h) < _min_side(r.kind):
            problems.append(f"{r.kind}: {min(w, h)} mm wide")
        lo, hi = _AREA_RANGE[r.kind]
        if not lo <= r.area_m2 <= hi:
            problems.append(f"{r.kind}: {r.area_m2:.1f} m2")
        if max(w, h) / min(w, h) > _MAX_ASPECT.get(r.kind, 3.0):
            problems.append(f"{r.kind}: aspect {max(w, h) / min(w, h):.1f}")
    if problems:
        return problems
    walls = _wall_segments(rooms)
    graph = nx.Graph()
    graph.add_nodes_from(range(len(rooms)))
    for wseg in walls:
        if wseg.lo >= 0 and wseg.hi >= 0 and wseg.b - wseg.a - t_mm - 2 * _DOOR_MARGIN_MM >= door_mm:
            graph.add_edge(wseg.lo, wseg.hi)
    if not nx.is_connected(graph):
        problems.append("rooms not connected by door-wide walls")
        return problems
    public = [i for i, r in enumerate(rooms) if r.kind in _PUBLIC]
    if public and not nx.is_connected(graph.subgraph(public)):
        problems.append("public rooms: not connected without passing private rooms")
    for i, r in enumerate(rooms):
        if public and r.kind not in _PUBLIC and not any(rooms[j].kind in _PUBLIC for j in graph[i]):
            problems.append(f"{r.kind}: reachable only through private rooms")
    return problems


def _transform(rooms: list[_PRoom], rng: np.random.Generator) -> list[_PRoom]:
    """Random mirror / transpose of the plan (keeps the footprint in the positive quadrant)."""
    mx, my, tr = (bool(rng.random() < 0.5) for _ in range(3))
    wmax = max(r.x1 for r in rooms)
    hmax = max(r.y1 for r in rooms)
    out = []
    for r in rooms:
        x0, x1 = (wmax - r.x1, wmax - r.x0) if mx else (r.x0, r.x1)
        y0, y1 = (hmax - r.y1, hmax - r.y0) if my else (r.y0, r.y1)
        if tr:
            x0, y0, x1, y1 = y0, x0, y1, x1
        out.append(_PRoom(r.kind, x0, y0, x1, y1))
    return out


def _make_plan(params: ScenesParams, kind: str, area: float, t_mm: int,
               rng: np.random.Generator) -> list[_PRoom]:
    n = _n_spaces(params, kind, area, rng)
    lo, hi = params.n_spaces
    door_mm = round(params.door_width_m[1] * 1000)
    order = [n] + [m for d in (1, 2, 3) for m in (n - d, n + d) if lo <= m <= hi]
    best: tuple[int, list[_PRoom]] | None = None
    for m in order:
        for _ in range(25):
            spine = m >= 5 and (kind == "office" or rng.random() < 0.9)
            if spine:
                corr_est = (1.35 if kind == "home" else 1.8) * 0.7 * math.sqrt(area * 1.6)
                prog = _programme(kind, m - 1, area - corr_est, rng)
                rooms = _spine_plan(area, kind, prog, t_mm, rng)
            else:
                rooms = _treemap_plan(area, kind, _programme(kind, m, area, rng), rng)
            if rooms is None:
                continue
            problems = _plan_problems(rooms, t_mm, door_mm)
            if not problems:
                return _transform(rooms, rng)
            if best is None or len(problems) < best[0]:
                best = (len(problems), rooms)
    if best is None:
        raise SceneGenerationError(f"procedural {kind}: no floor plan for {area:.0f} m2 with n_spaces {lo}-{hi}")
    return _transform(best[1], rng)


# =================================================================================== walls & openings
@dataclass
class _Wall:
    """A wall segment on a partition line: ``orient`` h (y = c, runs along x) or v (x = c, along y);
    ``a..b`` its extent along the line (mm); ``lo``/``hi`` the rooms on its low/high side (-1: outside)."""

    orient: str
    c: int
    a: int
    b: int
    lo: int
    hi: int
    ext_a: float = 0.0  # box extent beyond a (negative: trimmed), mm
    ext_b: float = 0.0
    openings: list = field(default_factory=list)


def _wall_segments(rooms: list[_PRoom]) -> list[_Wall]:
    segs: list[_Wall] = []
    for orient in ("h", "v"):
        lines: dict[int, list[tuple[int, int, int, int]]] = {}
        for rid, r in enumerate(rooms):
            if orient == "h":
                lines.setdefault(r.y0, []).append((r.x0, r.x1, +1, rid))
                lines.setdefault(r.y1, []).append((r.x0, r.x1, -1, rid))
            else:
                lines.setdefault(r.x0, []).append((r.y0, r.y1, +1, rid))
                lines.setdefault(r.x1, []).append((r.y0, r.y1, -1, rid))
        for c in sorted(lines):
            ivs = lines[c]
            pts = sorted({p for a, b, _, _ in ivs for p in (a, b)})
            cur: _Wall | None = None
            for p, q in itertools.pairwise(pts):
                lo = hi = -1
                for a, b, side, rid in ivs:
                    if a <= p and q <= b:
                        if side > 0:
                            hi = rid
                        else:
                            lo = rid
                if lo < 0 and hi < 0:
                    cur = None
                    continue
                if cur is not None and cur.lo == lo and cur.hi == hi and cur.b == p:
                    cur.b = q
                else:
                    cur = _Wall(orient, c, p, q, lo, hi)
                    segs.append(cur)
    return segs


def _junctions(walls: list[_Wall], t_mm: int) -> None:
    """Extend h walls over the junction squares and trim v walls at them (sets ext_a/ext_b, mm)."""
    half = t_mm / 2.0
    h_by_line: dict[int, list[_Wall]] = {}
    for w in walls:
        if w.orient == "h":
            h_by_line.setdefault(w.c, []).append(w)
    for w in walls:
        if w.orient == "h":
            same = h_by_line[w.c]
            w.ext_a = 0.0 if any(o.b == w.a for o in same) else half
            w.ext_b = 0.0 if any(o.a == w.b for o in same) else half
        else:
            w.ext_a = -half if any(o.a <= w.c <= o.b for o in h_by_line.get(w.a, [])) else 0.0
            w.ext_b = -half if any(o.a <= w.c <= o.b for o in h_by_line.get(w.b, [])) else 0.0


@dataclass
class _Door:
    wall: _Wall
    u0: int
    u1: int
    closed: bool = False


@dataclass
class _Window:
    wall: _Wall
    u0: int
    u1: int
    z0: float
    z1: float


def _choose_doors(rooms: list[_PRoom], walls: list[_Wall], params: ScenesParams, t_mm: int,
                  rng: np.random.Generator) -> list[_Door]:
    door_max = round(params.door_width_m[1] * 1000)
    graph = nx.Graph()
    graph.add_nodes_from(range(len(rooms)))
    shared: dict[tuple[int, int], _Wall] = {}
    for w in walls:
        if w.lo >= 0 and w.hi >= 0 and w.b - w.a - t_mm - 2 * _DOOR_MARGIN_MM >= door_max:
            key = (min(w.lo, w.hi), max(w.lo, w.hi))
            if key in shared and w.b - w.a <= shared[key].b - shared[key].a:
                continue  # keep the longer shared wall
            shared[key] = w
    n_bath = sum(r.kind == "bathroom" for r in rooms)
    for (i, j), w in sorted(shared.items()):
        ki, kj = rooms[i].kind, rooms[j].kind
        weight = float(rng.uniform(0.0, 1.0))
        pair = {ki, kj}
        if pair & {"corridor", "hall"}:
            weight -= 1.0
        if pair <= {"living_room", "kitchen", "dining_room"}:
            weight -= 0.5
        if ki not in _PUBLIC and kj not in _PUBLIC:  # private rooms open onto public space
            weight += 0.8 if pair == {"bathroom", "bedroom"} and n_bath >= 2 else 3.0
        for private in ("bathroom", "storage"):
            if private in pair and not pair & {"corridor", "hall"}:
                weight += 0.3 if pair & {"living_room", "bedroom"} else 1.5
        if pair == {"bedroom", "kitchen"}:
            weight += 1.0
        graph.add_edge(i, j, weight=weight)
    tree = nx.minimum_spanning_tree(graph, weight="weight", algorithm="kruskal")
    edges = sorted((min(e), max(e)) for e in tree.edges())
    for key in sorted(shared):
        if key in edges:
            continue
        ki, kj = rooms[key[0]].kind, rooms[key[1]].kind
        if ki in _PUBLIC and kj in _PUBLIC and rng.random() < 0.35:
            edges.append(key)
    doors: list[_Door] = []
    lo_w, hi_w = params.door_width_m
    for key in edges:
        w = shared[key]
        width = round(float(rng.uniform(lo_w, hi_w)) * 100) * 10
        lo = w.a + t_mm // 2 + _DOOR_MARGIN_MM
        hi = w.b - t_mm // 2 - _DOOR_MARGIN_MM - width
        if hi < lo:
            continue
        # candidates: near either end (doors beside a corner are typical), then anywhere; keep the first
        # whose swing zone does not overlap another door's in a shared room (halls and corridors excepted)
        near = min(300, hi - lo)
        cands = [lo + int(rng.uniform(0, near + 1)), hi - int(rng.uniform(0, near + 1))]
        if rng.random() < 0.5:
            cands.reverse()
        cands += [lo + int(x) for x in rng.uniform(0, hi - lo + 1, 6)]
        best, best_cost = None, None
        for start in cands:
            start = min(max(round(start / 10) * 10, lo), hi)
            d = _Door(w, start, start + width)
            cost = 0.0
            for o in doors:
                common = [r for r in (o.wall.lo, o.wall.hi)
                          if r in (w.lo, w.hi) and rooms[r].kind not in ("corridor", "hall")]
                if common:
                    cost += _zone_overlap(d, o, t_mm)
            if best_cost is None or cost < best_cost:
                best, best_cost = d, cost
            if cost == 0:
                break
        assert best is not None
        w.openings.append(best)
        doors.append(best)
    _close_doors(rooms, doors, params.closed_door_fraction, rng)
    return doors


def _zone_rect(d: _Door, t_mm: int) -> tuple[int, int, int, int]:
    """Plan rectangle (mm) of a door's clear zones on both sides."""
    w, depth = d.wall, int(DOOR_CLEAR_M * 1000) + t_mm // 2
    if w.orient == "h":
        return d.u0 - 150, w.c - depth, d.u1 + 150, w.c + depth
    return w.c - depth, d.u0 - 150, w.c + depth, d.u1 + 150


def _zone_overlap(a: _Door, b: _Door, t_mm: int) -> float:
    ra, rb = _zone_rect(a, t_mm), _zone_rect(b, t_mm)
    dx = min(ra[2], rb[2]) - max(ra[0], rb[0])
    dy = min(ra[3], rb[3]) - max(ra[1], rb[1])
    return float(dx * dy) if dx > 0 and dy > 0 else 0.0


def _door_graph(n: int, doors: list[_Door], open_only: bool) -> nx.MultiGraph:
    g = nx.MultiGraph()
    g.add_nodes_from(range(n))
    for k, d in enumerate(doors):
        if not (open_only and d.closed):
            g.add_edge(d.wall.lo, d.wall.hi, key=k)
    return g


def _close_doors(rooms: list[_PRoom], doors: list[_Door], fraction: float, rng: np.random.Generator) -> None:
    """Close about ``fraction`` of the doors: first doors on loops (the open-door graph stays connected),
    then doors that isolate exactly one private room (bathroom, bedroom, storage, office) that has no
    other open door.  Room 0 always stays connected to every other room but those."""
    want = fraction * len(doors)
    k = math.floor(want) + int(rng.random() < want - math.floor(want))
    order = [int(i) for i in rng.permutation(len(doors))]
    closed = 0
    for phase in ("loop", "leaf"):
        for i in order:
            if closed >= k:
                return
            d = doors[i]
            if d.closed:
                continue
            d.closed = True
            g = _door_graph(len(rooms), doors, open_only=True)
            reach = nx.node_connected_component(g, 0)
            cut = [r for r in range(len(rooms)) if r not in reach]
            if phase == "loop":
                ok = not cut
            else:
                ok = all(rooms[r].kind in _PRIVATE_LEAF and g.degree(r) == 0 for r in cut)
            if ok:
                closed += 1
            else:
                d.closed = False


def _choose_windows(rooms: list[_PRoom], walls: list[_Wall], kind: str, params: ScenesParams, t_mm: int,
                    height: float, rng: np.random.Generator) -> list[_Window]:
    windows = []
    top = min(2.1, height - 0.2)
    for w in walls:
        if (w.lo >= 0) == (w.hi >= 0):
            continue
        if rng.random() >= params.window_probability:
            continue
        room = rooms[max(w.lo, w.hi)]
        lo = w.a + t_mm // 2 + 300
        hi = w.b - t_mm // 2 - 300
        span = hi - lo
        if span < 600:
            continue
        sill = 1.3 if room.kind == "bathroom" else 0.9
        if kind == "office" and room.kind not in ("bathroom", "storage", "corridor"):
            width = int(rng.uniform(1200, 1700)) // 10 * 10
            pier = int(rng.uniform(600, 1000)) // 10 * 10
            count = max(1, (span + pier) // (width + pier))
            width = min(width, span)
            total = count * width + (count - 1) * pier
            start = lo + (span - total) // 2
            spans = [(start + i * (width + pier), start + i * (width + pier) + width) for i in range(count)]
        else:
            if room.kind == "bathroom":
                wmin, wmax = 500, 800
            elif room.kind in ("corridor", "storage", "hall"):
                wmin, wmax = 600, 1000
            else:
                wmin, wmax = 900, 2200
            width = int(rng.uniform(wmin, max(wmin, min(wmax, 0.65 * span)))) // 10 * 10
            width = min(width, span)
            start = lo + int(rng.uniform(0.3, 0.7) * (span - width)) // 10 * 10
            spans = [(start, start + width)]
        for u0, u1 in spans:
            win = _Window(w, u0, u1, sill, top)
            w.openings.append(win)
            windows.append(win)
    if params.window_probability > 0:  # habitable rooms with an outside wall always get a window
        lit = {max(win.wall.lo, win.wall.hi) for win in windows}
        for rid, room in enumerate(rooms):
            if rid in lit or room.kind in ("bathroom", "storage", "corridor", "hall"):
                continue
            ext = [w for w in walls if (w.lo == rid and w.hi < 0) or (w.hi == rid and w.lo < 0)]
            if not ext:
                continue
            w = max(ext, key=lambda s: (s.b - s.a, -s.c, s.orient))
            span = (w.b - w.a) - t_mm - 600
            if span < 600:
                continue
            width = min(span, int(rng.uniform(1200, 1800)) // 10 * 10)
            u0 = w.a + t_mm // 2 + 300 + (span - width) // 2
            win = _Window(w, u0, u0 + width, 0.9, top)
            w.openings.append(win)
            windows.append(win)
    return windows


# ======================================================================================= materials
class _Materials:
    """Per-scene material choices, always among ``candidates(category)``."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._scene: dict[str, str] = {}

    def pick(self, category: str, prefs: dict[str, float] | None = None) -> str:
        """A fresh draw for ``category``: weights from ``prefs`` (names not candidates are ignored),
        else 1 / (1 + rank) over the candidates."""
        cands = candidates(category)
        if prefs:
            w = np.array([prefs.get(c, 0.0) for c in cands], dtype=float)
        else:
            w = np.zeros(len(cands))
        if w.sum() <= 0:
            w = 1.0 / (1.0 + np.arange(len(cands)))
        return cands[int(self.rng.choice(len(cands), p=w / w.sum()))]

    def mat(self, category: str, prefer: str | None = None) -> str:
        """The scene's material for ``category`` (drawn once), or ``prefer`` when it is a candidate."""
        if prefer is not None and prefer in candidates(category):
            return prefer
        if category not in self._scene:
            self._scene[category] = self.pick(category)
        return self._scene[category]


@dataclass
class _RoomMats:
    floor: str
    wall: str
    ceiling: str


def _choose_room_materials(kind: str, rooms: list[_PRoom], M: _Materials) -> tuple[list[_RoomMats], str]:
    home = kind == "home"
    if home:
        wall0 = M.pick("wall", {"gypsum_board": 0.4, "plaster": 0.35, "painted_masonry": 0.1, "brick": 0.1,
                                "wood_panel": 0.05})
        floor0 = M.pick("floor", {"wood_floor": 0.5, "carpet": 0.25, "linoleum": 0.15, "concrete": 0.1})
        ceil0 = M.pick("ceiling", {"plaster": 0.5, "plasterboard_ceiling": 0.45, "concrete": 0.05})
    else:
        wall0 = M.pick("wall", {"gypsum_board": 0.6, "painted_masonry": 0.2, "plaster": 0.1, "brick": 0.05,
                                "wood_panel": 0.05})
        floor0 = M.pick("floor", {"carpet": 0.6, "linoleum": 0.3, "concrete": 0.1})
        ceil0 = M.pick("ceiling", {"acoustic_tile": 0.55, "fissured_ceiling_tile": 0.3,
                                   "plasterboard_ceiling": 0.15})
    wet = M.pick("floor", {"ceramic_tile": 0.85, "linoleum": 0.15})
    circulation = M.pick("floor", {floor0: 0.6, "ceramic_tile": 0.25, "linoleum": 0.15})
    exterior = M.pick("wall", {"brick": 0.4, "plaster": 0.3, "painted_masonry": 0.3})
    out = []
    for r in rooms:
        k = r.kind
        if k in ("bathroom", "kitchen"):
            floor = wet
        elif k in ("corridor", "hall"):
            floor = circulation
        elif k == "storage":
            floor = M.pick("floor", {"concrete": 0.6, "linoleum": 0.4})
        elif k == "bedroom" and M.rng.random() < 0.35:
            floor = M.pick("floor", {"carpet": 1.0})
        else:
            floor = floor0
        wall = wall0
        if k in ("living_room", "bedroom", "office", "meeting_room", "dining_room") and M.rng.random() < 0.2:
            wall = M.pick("wall", {"wood_panel": 0.4, "brick": 0.4, "plaster": 0.2})
        elif k in ("bathroom", "kitchen") and M.rng.random() < 0.4:
            wall = M.pick("wall", {"painted_masonry": 1.0})
        ceil = ceil0
        if not home and k in ("bathroom", "kitchen"):
            ceil = M.pick("ceiling", {"plasterboard_ceiling": 0.7, "plaster": 0.3})
        elif k == "storage" and M.rng.random() < 0.5:
            ceil = M.pick("ceiling", {"concrete": 1.0})
        out.append(_RoomMats(floor, wall, ceil))
    return out, exterior


# ======================================================================================= structure
class _Frame3:
    """mm plan coordinates -> metres in the scene frame (outer wall faces start at 0)."""

    def __init__(self, t_mm: int) -> None:
        self.shift = t_mm / 2.0

    def __call__(self, mm: float) -> float:
        return (mm + self.shift) / 1000.0


def _build_structure(boxes: BoxSet, rooms: list[_PRoom], walls: list[_Wall], rmats: list[_RoomMats],
                     exterior: str, t_mm: int, height: float, door_h: float,
                     obstacles: list[tuple[tuple, tuple]]) -> None:
    m = _Frame3(t_mm)
    slab_side_floor = "concrete" if "concrete" in candidates("floor") else None
    slab_side_ceil = "concrete" if "concrete" in candidates("ceiling") else None
    for r, rm in zip(rooms, rmats):
        x0, y0, x1, y1 = m(r.x0), m(r.y0), m(r.x1), m(r.y1)
        side = slab_side_floor or rm.floor
        boxes.add((x0, y0, -SLAB_M), (x1, y1, 0.0), "floor", (side,) * 5 + (rm.floor,))
        side = slab_side_ceil or rm.ceiling
        boxes.add((x0, y0, height), (x1, y1, height + SLAB_M), "ceiling", (side,) * 4 + (rm.ceiling, side))
    half_t = t_mm / 2.0
    for w in walls:
        mat_lo = rmats[w.lo].wall if w.lo >= 0 else exterior
        mat_hi = rmats[w.hi].wall if w.hi >= 0 else exterior
        own = mat_lo if w.lo >= 0 else mat_hi
        if w.orient == "h":
            mats = (own, own, mat_lo, mat_hi, own, own)
        else:
            mats = (mat_lo, mat_hi, own, own, own, own)
        start, end = w.a - w.ext_a, w.b + w.ext_b
        openings = sorted(w.openings, key=lambda o: o.u0)
        pieces: list[tuple[float, float, float, float]] = []  # u0, u1 (mm), z0, z1 (m)
        cursor = start
        for o in openings:
            if o.u0 > cursor:
                pieces.append((cursor, o.u0, 0.0, height))
            z0, z1 = (0.0, door_h) if isinstance(o, _Door) else (o.z0, o.z1)
            if z0 > 0:
                pieces.append((o.u0, o.u1, 0.0, z0))
            if z1 < height:
                pieces.append((o.u0, o.u1, z1, height))
            cursor = o.u1
        if end > cursor:
            pieces.append((cursor, end, 0.0, height))
        for u0, u1, z0, z1 in pieces:
            lo, hi = _wall_box(w, u0, u1, w.c - half_t, w.c + half_t, z0, z1, m)
            boxes.add(lo, hi, "wall", mats)
            if z0 < OBSTACLE_TOP_M:
                obstacles.append((lo, hi))
        for o in openings:
            if isinstance(o, _Door) and o.closed:
                lo, hi = _wall_box(w, o.u0, o.u1, w.c - 20, w.c + 20, 0.0, door_h, m)
                boxes.add(lo, hi, "door", "wood_door" if "wood_door" in candidates("door") else candidates("door")[0])
                obstacles.append((lo, hi))
            elif isinstance(o, _Window):
                lo, hi = _wall_box(w, o.u0, o.u1, w.c - 6, w.c + 6, o.z0, o.z1, m)
                boxes.add(lo, hi, "window", candidates("window")[0])
                obstacles.append((lo, hi))


def _wall_box(w: _Wall, u0: float, u1: float, c0: float, c1: float, z0: float, z1: float,
              m: _Frame3) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    if w.orient == "h":
        return (m(u0), m(c0), z0), (m(u1), m(c1), z1)
    return (m(c0), m(u0), z0), (m(c1), m(u1), z1)


# ======================================================================================= furniture
def _b(u0: float, u1: float, v0: float, v1: float, z0: float, z1: float, cat: str, mat: str) -> LocalBox:
    return LocalBox(u0, v0, z0, u1, v1, z1, cat, mat)


@dataclass
class _Item:
    """A piece of furniture in its local frame: footprint ``0..w`` x ``0..d`` (m), front towards +v."""

    category: str
    material: str
    w: float
    d: float
    parts: list[LocalBox]
    blocks_windows: bool = True  # False for curtains


def _bed(M: _Materials, w: float, length: float = 2.0) -> _Item:
    bedding, wood = M.mat("bed"), M.mat("furniture")
    parts = [_b(0, w, 0, 0.06, 0, 1.0, "furniture", wood), _b(0, w, 0.06, 0.06 + length, 0, 0.5, "bed", bedding)]
    n_pillows = 2 if w >= 1.3 else 1
    pw = (w - 0.2 - 0.1 * (n_pillows - 1)) / n_pillows
    for i in range(n_pillows):
        u = 0.1 + i * (pw + 0.1)
        parts.append(_b(u, u + pw, 0.12, 0.45, 0.5, 0.62, "cushion", M.mat("cushion")))
    return _Item("bed", bedding, w, 0.06 + length, parts)


def _sofa(M: _Materials, w: float, d: float = 0.9) -> _Item:
    s = M.mat("sofa")
    parts = [_b(0, w, 0, d, 0, 0.42, "sofa", s), _b(0, w, 0, 0.22, 0.42, 0.85, "sofa", s),
             _b(0, 0.2, 0.22, d, 0.42, 0.62, "sofa", s), _b(w - 0.2, w, 0.22, d, 0.42, 0.62, "sofa", s)]
    if w >= 1.5:
        c = M.mat("cushion")
        parts += [_b(0.25, 0.65, 0.22, 0.36, 0.42, 0.75, "cushion", c),
                  _b(w - 0.65, w - 0.25, 0.22, 0.36, 0.42, 0.75, "cushion", c)]
    return _Item("sofa", s, w, d, parts)


def _table(M: _Materials, w: float, d: float, h: float = 0.75, leg: float = 0.06) -> _Item:
    m = M.mat("table")
    parts = [_b(0, w, 0, d, h - 0.04, h, "table", m)]
    for u in (0.03, w - 0.03 - leg):
        for v in (0.03, d - 0.03 - leg):
            parts.append(_b(u, u + leg, v, v + leg, 0, h - 0.04, "table", m))
    return _Item("table", m, w, d, parts)


def _chair(M: _Materials) -> _Item:
    m = M.mat("chair", "thick_wood")
    parts = [_b(0, 0.44, 0, 0.44, 0.42, 0.46, "chair", m), _b(0, 0.44, 0, 0.05, 0.46, 0.9, "chair", m)]
    for u in (0.0, 0.40):
        for v in (0.0, 0.40):
            parts.append(_b(u, u + 0.04, v, v + 0.04, 0, 0.42, "chair", m))
    return _Item("chair", m, 0.44, 0.44, parts)


def _office_chair(M: _Materials) -> _Item:
    m = M.mat("chair", "upholstery")
    parts = [_b(0.05, 0.55, 0.05, 0.55, 0, 0.06, "chair", m), _b(0.27, 0.33, 0.27, 0.33, 0.06, 0.42, "chair", m),
             _b(0.05, 0.55, 0.05, 0.55, 0.42, 0.5, "chair", m), _b(0.06, 0.54, 0.02, 0.09, 0.5, 1.0, "chair", m)]
    return _Item("chair", m, 0.6, 0.6, parts)


def _desk(M: _Materials, w: float, d: float, monitor: bool = True) -> _Item:
    m = M.mat("table")
    parts = [_b(0, w, 0, d, 0.72, 0.75, "table", m), _b(0, 0.03, 0.03, d - 0.03, 0, 0.72, "table", m),
             _b(w - 0.03, w, 0.03, d - 0.03, 0, 0.72, "table", m)]
    if monitor:
        parts.append(_b(w / 2 - 0.27, w / 2 + 0.27, 0.1, 0.14, 0.76, 1.1, "tv_monitor", M.mat("tv_monitor")))
    return _Item("table", m, w, d, parts)


def _box_item(M: _Materials, category: str, w: float, d: float, h: float, z0: float = 0.0,
              prefer: str | None = None) -> _Item:
    m = M.mat(category, prefer)
    return _Item(category, m, w, d, [_b(0, w, 0, d, z0, z0 + h, category, m)])


def _tv_stand(M: _Materials, w: float) -> _Item:
    cab = M.mat("cabinet")
    screen = min(w - 0.2, 1.25)
    parts = [_b(0, w, 0, 0.42, 0, 0.5, "cabinet", cab),
             _b(w / 2 - screen / 2, w / 2 + screen / 2, 0.16, 0.22, 0.52, 0.52 + 0.58 * screen, "tv_monitor",
                M.mat("tv_monitor"))]
    return _Item("tv_monitor", M.mat("tv_monitor"), w, 0.42, parts)


def _counter_run(M: _Materials, length: float, height: float, sink: bool, hob: bool,
                 rng: np.random.Generator, uppers: bool = True) -> _Item:
    top = M.mat("counter")
    parts = [_b(0, length, 0, 0.62, 0, 0.9, "counter", top)]
    slots = [u for u in np.arange(0.05, length - 0.6, 0.05)]
    if sink and slots:
        u = float(slots[int(rng.integers(len(slots)))])
        parts.append(_b(u, u + 0.6, 0.08, 0.52, 0.9, 0.93, "sink", M.mat("sink")))
        slots = [s for s in slots if s + 0.6 <= u - 0.1 or s >= u + 0.7]
    if hob and slots:
        u = float(slots[int(rng.integers(len(slots)))])
        parts.append(_b(u, u + 0.6, 0.05, 0.57, 0.9, 0.92, "appliances", M.mat("appliances")))
    upper_top = min(2.2, height - 0.05)
    if uppers and upper_top - 1.45 > 0.3:
        parts.append(_b(0, length, 0, 0.35, 1.45, upper_top, "cabinet", M.mat("cabinet")))
    return _Item("counter", top, length, 0.62, parts)


def _toilet(M: _Materials) -> _Item:
    m = M.mat("toilet")
    return _Item("toilet", m, 0.6, 0.7, [_b(0.05, 0.55, 0, 0.2, 0, 0.8, "toilet", m),
                                         _b(0.1, 0.5, 0.2, 0.7, 0, 0.42, "toilet", m)])


def _vanity(M: _Materials, w: float) -> _Item:
    parts = [_b(0, w, 0, 0.48, 0, 0.8, "cabinet", M.mat("cabinet")),
             _b(0.05, w - 0.05, 0.04, 0.44, 0.8, 0.88, "sink", M.mat("sink")),
             _b(0.05, w - 0.05, 0, 0.02, 1.1, 1.8, "mirror", M.mat("mirror"))]
    return _Item("sink", M.mat("sink"), w, 0.48, parts)


def _shower(M: _Materials) -> _Item:
    tray = M.mat("shower", "ceramic_tile")
    glass = M.mat("shower", "glass")
    return _Item("shower", tray, 0.9, 0.9, [_b(0, 0.9, 0, 0.9, 0, 0.05, "shower", tray),
                                            _b(0, 0.9, 0.88, 0.9, 0.05, 2.0, "shower", glass)])


@dataclass
class _Placed:
    item: _Item
    room_id: int
    parts: list[tuple[tuple[float, float, float], tuple[float, float, float], str, str]]
    rect: Rect
    zmin: float
    zmax: float
    parent: _Placed | None = None  # dropped together with its parent (chairs with their table)


def _world(item: _Item, frame: Frame, room_id: int) -> _Placed:
    parts = []
    for p in item.parts:
        lo, hi = p.world(frame)
        parts.append((lo, hi, p.category, p.material))
    x0 = min(lo[0] for lo, _, _, _ in parts)
    y0 = min(lo[1] for lo, _, _, _ in parts)
    x1 = max(hi[0] for _, hi, _, _ in parts)
    y1 = max(hi[1] for _, hi, _, _ in parts)
    return _Placed(item, room_id, parts, Rect(x0, y0, x1, y1), min(p.z0 for p in item.parts),
                   max(p.z1 for p in item.parts))


class _Placer:
    """Places furniture in one room: inside the interior, clear of door zones, of windows (for pieces
    taller than the sill) and of other pieces."""

    def __init__(self, room_id: int, interior: Rect, door_zones: list[Rect],
                 window_zones: list[tuple[Rect, float]], rng: np.random.Generator) -> None:
        self.room_id = room_id
        self.r = interior
        self.door_zones = door_zones
        self.window_zones = window_zones
        self.rng = rng
        self.placed: list[_Placed] = []

    def fits(self, p: _Placed, ignore: tuple[_Placed, ...] = (), gap: float = 0.02) -> bool:
        if not p.rect.inside(self.r, tol=1e-6):
            return False
        if any(p.rect.overlaps(z) for z in self.door_zones):
            return False
        if p.item.blocks_windows:
            for z, sill in self.window_zones:
                if p.zmax > sill + 0.1 and p.rect.overlaps(z):
                    return False
        for q in self.placed:
            if q in ignore:
                continue
            if p.rect.overlaps(q.rect, gap) and p.zmin < q.zmax and q.zmin < p.zmax:
                return False
        return True

    def add(self, item: _Item, frame: Frame, ignore: tuple[_Placed, ...] = (), gap: float = 0.02,
            parent: _Placed | None = None) -> _Placed | None:
        """Place ``item`` in ``frame`` if it fits (``ignore``: pieces it may overlap, e.g. a chair its table)."""
        p = _world(item, frame, self.room_id)
        p.parent = parent if parent is not None else (ignore[0] if ignore else None)
        if self.fits(p, ignore, gap):
            self.placed.append(p)
            return p
        return None

    def side_len(self, side: int) -> float:
        return self.r.w if side % 2 == 0 else self.r.h

    def side_frame(self, side: int, a: float, gap: float = 0.01) -> Frame:
        r = self.r
        if side == 0:
            return Frame(r.x0 + a, r.y0 + gap, 0)
        if side == 1:
            return Frame(r.x1 - gap, r.y0 + a, 1)
        if side == 2:
            return Frame(r.x1 - a, r.y1 - gap, 2)
        return Frame(r.x0 + gap, r.y1 - a, 3)

    def sides(self, longest_first: bool = False) -> list[int]:
        s = [int(i) for i in self.rng.permutation(4)]
        if longest_first:
            s.sort(key=lambda i: -self.side_len(i))
        return s

    def on_wall(self, item: _Item, sides: list[int] | None = None, modes: tuple[str, ...] = ("corner", "random"),
                n_random: int = 6, gap: float = 0.02) -> tuple[_Placed, int, float] | None:
        """Put ``item`` with its back against a wall; returns (placed, side, offset along the wall)."""
        for side in sides if sides is not None else self.sides():
            length = self.side_len(side)
            free = length - item.w - 0.02
            if free < 0:
                continue
            offsets: list[float] = []
            for mode in modes:
                if mode == "corner":
                    offsets += [0.01, 0.01 + free]
                elif mode == "centre":
                    offsets.append(0.01 + free / 2)
                elif mode == "random":
                    offsets += [0.01 + float(x) for x in self.rng.uniform(0, free, n_random)]
                elif mode == "scan":
                    offsets += [0.01 + float(x) for x in np.arange(0.0, free + 1e-9, 0.1)]
            for a in offsets:
                p = self.add(item, self.side_frame(side, a), gap=gap)
                if p is not None:
                    return p, side, a
        return None


def _table_with_chairs(P: _Placer, M: _Materials, cx: float, cy: float, sx: float, sy: float,
                       office: bool = False, pitch: float = 0.7, ends: bool = True) -> _Placed | None:
    """A table of ``sx`` x ``sy`` m centred at (cx, cy) with chairs along its sides."""
    t = _table(M, sx, sy)
    table = P.add(t, Frame(cx - sx / 2, cy - sy / 2, 0))
    if table is None:
        return None
    chair = _office_chair(M) if office else _chair(M)
    cw, cd, tuck = chair.w, chair.d, 0.12
    n_long = max(1, int((sx - 0.1) // pitch))
    for i in range(n_long):
        x = cx - sx / 2 + (i + 0.5) * sx / n_long
        P.add(chair, Frame(x - cw / 2, cy - sy / 2 - cd + tuck, 0), ignore=(table,))
        P.add(chair, Frame(x + cw / 2, cy + sy / 2 + cd - tuck, 2), ignore=(table,))
    if ends and sy >= 0.75:
        n_short = max(1, int((sy - 0.1) // pitch))
        for i in range(n_short):
            y = cy - sy / 2 + (i + 0.5) * sy / n_short
            P.add(chair, Frame(cx - sx / 2 - cd + tuck, y + cw / 2, 3), ignore=(table,))
            P.add(chair, Frame(cx + sx / 2 + cd - tuck, y - cw / 2, 1), ignore=(table,))
    return table


def _table_somewhere(P: _Placer, M: _Materials, sx: float, sy: float, office: bool = False,
                     pitch: float = 0.7, ends: bool = True, min_chairs: int = 2) -> _Placed | None:
    """A table with chairs near the middle of the room: the centre first, then shifted positions."""
    r = P.r
    shifts = [(0.0, 0.0)] + [(fx, fy) for fx in (-0.2, 0.0, 0.2) for fy in (-0.2, 0.0, 0.2) if fx or fy]
    for fx, fy in shifts:
        n_before = len(P.placed)
        table = _table_with_chairs(P, M, r.x0 + r.w * (0.5 + fx), r.y0 + r.h * (0.5 + fy), sx, sy, office,
                                   pitch, ends)
        if table is None:
            continue
        if len(P.placed) - n_before - 1 >= min_chairs:
            return table
        del P.placed[n_before:]
    return None


def _desk_with_chair(P: _Placer, M: _Materials, w: float, d: float, sides: list[int] | None = None,
                     modes: tuple[str, ...] = ("centre", "random", "corner"), gap: float = 0.02) -> bool:
    got = P.on_wall(_desk(M, w, d), sides=sides, modes=modes, gap=gap)
    if got is None:
        return False
    desk, side, a = got
    chair = _office_chair(M)
    frame = P.side_frame(side, a).compose(w / 2 + chair.w / 2, d + chair.d - 0.15, 2)
    P.add(chair, frame, ignore=(desk,))
    return True


def _curtains(P: _Placer, M: _Materials, windows: list[tuple[int, float, float, float]]) -> None:
    """Two curtain panels beside each window (side, u0, u1 along that side, top height)."""
    m = M.mat("curtain")
    for side, u0, u1, top in windows:
        length = P.side_len(side)
        for a, b in ((u0 - 0.35, u0 + 0.05), (u1 - 0.05, u1 + 0.35)):
            a, b = max(a, 0.02), min(b, length - 0.02)
            if b - a < 0.15:
                continue
            item = _Item("curtain", m, b - a, 0.12, [_b(0, b - a, 0.07, 0.12, 0.02, top + 0.15, "curtain", m)],
                         blocks_windows=False)
            P.add(item, P.side_frame(side, a, gap=0.0))


def _furnish_room(kind: str, P: _Placer, M: _Materials, height: float, has_kitchen: bool,
                  has_dining: bool, office: bool) -> None:
    r, rng = P.r, P.rng
    short, long_ = min(r.w, r.h), max(r.w, r.h)
    if kind == "bedroom":
        double = short >= 2.9 and rng.random() < 0.85
        bw = (1.6 if short >= 3.2 else 1.4) if double else 0.9
        got = P.on_wall(_bed(M, bw), modes=("centre", "random") if double else ("corner", "random"))
        if got is not None:
            _, side, a = got
            stand = _box_item(M, "cabinet", 0.45, 0.4, 0.55)
            for off in (a - 0.5, a + bw + 0.05):
                if 0 <= off <= P.side_len(side) - 0.45:
                    P.add(stand, P.side_frame(side, off), parent=got[0])
        P.on_wall(_box_item(M, "cabinet", float(np.clip(rng.uniform(1.0, 2.0), 1.0, long_ - 0.3)), 0.6,
                            min(2.0, height - 0.1)), modes=("corner", "scan"))
        if rng.random() < 0.45:
            _desk_with_chair(P, M, 1.2, 0.6)
        if rng.random() < 0.3:
            P.on_wall(_box_item(M, "shelving", 0.8, 0.35, 1.8), modes=("corner", "random"))
    elif kind == "living_room":
        sw = float(min(rng.uniform(1.8, 2.4), long_ - 0.6))
        got = P.on_wall(_sofa(M, sw), sides=P.sides(longest_first=True), modes=("centre", "random"))
        if got is not None:
            _, side, a = got
            ct = _table(M, 1.0, 0.55, h=0.42, leg=0.05)
            P.add(ct, P.side_frame(side, a).compose(sw / 2 - 0.5, 0.9 + 0.4, 0))
        if not has_kitchen:
            _kitchen_run(P, M, height, small=True)
        tv_sides = ([(got[1] + 2) % 4] if got is not None else []) + P.sides()
        P.on_wall(_tv_stand(M, 1.6), sides=tv_sides, modes=("centre", "random"))
        if not has_dining and r.area >= 16:
            sx, sy = (1.2, 0.8) if r.w >= r.h else (0.8, 1.2)
            _table_somewhere(P, M, sx, sy, ends=False)
        for _ in range(int(rng.integers(1, 3))):
            P.on_wall(_box_item(M, "shelving", float(rng.uniform(0.8, 1.2)), 0.35, 1.9), modes=("corner", "random"))
        if rng.random() < 0.5:
            P.on_wall(_sofa(M, 0.85, 0.85), modes=("corner", "random"))
    elif kind == "kitchen":
        _kitchen_run(P, M, height, small=False)
        if r.area >= 9 and short >= 2.6:
            sx, sy = (1.2, 0.8) if r.w >= r.h else (0.8, 1.2)
            _table_somewhere(P, M, sx, sy, ends=False)
    elif kind == "dining_room":
        sx, sy = (min(2.0, r.w - 2.0), min(1.0, r.h - 2.0)) if r.w >= r.h else (min(1.0, r.w - 2.0), min(2.0, r.h - 2.0))
        if sx >= 0.7 and sy >= 0.7 and _table_somewhere(P, M, sx, sy, min_chairs=3) is None:
            _table_somewhere(P, M, min(sx, 1.2), min(sy, 1.2), ends=False)
        P.on_wall(_box_item(M, "cabinet", 1.6, 0.45, 0.85), modes=("centre", "random"))
        if rng.random() < 0.4:
            P.on_wall(_box_item(M, "shelving", 1.0, 0.35, 1.9), modes=("corner", "random"))
    elif kind == "bathroom":
        P.on_wall(_toilet(M), modes=("corner", "random"))
        P.on_wall(_vanity(M, 0.6 if short < 2.2 else 0.8), modes=("random", "corner"))
        if long_ >= 1.8 and short >= 1.4 and rng.random() < 0.6:
            tub = _box_item(M, "bathtub", 1.7, 0.75, 0.56)
            sides = [s for s in P.sides() if P.side_len(s) >= 1.75]
            if P.on_wall(tub, sides=sides, modes=("corner",)) is None:
                P.on_wall(_shower(M), modes=("corner",))
        else:
            P.on_wall(_shower(M), modes=("corner",))
        if rng.random() < 0.3:
            P.on_wall(_box_item(M, "appliances", 0.6, 0.6, 0.85), modes=("corner", "random"))
    elif kind == "hall":
        P.on_wall(_box_item(M, "cabinet", 1.0, 0.35, 0.9), modes=("corner", "random"))
        if r.area >= 6:
            P.on_wall(_box_item(M, "shelving", 0.8, 0.35, 1.8), modes=("corner", "random"))
    elif kind == "storage":
        for _ in range(6):
            if P.on_wall(_box_item(M, "shelving", float(rng.uniform(0.8, 1.2)), 0.45, min(2.1, height - 0.1)),
                         modes=("scan",)) is None:
                break
    elif kind == "open_office":
        _furnish_open_office(P, M, height)
    elif kind == "office":
        _desk_with_chair(P, M, float(rng.uniform(1.4, 1.8)), 0.8)
        P.on_wall(_box_item(M, "shelving", 1.0, 0.4, 1.9), modes=("corner", "random"))
        P.on_wall(_box_item(M, "cabinet", 0.5, 0.6, 1.3), modes=("corner", "random"))
        if r.area >= 14:
            _table_somewhere(P, M, 0.9, 0.9, office=True, ends=False)
    elif kind == "meeting_room":
        along_x = r.w >= r.h
        length = float(np.clip(long_ - 2.4, 1.4, 5.0))
        width = float(np.clip(short - 2.4, 0.9, 1.4))
        sx, sy = (length, width) if along_x else (width, length)
        if short >= 2.9:
            _table_somewhere(P, M, sx, sy, office=True, pitch=0.75, ends=long_ - length >= 2.2, min_chairs=2)
        short_sides = [0, 2] if not along_x else [1, 3]
        tw = min(1.6, short - 0.6)
        tv = _Item("tv_monitor", M.mat("tv_monitor"), tw, 0.06,
                   [_b(0, tw, 0, 0.06, 1.0, min(1.0 + 0.58 * tw, height - 0.1), "tv_monitor", M.mat("tv_monitor"))])
        P.on_wall(tv, sides=short_sides, modes=("centre",))
        if rng.random() < 0.5:
            bw = min(2.0, long_ - 1.0)
            board = _Item("board_panel", M.mat("board_panel"), bw, 0.03,
                          [_b(0, bw, 0, 0.03, 0.9, 2.0, "board_panel", M.mat("board_panel"))])
            P.on_wall(board, modes=("centre", "random"))
        P.on_wall(_box_item(M, "cabinet", 1.2, 0.45, 0.8), modes=("corner", "random"))


def _kitchen_run(P: _Placer, M: _Materials, height: float, small: bool) -> None:
    """A counter run (sink, hob, upper cabinets unless it stands under a window), a fridge beside it and,
    in kitchens, sometimes a second run on the next wall."""
    rng = P.rng
    for length in ((2.4, 1.8) if small else (3.6, 3.0, 2.4, 1.8)):
        got = None
        for uppers in (True, False):
            got = P.on_wall(_counter_run(M, length, height, True, True, rng, uppers), modes=("corner", "scan"))
            if got is not None:
                break
        if got is not None:
            _, side, a = got
            fridge = _box_item(M, "appliances", 0.65, 0.65, 1.85)
            for off in (a + length + 0.02, a - 0.67):
                if 0 <= off <= P.side_len(side) - 0.65 and P.add(fridge, P.side_frame(side, off)):
                    break
            else:
                P.on_wall(fridge, modes=("corner", "random"))
            if not small and rng.random() < 0.5:  # L-shaped kitchen: a second run on the next wall
                for l2 in (1.8, 1.2):
                    if P.on_wall(_counter_run(M, l2, height, False, False, rng, uppers=False),
                                 sides=[(side + 1) % 4, (side + 3) % 4], modes=("corner", "scan")):
                        break
            return


def _furnish_open_office(P: _Placer, M: _Materials, height: float) -> None:
    """Wall storage, then clusters of facing desks in a grid with 1.2 m / 1.0 m aisles."""
    r, rng = P.r, P.rng
    for _ in range(int(rng.integers(1, 4))):
        P.on_wall(_box_item(M, "cabinet" if rng.random() < 0.5 else "shelving", 1.0, 0.45, 1.2),
                  modes=("corner", "random"))
    along_x = r.w >= r.h
    lu, lv = (r.w, r.h) if along_x else (r.h, r.w)
    room = Frame(r.x0, r.y0, 0) if along_x else Frame(r.x1, r.y0, 1)
    dw, dd, reserve = float(rng.choice([1.4, 1.6])), 0.8, 0.65
    margin, aisle_u, aisle_v = 1.0, 1.2, 1.0
    cv = 2 * dd + 2 * reserve
    for k in (3, 2, 1):
        cu = k * dw
        nu = int((lu - 2 * margin + aisle_u) // (cu + aisle_u))
        nv = int((lv - 2 * margin + aisle_v) // (cv + aisle_v))
        if nu >= 1 and nv >= 1:
            break
    else:
        _desk_with_chair(P, M, 1.4, 0.8)
        return
    used_u = nu * cu + (nu - 1) * aisle_u
    used_v = nv * cv + (nv - 1) * aisle_v
    u_start, v_start = (lu - used_u) / 2, (lv - used_v) / 2
    chair = _office_chair(M)
    desk = _desk(M, dw, dd)
    for i in range(nu):
        for j in range(nv):
            cl = room.compose(u_start + i * (cu + aisle_u), v_start + j * (cv + aisle_v), 0)
            for n in range(k):
                # row facing -v (user on the low side) and row facing +v
                d1 = P.add(desk, cl.compose((n + 1) * dw, reserve + dd, 2), gap=-1e-6)
                if d1 is not None:
                    P.add(chair, cl.compose(n * dw + dw / 2 - chair.w / 2, reserve - chair.d + 0.15, 0), ignore=(d1,))
                d2 = P.add(desk, cl.compose(n * dw, reserve + dd, 0), gap=-1e-6)
                if d2 is not None:
                    P.add(chair, cl.compose(n * dw + dw / 2 + chair.w / 2, reserve + 2 * dd + chair.d - 0.15, 2),
                          ignore=(d2,))
    for _ in range(12):  # single desks along the walls where the clusters leave room
        if not _desk_with_chair(P, M, dw, dd, modes=("scan",), gap=0.9):
            break


# =================================================================================== navigation check
class _NavGrid:
    """0.1 m occupancy grid aligned with the scene origin, used to keep rooms reachable."""

    def __init__(self, rects_m: list[Rect], cell: float = GRID_CELL_M) -> None:
        self.cell = cell
        xmax = max(r.x1 for r in rects_m)
        ymax = max(r.y1 for r in rects_m)
        self.shape = (math.ceil(xmax / cell) + 3, math.ceil(ymax / cell) + 3)
        # cells entirely inside the footprint (the union of the rooms' centre-line rectangles): all four
        # corners, pulled in by a hair, lie in some rectangle (rooms are far wider than a cell)
        self.inside = np.ones(self.shape, dtype=bool)
        eps = 1e-6
        for ox in (eps, cell - eps):
            for oy in (eps, cell - eps):
                xs = np.arange(self.shape[0]) * cell + ox
                ys = np.arange(self.shape[1]) * cell + oy
                hit = np.zeros(self.shape, dtype=bool)
                for r in rects_m:
                    hit |= ((xs >= r.x0) & (xs <= r.x1))[:, None] & ((ys >= r.y0) & (ys <= r.y1))[None, :]
                self.inside &= hit
        rad = ROBOT_RADIUS_M / cell
        n = math.floor(rad)
        ii, jj = np.mgrid[-n:n + 1, -n:n + 1]
        self.disk = ii ** 2 + jj ** 2 <= rad ** 2 + 1e-9

    def blocked(self, boxes: list[tuple[tuple, tuple]]) -> np.ndarray:
        """Cells touched by the footprint of any box that stands on the floor below OBSTACLE_TOP_M."""
        out = np.zeros(self.shape, dtype=bool)
        c = self.cell
        for lo, hi in boxes:
            if lo[2] >= OBSTACLE_TOP_M or hi[2] <= 1e-3:
                continue
            i0, i1 = math.floor(lo[0] / c + 1e-9), math.ceil(hi[0] / c - 1e-9)
            j0, j1 = math.floor(lo[1] / c + 1e-9), math.ceil(hi[1] / c - 1e-9)
            out[max(i0, 0):max(i1, i0 + 1), max(j0, 0):max(j1, j0 + 1)] = True
        return out

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return math.floor(x / self.cell), math.floor(y / self.cell)

    def room_mask(self, r: Rect) -> np.ndarray:
        c = self.cell
        xs = (np.arange(self.shape[0]) + 0.5) * c
        ys = (np.arange(self.shape[1]) + 0.5) * c
        return ((xs >= r.x0) & (xs <= r.x1))[:, None] & ((ys >= r.y0) & (ys <= r.y1))[None, :]

    def check(self, blocked: np.ndarray, door_cells: list[tuple[int, int]], room_masks: list[np.ndarray]) -> bool:
        """All ``door_cells`` in one component and >= half of each room's free cells in it."""
        free = ~ndimage.binary_dilation(blocked | ~self.inside, structure=self.disk)
        labels, _ = ndimage.label(free)
        ids = {int(labels[i, j]) for i, j in door_cells}
        if len(ids) != 1 or 0 in ids:
            return False
        main = ids.pop()
        for mask in room_masks:
            f = free & mask
            n_free = int(f.sum())
            n_main = int((labels[f] == main).sum())
            if n_main == 0 or 2 * n_main < n_free:
                return False
        return True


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

    plan = _make_plan(params, kind, area, t_mm, rng)
    walls = _wall_segments(plan)
    _junctions(walls, t_mm)
    doors = _choose_doors(plan, walls, params, t_mm, rng)
    windows = _choose_windows(plan, walls, kind, params, t_mm, height, rng)
    M = _Materials(rng)
    rmats, exterior = _choose_room_materials(kind, plan, M)

    boxes = BoxSet()
    static: list[tuple[tuple, tuple]] = []
    _build_structure(boxes, plan, walls, rmats, exterior, t_mm, height, door_h, static)

    m = _Frame3(t_mm)
    half = t_mm / 2000.0
    centre_rects = [Rect(m(r.x0), m(r.y0), m(r.x1), m(r.y1)) for r in plan]
    interiors = [r.grown(-half) for r in centre_rects]
    placed = _furnish(plan, walls, doors, windows, interiors, M, height, t_mm, kind, params, rng)
    kept = _keep_reachable(plan, doors, centre_rects, interiors, static, placed, m)
    for p in kept:
        for lo, hi, cat, mat in p.parts:
            boxes.add(lo, hi, cat, mat)
    mesh = boxes.to_mesh()

    layout = SceneLayout(
        scene_id=scene_id,
        kind=kind,
        rooms=[Room(i, r.kind, _r(ir.x0), _r(ir.y0), _r(ir.x1), _r(ir.y1), 0.0, height, rm.floor, rm.wall, rm.ceiling)
               for i, (r, ir, rm) in enumerate(zip(plan, interiors, rmats))],
        openings=[_opening(d, m, 0.0, door_h, d.closed, (d.wall.lo, d.wall.hi)) for d in doors]
        + [_opening(w, m, w.z0, w.z1, False, (max(w.wall.lo, w.wall.hi), -1)) for w in windows],
        furniture=[FurnitureItem(p.item.category, p.item.material,
                                 tuple(_r(v) for v in (p.rect.x0, p.rect.y0, p.zmin)),  # type: ignore[arg-type]
                                 tuple(_r(v) for v in (p.rect.x1, p.rect.y1, p.zmax)),  # type: ignore[arg-type]
                                 p.room_id) for p in kept],
        wall_thickness_m=t_mm / 1000.0,
    )
    return mesh, layout


def _r(v: float) -> float:
    return round(float(v), 4)


def _opening(o: _Door | _Window, m: _Frame3, z0: float, z1: float, closed: bool,
             rooms: tuple[int, int]) -> Opening:
    w = o.wall
    if w.orient == "h":
        x0, y0, x1, y1 = m(o.u0), m(w.c), m(o.u1), m(w.c)
    else:
        x0, y0, x1, y1 = m(w.c), m(o.u0), m(w.c), m(o.u1)
    return Opening("door" if isinstance(o, _Door) else "window", _r(x0), _r(y0), _r(x1), _r(y1), _r(z0), _r(z1),
                   bool(closed), (int(rooms[0]), int(rooms[1])))


def _furnish(plan: list[_PRoom], walls: list[_Wall], doors: list[_Door], windows: list[_Window],
             interiors: list[Rect], M: _Materials, height: float, t_mm: int, kind: str,
             params: ScenesParams, rng: np.random.Generator) -> list[_Placed]:
    if not params.furniture:
        return []
    m = _Frame3(t_mm)
    half = t_mm / 2000.0
    zones: list[list[Rect]] = [[] for _ in plan]
    wins: list[list[tuple[Rect, float]]] = [[] for _ in plan]
    curtain_at: list[list[tuple[int, float, float, float]]] = [[] for _ in plan]
    for d in doors:
        w = d.wall
        c = m(w.c)
        a, b = m(d.u0) - 0.15, m(d.u1) + 0.15
        for rid, sign in ((w.lo, -1), (w.hi, +1)):
            lo_c, hi_c = sorted((c, c + sign * (half + DOOR_CLEAR_M)))
            zones[rid].append(Rect(a, lo_c, b, hi_c) if w.orient == "h" else Rect(lo_c, a, hi_c, b))
    for win in windows:
        w = win.wall
        rid = max(w.lo, w.hi)
        c = m(w.c)
        a, b = m(win.u0) - 0.05, m(win.u1) + 0.05
        wins[rid].append((Rect(a, c - half - 0.5, b, c + half + 0.5) if w.orient == "h"
                          else Rect(c - half - 0.5, a, c + half + 0.5, b), win.z0))
        ir = interiors[rid]
        if w.orient == "h":
            side = 0 if w.hi == rid else 2
            u0, u1 = (m(win.u0) - ir.x0, m(win.u1) - ir.x0) if side == 0 else (ir.x1 - m(win.u1), ir.x1 - m(win.u0))
        else:
            side = 3 if w.hi == rid else 1
            u0, u1 = (m(win.u0) - ir.y0, m(win.u1) - ir.y0) if side == 1 else (ir.y1 - m(win.u1), ir.y1 - m(win.u0))
        curtain_at[rid].append((side, u0, u1, win.z1))
    kinds = [r.kind for r in plan]
    has_kitchen, has_dining = "kitchen" in kinds, "dining_room" in kinds
    curtains = rng.random() < 0.6
    placed: list[_Placed] = []
    for rid, r in enumerate(plan):
        P = _Placer(rid, interiors[rid], zones[rid], wins[rid], rng)
        if curtains and r.kind in ("living_room", "bedroom"):
            _curtains(P, M, curtain_at[rid])
        _furnish_room(r.kind, P, M, height, has_kitchen, has_dining, kind == "office")
        placed += P.placed
    return placed


def _keep_reachable(plan: list[_PRoom], doors: list[_Door], centre_rects: list[Rect], interiors: list[Rect],
                    static: list[tuple[tuple, tuple]], placed: list[_Placed], m: _Frame3) -> list[_Placed]:
    """Drop furniture that cuts off a room or door reachable from room 0 through open doors."""
    if not placed:
        return placed
    grid = _NavGrid(centre_rects)
    base = grid.blocked(static)
    g = _door_graph(len(plan), doors, open_only=True)
    reach = sorted(nx.node_connected_component(g, 0))
    door_cells = []
    for d in doors:
        if d.closed or d.wall.lo not in reach:
            continue
        w = d.wall
        u = m((d.u0 + d.u1) / 2)
        x, y = (u, m(w.c)) if w.orient == "h" else (m(w.c), u)
        door_cells.append(grid.cell_of(x, y))
    masks = [grid.room_mask(interiors[r]) for r in reach]
    if not door_cells or not grid.check(base, door_cells, masks):
        return placed  # the empty plan itself fails (e.g. doors narrower than the robot): nothing to enforce
    item_masks = [grid.blocked([(lo, hi) for lo, hi, _, _ in p.parts]) for p in placed]
    full = base.copy()
    for im in item_masks:
        full |= im
    if grid.check(full, door_cells, masks):
        return placed
    kept, current = [], base.copy()
    dropped: list[_Placed] = []
    for p, im in zip(placed, item_masks):
        if p.parent is not None and any(p.parent is q for q in dropped):
            dropped.append(p)
            continue
        trial = current | im
        if grid.check(trial, door_cells, masks):
            current = trial
            kept.append(p)
        else:
            dropped.append(p)
    return kept
