"""The programme of a procedural scene (step 1 of :mod:`anavi.scenes.procedural`): how many spaces of
which kinds and target areas, and the generator's constants shared by the later steps (metres; plan cuts
in integer mm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from anavi.config import ScenesParams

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
