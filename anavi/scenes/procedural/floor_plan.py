"""The floor plan of a procedural scene (step 2 of :mod:`anavi.scenes.procedural`): spaces packed by a
binary space partition or along a corridor spine, cuts snapped to 5 cm, checked against the minimum widths,
area ranges, aspect ratios and connectivity of the room kinds, mirrored and rotated at random.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

from anavi.config import ScenesParams
from anavi.scenes.procedural.programme import (
    _AREA_RANGE,
    _DOOR_MARGIN_MM,
    _GRID_MM,
    _MAX_ASPECT,
    _PUBLIC,
    SceneGenerationError,
    _min_side,
    _n_spaces,
    _programme,
    _PRoom,
    _snap,
)
from anavi.scenes.procedural.structure import _wall_segments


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


def _treemap_floor_plan(area: float, kind: str, programme: list[tuple[str, float]],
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


def _spine_floor_plan(area: float, kind: str, programme: list[tuple[str, float]], t_mm: int,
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


def _floor_plan_problems(rooms: list[_PRoom], t_mm: int, door_mm: int) -> list[str]:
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


def _make_floor_plan(params: ScenesParams, kind: str, area: float, t_mm: int,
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
                rooms = _spine_floor_plan(area, kind, prog, t_mm, rng)
            else:
                rooms = _treemap_floor_plan(area, kind, _programme(kind, m, area, rng), rng)
            if rooms is None:
                continue
            problems = _floor_plan_problems(rooms, t_mm, door_mm)
            if not problems:
                return _transform(rooms, rng)
            if best is None or len(problems) < best[0]:
                best = (len(problems), rooms)
    if best is None:
        raise SceneGenerationError(f"procedural {kind}: no floor plan for {area:.0f} m2 with n_spaces {lo}-{hi}")
    return _transform(best[1], rng)
