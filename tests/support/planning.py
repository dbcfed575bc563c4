"""Synthetic navigability grids for the planning tests (closed-form layouts) and the robot's speed actions."""

from __future__ import annotations

import numpy as np
import scipy.ndimage as ndi

from anavi.planning.actions import Action
from anavi.scenes.navigability import NavGrid

CS = 0.1  # cell size, m
ACTIONS = (Action("slow", 0.25, 62.0), Action("normal", 0.5, 70.0), Action("fast", 1.0, 76.0))


def make_grid(navigable: np.ndarray, room_id: np.ndarray | None = None, floor: np.ndarray | None = None) -> NavGrid:
    """A flat NavGrid of 0.1 m cells with origin (0.05, 0.05) from a navigable mask (rows along y)."""
    nav = np.asarray(navigable, dtype=bool)
    labels, _ = ndi.label(nav, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    rank = np.argsort(-sizes, kind="stable")
    new = np.full(len(sizes), -1, dtype=np.int32)
    new[rank[: int((sizes > 0).sum())]] = np.arange(int((sizes > 0).sum()), dtype=np.int32)
    component = np.where(nav, new[labels], -1).astype(np.int32)
    has_floor = np.ones(nav.shape, dtype=bool) if floor is None else floor
    floor_z = np.where(has_floor, 0.0, np.nan)
    rooms = np.zeros(nav.shape, np.int32) if room_id is None else room_id
    return NavGrid((CS / 2, CS / 2), CS, floor_z, nav, component, rooms)


def two_route_scene():
    """A 10 x 8 m hall with a central block: a short northern route through room 1, a long southern detour.

    Returns (grid, max_db raster of a listener in room 1, listener xy, start xy, goal xy).  Room 1 spans
    x 3..7 m, y 5..8 m, with walls (not navigable) at x = 3 and x = 7 that have doors at y 6..7 m.
    ``max_db`` is 95 dB inside room 1 and 75 dB elsewhere (behind its walls).
    """
    R, C = 80, 100
    nav = np.ones((R, C), dtype=bool)
    nav[20:50, 10:90] = False  # central block
    room = np.zeros((R, C), np.int32)
    room[50:, 30:71] = 1
    for wc in (30, 70):  # walls of room 1 with a door at rows 60..69
        nav[50:, wc - 1: wc + 2] = False
        nav[60:70, wc - 1: wc + 2] = True
    nav[0, :] = nav[-1, :] = False
    nav[:, 0] = nav[:, -1] = False
    grid = make_grid(nav, room)
    max_db = np.where(room == 1, 95.0, 75.0)
    return grid, max_db, (5.0, 6.5), (0.5, 6.5), (9.5, 6.5)
