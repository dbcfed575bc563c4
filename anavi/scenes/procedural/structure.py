"""The structure of a procedural scene (steps 3-6 of :mod:`anavi.scenes.procedural`): wall segments and
their junctions, doors (spanning tree, loops, closed panels) and windows, the scene's materials, and the
wall, slab, door-panel and window boxes (metres, Z up).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from anavi.config import ScenesParams
from anavi.scenes.geometry import BoxSet
from anavi.scenes.procedural.programme import (
    _DOOR_MARGIN_MM,
    _PRIVATE_LEAF,
    _PUBLIC,
    DOOR_CLEAR_M,
    OBSTACLE_TOP_M,
    SLAB_M,
    _PRoom,
)
from anavi.semantics.materials import candidates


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


def _choose_room_materials(kind: str, rooms: list[_PRoom], mats: _Materials) -> tuple[list[_RoomMats], str]:
    home = kind == "home"
    if home:
        wall0 = mats.pick("wall", {"gypsum_board": 0.4, "plaster": 0.35, "painted_masonry": 0.1, "brick": 0.1,
                                "wood_panel": 0.05})
        floor0 = mats.pick("floor", {"wood_floor": 0.5, "carpet": 0.25, "linoleum": 0.15, "concrete": 0.1})
        ceil0 = mats.pick("ceiling", {"plaster": 0.5, "plasterboard_ceiling": 0.45, "concrete": 0.05})
    else:
        wall0 = mats.pick("wall", {"gypsum_board": 0.6, "painted_masonry": 0.2, "plaster": 0.1, "brick": 0.05,
                                "wood_panel": 0.05})
        floor0 = mats.pick("floor", {"carpet": 0.6, "linoleum": 0.3, "concrete": 0.1})
        ceil0 = mats.pick("ceiling", {"acoustic_tile": 0.55, "fissured_ceiling_tile": 0.3,
                                   "plasterboard_ceiling": 0.15})
    wet = mats.pick("floor", {"ceramic_tile": 0.85, "linoleum": 0.15})
    circulation = mats.pick("floor", {floor0: 0.6, "ceramic_tile": 0.25, "linoleum": 0.15})
    exterior = mats.pick("wall", {"brick": 0.4, "plaster": 0.3, "painted_masonry": 0.3})
    out = []
    for r in rooms:
        k = r.kind
        if k in ("bathroom", "kitchen"):
            floor = wet
        elif k in ("corridor", "hall"):
            floor = circulation
        elif k == "storage":
            floor = mats.pick("floor", {"concrete": 0.6, "linoleum": 0.4})
        elif k == "bedroom" and mats.rng.random() < 0.35:
            floor = mats.pick("floor", {"carpet": 1.0})
        else:
            floor = floor0
        wall = wall0
        if k in ("living_room", "bedroom", "office", "meeting_room", "dining_room") and mats.rng.random() < 0.2:
            wall = mats.pick("wall", {"wood_panel": 0.4, "brick": 0.4, "plaster": 0.2})
        elif k in ("bathroom", "kitchen") and mats.rng.random() < 0.4:
            wall = mats.pick("wall", {"painted_masonry": 1.0})
        ceil = ceil0
        if not home and k in ("bathroom", "kitchen"):
            ceil = mats.pick("ceiling", {"plasterboard_ceiling": 0.7, "plaster": 0.3})
        elif k == "storage" and mats.rng.random() < 0.5:
            ceil = mats.pick("ceiling", {"concrete": 1.0})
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
