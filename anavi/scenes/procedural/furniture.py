"""Furniture of a procedural scene (step 7 of :mod:`anavi.scenes.procedural`): pieces built from boxes by
room kind, placed mostly against walls and never in the clear zones in front of doors (metres, Z up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anavi.config import ScenesParams
from anavi.scenes.geometry import Frame, LocalBox, Rect
from anavi.scenes.procedural.programme import DOOR_CLEAR_M, _PRoom
from anavi.scenes.procedural.structure import _Door, _Frame3, _Materials, _Wall, _Window


# ======================================================================================= furniture
def _part(u0: float, u1: float, v0: float, v1: float, z0: float, z1: float, cat: str, mat: str) -> LocalBox:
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


def _bed(mats: _Materials, w: float, length: float = 2.0) -> _Item:
    bedding, wood = mats.mat("bed"), mats.mat("furniture")
    parts = [_part(0, w, 0, 0.06, 0, 1.0, "furniture", wood), _part(0, w, 0.06, 0.06 + length, 0, 0.5, "bed", bedding)]
    n_pillows = 2 if w >= 1.3 else 1
    pw = (w - 0.2 - 0.1 * (n_pillows - 1)) / n_pillows
    for i in range(n_pillows):
        u = 0.1 + i * (pw + 0.1)
        parts.append(_part(u, u + pw, 0.12, 0.45, 0.5, 0.62, "cushion", mats.mat("cushion")))
    return _Item("bed", bedding, w, 0.06 + length, parts)


def _sofa(mats: _Materials, w: float, d: float = 0.9) -> _Item:
    s = mats.mat("sofa")
    parts = [_part(0, w, 0, d, 0, 0.42, "sofa", s), _part(0, w, 0, 0.22, 0.42, 0.85, "sofa", s),
             _part(0, 0.2, 0.22, d, 0.42, 0.62, "sofa", s), _part(w - 0.2, w, 0.22, d, 0.42, 0.62, "sofa", s)]
    if w >= 1.5:
        c = mats.mat("cushion")
        parts += [_part(0.25, 0.65, 0.22, 0.36, 0.42, 0.75, "cushion", c),
                  _part(w - 0.65, w - 0.25, 0.22, 0.36, 0.42, 0.75, "cushion", c)]
    return _Item("sofa", s, w, d, parts)


def _table(mats: _Materials, w: float, d: float, h: float = 0.75, leg: float = 0.06) -> _Item:
    m = mats.mat("table")
    parts = [_part(0, w, 0, d, h - 0.04, h, "table", m)]
    for u in (0.03, w - 0.03 - leg):
        for v in (0.03, d - 0.03 - leg):
            parts.append(_part(u, u + leg, v, v + leg, 0, h - 0.04, "table", m))
    return _Item("table", m, w, d, parts)


def _chair(mats: _Materials) -> _Item:
    m = mats.mat("chair", "thick_wood")
    parts = [_part(0, 0.44, 0, 0.44, 0.42, 0.46, "chair", m), _part(0, 0.44, 0, 0.05, 0.46, 0.9, "chair", m)]
    for u in (0.0, 0.40):
        for v in (0.0, 0.40):
            parts.append(_part(u, u + 0.04, v, v + 0.04, 0, 0.42, "chair", m))
    return _Item("chair", m, 0.44, 0.44, parts)


def _office_chair(mats: _Materials) -> _Item:
    m = mats.mat("chair", "upholstery")
    parts = [_part(0.05, 0.55, 0.05, 0.55, 0, 0.06, "chair", m), _part(0.27, 0.33, 0.27, 0.33, 0.06, 0.42, "chair", m),
             _part(0.05, 0.55, 0.05, 0.55, 0.42, 0.5, "chair", m), _part(0.06, 0.54, 0.02, 0.09, 0.5, 1.0, "chair", m)]
    return _Item("chair", m, 0.6, 0.6, parts)


def _desk(mats: _Materials, w: float, d: float, monitor: bool = True) -> _Item:
    m = mats.mat("table")
    parts = [_part(0, w, 0, d, 0.72, 0.75, "table", m), _part(0, 0.03, 0.03, d - 0.03, 0, 0.72, "table", m),
             _part(w - 0.03, w, 0.03, d - 0.03, 0, 0.72, "table", m)]
    if monitor:
        parts.append(_part(w / 2 - 0.27, w / 2 + 0.27, 0.1, 0.14, 0.76, 1.1, "tv_monitor", mats.mat("tv_monitor")))
    return _Item("table", m, w, d, parts)


def _box_item(mats: _Materials, category: str, w: float, d: float, h: float, z0: float = 0.0,
              prefer: str | None = None) -> _Item:
    m = mats.mat(category, prefer)
    return _Item(category, m, w, d, [_part(0, w, 0, d, z0, z0 + h, category, m)])


def _tv_stand(mats: _Materials, w: float) -> _Item:
    cab = mats.mat("cabinet")
    screen = min(w - 0.2, 1.25)
    parts = [_part(0, w, 0, 0.42, 0, 0.5, "cabinet", cab),
             _part(w / 2 - screen / 2, w / 2 + screen / 2, 0.16, 0.22, 0.52, 0.52 + 0.58 * screen, "tv_monitor",
                mats.mat("tv_monitor"))]
    return _Item("tv_monitor", mats.mat("tv_monitor"), w, 0.42, parts)


def _counter_run(mats: _Materials, length: float, height: float, sink: bool, hob: bool,
                 rng: np.random.Generator, uppers: bool = True) -> _Item:
    top = mats.mat("counter")
    parts = [_part(0, length, 0, 0.62, 0, 0.9, "counter", top)]
    slots = [u for u in np.arange(0.05, length - 0.6, 0.05)]
    if sink and slots:
        u = float(slots[int(rng.integers(len(slots)))])
        parts.append(_part(u, u + 0.6, 0.08, 0.52, 0.9, 0.93, "sink", mats.mat("sink")))
        slots = [s for s in slots if s + 0.6 <= u - 0.1 or s >= u + 0.7]
    if hob and slots:
        u = float(slots[int(rng.integers(len(slots)))])
        parts.append(_part(u, u + 0.6, 0.05, 0.57, 0.9, 0.92, "appliances", mats.mat("appliances")))
    upper_top = min(2.2, height - 0.05)
    if uppers and upper_top - 1.45 > 0.3:
        parts.append(_part(0, length, 0, 0.35, 1.45, upper_top, "cabinet", mats.mat("cabinet")))
    return _Item("counter", top, length, 0.62, parts)


def _toilet(mats: _Materials) -> _Item:
    m = mats.mat("toilet")
    return _Item("toilet", m, 0.6, 0.7, [_part(0.05, 0.55, 0, 0.2, 0, 0.8, "toilet", m),
                                         _part(0.1, 0.5, 0.2, 0.7, 0, 0.42, "toilet", m)])


def _vanity(mats: _Materials, w: float) -> _Item:
    parts = [_part(0, w, 0, 0.48, 0, 0.8, "cabinet", mats.mat("cabinet")),
             _part(0.05, w - 0.05, 0.04, 0.44, 0.8, 0.88, "sink", mats.mat("sink")),
             _part(0.05, w - 0.05, 0, 0.02, 1.1, 1.8, "mirror", mats.mat("mirror"))]
    return _Item("sink", mats.mat("sink"), w, 0.48, parts)


def _shower(mats: _Materials) -> _Item:
    tray = mats.mat("shower", "ceramic_tile")
    glass = mats.mat("shower", "glass")
    return _Item("shower", tray, 0.9, 0.9, [_part(0, 0.9, 0, 0.9, 0, 0.05, "shower", tray),
                                            _part(0, 0.9, 0.88, 0.9, 0.05, 2.0, "shower", glass)])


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


def _table_with_chairs(placer: _Placer, mats: _Materials, cx: float, cy: float, sx: float, sy: float,
                       office: bool = False, pitch: float = 0.7, ends: bool = True) -> _Placed | None:
    """A table of ``sx`` x ``sy`` m centred at (cx, cy) with chairs along its sides."""
    t = _table(mats, sx, sy)
    table = placer.add(t, Frame(cx - sx / 2, cy - sy / 2, 0))
    if table is None:
        return None
    chair = _office_chair(mats) if office else _chair(mats)
    cw, cd, tuck = chair.w, chair.d, 0.12
    n_long = max(1, int((sx - 0.1) // pitch))
    for i in range(n_long):
        x = cx - sx / 2 + (i + 0.5) * sx / n_long
        placer.add(chair, Frame(x - cw / 2, cy - sy / 2 - cd + tuck, 0), ignore=(table,))
        placer.add(chair, Frame(x + cw / 2, cy + sy / 2 + cd - tuck, 2), ignore=(table,))
    if ends and sy >= 0.75:
        n_short = max(1, int((sy - 0.1) // pitch))
        for i in range(n_short):
            y = cy - sy / 2 + (i + 0.5) * sy / n_short
            placer.add(chair, Frame(cx - sx / 2 - cd + tuck, y + cw / 2, 3), ignore=(table,))
            placer.add(chair, Frame(cx + sx / 2 + cd - tuck, y - cw / 2, 1), ignore=(table,))
    return table


def _table_somewhere(placer: _Placer, mats: _Materials, sx: float, sy: float, office: bool = False,
                     pitch: float = 0.7, ends: bool = True, min_chairs: int = 2) -> _Placed | None:
    """A table with chairs near the middle of the room: the centre first, then shifted positions."""
    r = placer.r
    shifts = [(0.0, 0.0)] + [(fx, fy) for fx in (-0.2, 0.0, 0.2) for fy in (-0.2, 0.0, 0.2) if fx or fy]
    for fx, fy in shifts:
        n_before = len(placer.placed)
        table = _table_with_chairs(placer, mats, r.x0 + r.w * (0.5 + fx), r.y0 + r.h * (0.5 + fy), sx, sy, office,
                                   pitch, ends)
        if table is None:
            continue
        if len(placer.placed) - n_before - 1 >= min_chairs:
            return table
        del placer.placed[n_before:]
    return None


def _desk_with_chair(placer: _Placer, mats: _Materials, w: float, d: float, sides: list[int] | None = None,
                     modes: tuple[str, ...] = ("centre", "random", "corner"), gap: float = 0.02) -> bool:
    got = placer.on_wall(_desk(mats, w, d), sides=sides, modes=modes, gap=gap)
    if got is None:
        return False
    desk, side, a = got
    chair = _office_chair(mats)
    frame = placer.side_frame(side, a).compose(w / 2 + chair.w / 2, d + chair.d - 0.15, 2)
    placer.add(chair, frame, ignore=(desk,))
    return True


def _curtains(placer: _Placer, mats: _Materials, windows: list[tuple[int, float, float, float]]) -> None:
    """Two curtain panels beside each window (side, u0, u1 along that side, top height)."""
    m = mats.mat("curtain")
    for side, u0, u1, top in windows:
        length = placer.side_len(side)
        for a, b in ((u0 - 0.35, u0 + 0.05), (u1 - 0.05, u1 + 0.35)):
            a, b = max(a, 0.02), min(b, length - 0.02)
            if b - a < 0.15:
                continue
            item = _Item("curtain", m, b - a, 0.12, [_part(0, b - a, 0.07, 0.12, 0.02, top + 0.15, "curtain", m)],
                         blocks_windows=False)
            placer.add(item, placer.side_frame(side, a, gap=0.0))


def _furnish_room(kind: str, placer: _Placer, mats: _Materials, height: float, has_kitchen: bool,
                  has_dining: bool, office: bool) -> None:
    r, rng = placer.r, placer.rng
    short, long_ = min(r.w, r.h), max(r.w, r.h)
    if kind == "bedroom":
        double = short >= 2.9 and rng.random() < 0.85
        bw = (1.6 if short >= 3.2 else 1.4) if double else 0.9
        got = placer.on_wall(_bed(mats, bw), modes=("centre", "random") if double else ("corner", "random"))
        if got is not None:
            _, side, a = got
            stand = _box_item(mats, "cabinet", 0.45, 0.4, 0.55)
            for off in (a - 0.5, a + bw + 0.05):
                if 0 <= off <= placer.side_len(side) - 0.45:
                    placer.add(stand, placer.side_frame(side, off), parent=got[0])
        placer.on_wall(_box_item(mats, "cabinet", float(np.clip(rng.uniform(1.0, 2.0), 1.0, long_ - 0.3)), 0.6,
                            min(2.0, height - 0.1)), modes=("corner", "scan"))
        if rng.random() < 0.45:
            _desk_with_chair(placer, mats, 1.2, 0.6)
        if rng.random() < 0.3:
            placer.on_wall(_box_item(mats, "shelving", 0.8, 0.35, 1.8), modes=("corner", "random"))
    elif kind == "living_room":
        sw = float(min(rng.uniform(1.8, 2.4), long_ - 0.6))
        got = placer.on_wall(_sofa(mats, sw), sides=placer.sides(longest_first=True), modes=("centre", "random"))
        if got is not None:
            _, side, a = got
            ct = _table(mats, 1.0, 0.55, h=0.42, leg=0.05)
            placer.add(ct, placer.side_frame(side, a).compose(sw / 2 - 0.5, 0.9 + 0.4, 0))
        if not has_kitchen:
            _kitchen_run(placer, mats, height, small=True)
        tv_sides = ([(got[1] + 2) % 4] if got is not None else []) + placer.sides()
        placer.on_wall(_tv_stand(mats, 1.6), sides=tv_sides, modes=("centre", "random"))
        if not has_dining and r.area >= 16:
            sx, sy = (1.2, 0.8) if r.w >= r.h else (0.8, 1.2)
            _table_somewhere(placer, mats, sx, sy, ends=False)
        for _ in range(int(rng.integers(1, 3))):
            placer.on_wall(_box_item(mats, "shelving", float(rng.uniform(0.8, 1.2)), 0.35, 1.9), modes=("corner", "random"))
        if rng.random() < 0.5:
            placer.on_wall(_sofa(mats, 0.85, 0.85), modes=("corner", "random"))
    elif kind == "kitchen":
        _kitchen_run(placer, mats, height, small=False)
        if r.area >= 9 and short >= 2.6:
            sx, sy = (1.2, 0.8) if r.w >= r.h else (0.8, 1.2)
            _table_somewhere(placer, mats, sx, sy, ends=False)
    elif kind == "dining_room":
        sx, sy = (min(2.0, r.w - 2.0), min(1.0, r.h - 2.0)) if r.w >= r.h else (min(1.0, r.w - 2.0), min(2.0, r.h - 2.0))
        if sx >= 0.7 and sy >= 0.7 and _table_somewhere(placer, mats, sx, sy, min_chairs=3) is None:
            _table_somewhere(placer, mats, min(sx, 1.2), min(sy, 1.2), ends=False)
        placer.on_wall(_box_item(mats, "cabinet", 1.6, 0.45, 0.85), modes=("centre", "random"))
        if rng.random() < 0.4:
            placer.on_wall(_box_item(mats, "shelving", 1.0, 0.35, 1.9), modes=("corner", "random"))
    elif kind == "bathroom":
        placer.on_wall(_toilet(mats), modes=("corner", "random"))
        placer.on_wall(_vanity(mats, 0.6 if short < 2.2 else 0.8), modes=("random", "corner"))
        if long_ >= 1.8 and short >= 1.4 and rng.random() < 0.6:
            tub = _box_item(mats, "bathtub", 1.7, 0.75, 0.56)
            sides = [s for s in placer.sides() if placer.side_len(s) >= 1.75]
            if placer.on_wall(tub, sides=sides, modes=("corner",)) is None:
                placer.on_wall(_shower(mats), modes=("corner",))
        else:
            placer.on_wall(_shower(mats), modes=("corner",))
        if rng.random() < 0.3:
            placer.on_wall(_box_item(mats, "appliances", 0.6, 0.6, 0.85), modes=("corner", "random"))
    elif kind == "hall":
        placer.on_wall(_box_item(mats, "cabinet", 1.0, 0.35, 0.9), modes=("corner", "random"))
        if r.area >= 6:
            placer.on_wall(_box_item(mats, "shelving", 0.8, 0.35, 1.8), modes=("corner", "random"))
    elif kind == "storage":
        for _ in range(6):
            if placer.on_wall(_box_item(mats, "shelving", float(rng.uniform(0.8, 1.2)), 0.45, min(2.1, height - 0.1)),
                         modes=("scan",)) is None:
                break
    elif kind == "open_office":
        _furnish_open_office(placer, mats, height)
    elif kind == "office":
        _desk_with_chair(placer, mats, float(rng.uniform(1.4, 1.8)), 0.8)
        placer.on_wall(_box_item(mats, "shelving", 1.0, 0.4, 1.9), modes=("corner", "random"))
        placer.on_wall(_box_item(mats, "cabinet", 0.5, 0.6, 1.3), modes=("corner", "random"))
        if r.area >= 14:
            _table_somewhere(placer, mats, 0.9, 0.9, office=True, ends=False)
    elif kind == "meeting_room":
        along_x = r.w >= r.h
        length = float(np.clip(long_ - 2.4, 1.4, 5.0))
        width = float(np.clip(short - 2.4, 0.9, 1.4))
        sx, sy = (length, width) if along_x else (width, length)
        if short >= 2.9:
            _table_somewhere(placer, mats, sx, sy, office=True, pitch=0.75, ends=long_ - length >= 2.2, min_chairs=2)
        short_sides = [0, 2] if not along_x else [1, 3]
        tw = min(1.6, short - 0.6)
        tv = _Item("tv_monitor", mats.mat("tv_monitor"), tw, 0.06,
                   [_part(0, tw, 0, 0.06, 1.0, min(1.0 + 0.58 * tw, height - 0.1), "tv_monitor", mats.mat("tv_monitor"))])
        placer.on_wall(tv, sides=short_sides, modes=("centre",))
        if rng.random() < 0.5:
            bw = min(2.0, long_ - 1.0)
            board = _Item("board_panel", mats.mat("board_panel"), bw, 0.03,
                          [_part(0, bw, 0, 0.03, 0.9, 2.0, "board_panel", mats.mat("board_panel"))])
            placer.on_wall(board, modes=("centre", "random"))
        placer.on_wall(_box_item(mats, "cabinet", 1.2, 0.45, 0.8), modes=("corner", "random"))


def _kitchen_run(placer: _Placer, mats: _Materials, height: float, small: bool) -> None:
    """A counter run (sink, hob, upper cabinets unless it stands under a window), a fridge beside it and,
    in kitchens, sometimes a second run on the next wall."""
    rng = placer.rng
    for length in ((2.4, 1.8) if small else (3.6, 3.0, 2.4, 1.8)):
        got = None
        for uppers in (True, False):
            got = placer.on_wall(_counter_run(mats, length, height, True, True, rng, uppers), modes=("corner", "scan"))
            if got is not None:
                break
        if got is not None:
            _, side, a = got
            fridge = _box_item(mats, "appliances", 0.65, 0.65, 1.85)
            for off in (a + length + 0.02, a - 0.67):
                if 0 <= off <= placer.side_len(side) - 0.65 and placer.add(fridge, placer.side_frame(side, off)):
                    break
            else:
                placer.on_wall(fridge, modes=("corner", "random"))
            if not small and rng.random() < 0.5:  # L-shaped kitchen: a second run on the next wall
                for l2 in (1.8, 1.2):
                    if placer.on_wall(_counter_run(mats, l2, height, False, False, rng, uppers=False),
                                 sides=[(side + 1) % 4, (side + 3) % 4], modes=("corner", "scan")):
                        break
            return


def _furnish_open_office(placer: _Placer, mats: _Materials, height: float) -> None:
    """Wall storage, then clusters of facing desks in a grid with 1.2 m / 1.0 m aisles."""
    r, rng = placer.r, placer.rng
    for _ in range(int(rng.integers(1, 4))):
        placer.on_wall(_box_item(mats, "cabinet" if rng.random() < 0.5 else "shelving", 1.0, 0.45, 1.2),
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
        _desk_with_chair(placer, mats, 1.4, 0.8)
        return
    used_u = nu * cu + (nu - 1) * aisle_u
    used_v = nv * cv + (nv - 1) * aisle_v
    u_start, v_start = (lu - used_u) / 2, (lv - used_v) / 2
    chair = _office_chair(mats)
    desk = _desk(mats, dw, dd)
    for i in range(nu):
        for j in range(nv):
            cl = room.compose(u_start + i * (cu + aisle_u), v_start + j * (cv + aisle_v), 0)
            for n in range(k):
                # row facing -v (user on the low side) and row facing +v
                d1 = placer.add(desk, cl.compose((n + 1) * dw, reserve + dd, 2), gap=-1e-6)
                if d1 is not None:
                    placer.add(chair, cl.compose(n * dw + dw / 2 - chair.w / 2, reserve - chair.d + 0.15, 0), ignore=(d1,))
                d2 = placer.add(desk, cl.compose(n * dw, reserve + dd, 0), gap=-1e-6)
                if d2 is not None:
                    placer.add(chair, cl.compose(n * dw + dw / 2 + chair.w / 2, reserve + 2 * dd + chair.d - 0.15, 2),
                          ignore=(d2,))
    for _ in range(12):  # single desks along the walls where the clusters leave room
        if not _desk_with_chair(placer, mats, dw, dd, modes=("scan",), gap=0.9):
            break


def _furnish(floor_plan: list[_PRoom], walls: list[_Wall], doors: list[_Door], windows: list[_Window],
             interiors: list[Rect], mats: _Materials, height: float, t_mm: int, kind: str,
             params: ScenesParams, rng: np.random.Generator) -> list[_Placed]:
    if not params.furniture:
        return []
    m = _Frame3(t_mm)
    half = t_mm / 2000.0
    zones: list[list[Rect]] = [[] for _ in floor_plan]
    wins: list[list[tuple[Rect, float]]] = [[] for _ in floor_plan]
    curtain_at: list[list[tuple[int, float, float, float]]] = [[] for _ in floor_plan]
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
    kinds = [r.kind for r in floor_plan]
    has_kitchen, has_dining = "kitchen" in kinds, "dining_room" in kinds
    curtains = rng.random() < 0.6
    placed: list[_Placed] = []
    for rid, r in enumerate(floor_plan):
        placer = _Placer(rid, interiors[rid], zones[rid], wins[rid], rng)
        if curtains and r.kind in ("living_room", "bedroom"):
            _curtains(placer, mats, curtain_at[rid])
        _furnish_room(r.kind, placer, mats, height, has_kitchen, has_dining, kind == "office")
        placed += placer.placed
    return placed
