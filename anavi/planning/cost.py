"""Noise at the listeners and the planner's cost: travel time + lambda x exposure.

Level at a listener
-------------------
The robot at node ``n`` doing action ``a`` is heard by listener ``i`` at, in dB(A) (the spectral way: a
:class:`NoiseField` with octave gains and actions with recorded spectra),

    ``L[a, i, n] = 10 log10 sum_b 10^((L_A,src[a, b] + G[i, n, b]) / 10)``   dB(A),

with the action's A-weighted octave levels at 1 m in free field (:func:`anavi.planning.actions.with_spectra`)
and the pair's octave gains re free field at 1 m (:mod:`anavi.acoustics.transfer`) from the simulator's map,
a model's gain head or the free field ``-20 log10 r``.  Without spectra the paper's linear arithmetic is used:

    ``L[a, i, n] = source_db[a] + (max_db[i, n] - 120)``   dB,

where ``max_db`` is the paper's label of the pair for an impulse of 120 dB at the robot (a narrowband peak
gain added to a broadband level: kept for the paper's numbers only).

Exposure and cost
-----------------
An edge ``(u, v)`` of length ``l`` driven with action ``a`` takes ``dt = l / speed[a]`` s; the robot is
heard at the mean of the two end intensities (trapezoid rule).  In units of the reference level
``ref_db`` (``plan.exposure_ref_db``, 30 dB):

    ``q[a, i, n] = 10^((L[a, i, n] - ref_db) / 10)``                 (1 at the reference level)
    ``E[a, i](u, v) = dt * (q[a, i, u] + q[a, i, v]) / 2``            s at the reference level
    ``cost[a](u, v) = dt + lambda * sum_i w_i * E[a, i](u, v)``       s

and each edge is driven with its cheapest action (the actions of two edges do not interact), so the
search runs on the scene's graph with one weight per edge.  lambda is dimensionless (seconds of travel
per second of exposure at ``ref_db``); ``lambda = 0`` gives the fastest path at top speed.

A listener of weight ``inf`` makes its exposure the objective: ``cost = sum_(w_i = inf) E_i + 1e-9 x
(the finite cost above)``, i.e. its exposure is minimised first and time and the other listeners only
break ties (whatever lambda is).

Hard limits: with ``limit_db`` set for listener ``i``, an action is not allowed on an edge when ``L`` at
either end exceeds the limit; an edge without an allowed action is removed.

Judging a path
--------------
:func:`judge` reports per listener the sound exposure level (energy sum over the path),

    ``exposure_db[i] = 10 log10( sum_edges dt * (10^(L(u)/10) + 10^(L(v)/10)) / 2  /  1 s )``
    dB re (20 uPa)^2 s,

the equivalent level over the path's time ``leq_db = exposure_db - 10 log10(T / 1 s)`` and the peak
level ``peak_db`` (the loudest end of any edge), all with the path's own actions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from anavi.planning.actions import Action, check_actions
from anavi.planning.graph import PlanGraph, PlanningError
from anavi.scenes.navigability import NavGrid

#: The impulse level of the paper's label: ``max_db`` is measured for 120 dB at the robot.
LABEL_REF_DB = 120.0
#: Scale of the finite cost beside the exposure of infinite-weight listeners (a tie-break).
TIE_BREAK = 1e-9
#: Default reference level of the exposure in the cost, dB.
EXPOSURE_REF_DB = 30.0


@dataclass(frozen=True)
class Listener:
    """A person in the scene.

    Attributes
    ----------
    xy : (x, y) position, m
    weight : sensitivity (>= 0; ``inf``: their exposure comes first)
    limit_db : hard limit of the robot's level at them, dB SPL (None: no limit)
    name : label in pictures and tables
    """

    xy: tuple[float, float]
    weight: float = 1.0
    limit_db: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        try:
            xy = tuple(float(v) for v in self.xy)
        except (TypeError, ValueError):
            raise PlanningError(f"listener {self.name or ''}: position must be two numbers, got {self.xy!r}") from None
        if len(xy) != 2 or not all(math.isfinite(v) for v in xy):
            raise PlanningError(f"listener {self.name or ''}: position must be two finite numbers, got {self.xy!r}")
        object.__setattr__(self, "xy", xy)
        w = float(self.weight)
        if math.isnan(w) or w < 0:
            raise PlanningError(f"listener {self.name or xy}: weight must be >= 0, got {self.weight!r}")
        object.__setattr__(self, "weight", w)
        if self.limit_db is not None:
            lim = float(self.limit_db)
            if not math.isfinite(lim):
                raise PlanningError(f"listener {self.name or xy}: limit_db must be finite, got {self.limit_db!r}")
            object.__setattr__(self, "limit_db", lim)


def check_listeners(grid: NavGrid, listeners: Sequence[Listener], where: str = "scene") -> tuple[Listener, ...]:
    """The listeners as a tuple, each checked to stand on the map (inside the grid, on a floor cell).

    Raises
    ------
    PlanningError
        No listener, or one outside the grid or over a cell without floor.
    """
    listeners = tuple(listeners)
    if not listeners:
        raise PlanningError("give at least one listener")
    for k, li in enumerate(listeners):
        r, c = (int(v) for v in grid.world_to_cell(*li.xy))
        label = f"listener {k}" + (f" ({li.name})" if li.name else "")
        if not bool(grid.in_bounds(r, c)):
            e = grid.extent()
            raise PlanningError(f"{label} at ({li.xy[0]:.2f}, {li.xy[1]:.2f}) lies outside the map of {where} "
                                f"(the grid spans x {e[0]:.2f}..{e[1]:.2f}, y {e[2]:.2f}..{e[3]:.2f})")
        if not grid.has_floor[r, c]:
            raise PlanningError(f"{label} at ({li.xy[0]:.2f}, {li.xy[1]:.2f}) lies outside the map of {where} "
                                f"(no floor at grid cell row {r}, col {c})")
    return listeners


@dataclass(frozen=True, eq=False)
class NoiseField:
    """The label ``max_db`` of every (listener, node) pair of a graph, from one cost source.

    Attributes
    ----------
    max_db : (L, N) float64, dB for a 120 dB impulse at the robot; NaN where the source has no value
        (such nodes are never entered)
    listeners : the L listeners
    source : ``simulator``, a model name or ``distance``
    gains_db : (L, N, B) float64 octave gains re free field at 1 m of each pair, dB, or None
    """

    max_db: np.ndarray
    listeners: tuple[Listener, ...]
    source: str
    gains_db: np.ndarray | None = None

    def __post_init__(self) -> None:
        m = np.asarray(self.max_db, dtype=np.float64)
        if m.ndim != 2 or m.shape[0] != len(self.listeners):
            raise PlanningError(f"noise field {self.source}: max_db must be (L={len(self.listeners)}, N), "
                                f"got {m.shape}")
        object.__setattr__(self, "max_db", m)
        object.__setattr__(self, "listeners", tuple(self.listeners))
        if self.gains_db is not None:
            g = np.asarray(self.gains_db, dtype=np.float64)
            if g.ndim != 3 or g.shape[:2] != m.shape:
                raise PlanningError(f"noise field {self.source}: gains_db must be (L, N, B) with (L, N) = {m.shape}, "
                                    f"got {g.shape}")
            object.__setattr__(self, "gains_db", g)

    def spectral(self, actions: Sequence[Action]) -> bool:
        """Whether the levels of ``actions`` are dB(A) (the field has gains and every action a spectrum)."""
        return self.gains_db is not None and all(a.band_db is not None for a in actions)

    def levels(self, actions: Sequence[Action]) -> np.ndarray:
        """(A, L, N) level of each action at each listener, robot at each node: dB(A) when :meth:`spectral`,
        else the paper's linear dB (see the module docstring).  NaN where the field has no value.

        Raises
        ------
        PlanningError
            Actions with spectra of another number of bands than the field's gains.
        """
        if self.spectral(actions):
            band = np.array([a.band_db for a in actions], dtype=np.float64)  # (A, B)
            if band.shape[1] != self.gains_db.shape[2]:
                raise PlanningError(f"noise field {self.source}: the actions have {band.shape[1]} bands, the gains "
                                    f"{self.gains_db.shape[2]}")
            total = band[:, None, None, :] + self.gains_db[None]  # (A, L, N, B)
            ok = np.isfinite(total)
            e = np.where(ok, 10.0 ** (np.where(ok, total, 0.0) / 10.0), 0.0).sum(axis=-1)
            with np.errstate(divide="ignore"):
                out = 10.0 * np.log10(e)
            known = np.isfinite(self.max_db)[None] & ok.any(axis=-1)
            return np.where(known, out, np.nan)
        s = np.array([a.source_db for a in actions], dtype=np.float64)
        return s[:, None, None] + (self.max_db[None] - LABEL_REF_DB)

    def level_unit(self, actions: Sequence[Action]) -> str:
        """``dB(A)`` (:meth:`spectral`) or ``dB`` (the paper's linear arithmetic)."""
        return "dB(A)" if self.spectral(actions) else "dB"

    def with_listeners(self, listeners: Sequence[Listener]) -> NoiseField:
        """The same values with other weights/limits (as many listeners, in the same places)."""
        return NoiseField(self.max_db, tuple(listeners), self.source, self.gains_db)


def field_from_rasters(graph: PlanGraph, listeners: Sequence[Listener], rasters: Sequence[np.ndarray],
                       source: str, gain_rasters: Sequence[np.ndarray] | None = None) -> NoiseField:
    """A noise field read off (R, C) rasters of ``max_db`` (one per listener) at the nodes' cells.

    Parameters
    ----------
    graph : the planning graph
    listeners : L listeners
    rasters : L arrays (R, C) of max_db over the grid, dB; NaN where unknown (e.g. ``LevelMap.raster``)
    source : the field's source name
    gain_rasters : L arrays (R, C, B) of octave gains, dB (``LevelMap.gain_raster``), or None
    """
    if len(rasters) != len(listeners):
        raise PlanningError(f"noise field {source}: {len(rasters)} rasters for {len(listeners)} listeners")
    r, c = graph.cells[:, 0], graph.cells[:, 1]
    out = []
    for k, ras in enumerate(rasters):
        ras = np.asarray(ras, dtype=np.float64)
        if ras.shape != graph.grid.shape:
            raise PlanningError(f"noise field {source}: raster {k} has shape {ras.shape}, the grid "
                                f"{graph.grid.shape}")
        out.append(ras[r, c])
    gains = None
    if gain_rasters is not None:
        if len(gain_rasters) != len(listeners):
            raise PlanningError(f"noise field {source}: {len(gain_rasters)} gain rasters for {len(listeners)} listeners")
        gains = np.stack([np.asarray(g, dtype=np.float64)[r, c] for g in gain_rasters])
    return NoiseField(np.array(out).reshape(len(listeners), graph.n_nodes), tuple(listeners), source, gains)


def distance_field(graph: PlanGraph, listeners: Sequence[Listener], n_bands: int = 0) -> NoiseField:
    """The distance heuristic ``120 - 20 log10(r)`` (r: horizontal node -> listener distance, >= 0.1 m); with
    ``n_bands`` > 0 also the free-field gains ``-20 log10 r`` in every band (the dB(A) planner's distance law)."""
    from anavi.models.baselines import MIN_DISTANCE_M, heuristic_db  # lazily: it imports torch

    r = np.array([np.hypot(*(graph.xy - li.xy).T) for li in listeners]).reshape(len(listeners), graph.n_nodes)
    gains = None
    if n_bands > 0:
        gains = np.repeat((-20.0 * np.log10(np.maximum(r, MIN_DISTANCE_M)))[..., None], n_bands, axis=-1)
    return NoiseField(heuristic_db(r), tuple(listeners), "distance", gains)


@dataclass(frozen=True, eq=False)
class EdgeCosts:
    """Per-edge cost of a query and the action that achieves it.

    Attributes
    ----------
    cost : (E,) float64 cost of each edge with its best allowed action, s (inf: edge removed)
    action : (E,) int64 index of that action (-1 on removed edges)
    heuristic_per_m : A* heuristic per metre of straight-line distance: the cheapest cost per metre of
        any edge, at least ``1 / top speed`` (times the tie-break scale with an infinite-weight listener)
    node_ok : (N,) bool, some action is allowed at the node
    landmarks : (K, N) float64 cheapest cost from K landmark nodes to every node under ``cost``, filled on
        first use by :func:`anavi.planning.search.astar` (the ALT heuristic; inf: unreachable)
    """

    cost: np.ndarray
    action: np.ndarray
    heuristic_per_m: float
    node_ok: np.ndarray
    landmarks: list = field(default_factory=list, repr=False)


def edge_costs(graph: PlanGraph, field: NoiseField, actions: Sequence[Action], noise_lambda: float,
               ref_db: float = EXPOSURE_REF_DB) -> EdgeCosts:
    """The cost of every edge (see the module docstring).

    Parameters
    ----------
    graph : planning graph (N nodes, E edges)
    field : max_db of the listeners at the nodes, with the listeners' weights and limits
    actions : the robot's actions
    noise_lambda : lambda >= 0
    ref_db : reference level of the exposure, dB
    """
    from anavi.planning.presets import check_lambda

    actions = check_actions(actions)
    lam = check_lambda(noise_lambda)
    if field.max_db.shape[1] != graph.n_nodes:
        raise PlanningError(f"noise field {field.source} has {field.max_db.shape[1]} nodes, the graph "
                            f"{graph.n_nodes}")
    w = np.array([li.weight for li in field.listeners], dtype=np.float64)
    limit = np.array([np.inf if li.limit_db is None else li.limit_db for li in field.listeners])
    inf_w = np.isinf(w)
    level = field.levels(actions)  # (A, L, N)
    known = np.isfinite(field.max_db).all(axis=0)  # (N,)
    with np.errstate(invalid="ignore"):
        ok = (level <= limit[None, :, None]).all(axis=1) & known[None]  # (A, N)
    q = np.where(np.isfinite(level), 10.0 ** ((level - ref_db) / 10.0), 0.0)
    q_fin = np.einsum("l,aln->an", np.where(inf_w, 0.0, w), q)
    q_inf = q[:, inf_w].sum(axis=1)  # (A, N)
    u, v = graph.edges[:, 0], graph.edges[:, 1]
    speed = np.array([a.speed_m_s for a in actions])
    dt = graph.length_m[None, :] / speed[:, None]  # (A, E)
    finite = dt + lam * dt * (q_fin[:, u] + q_fin[:, v]) / 2
    if inf_w.any():
        cost = dt * (q_inf[:, u] + q_inf[:, v]) / 2 + TIE_BREAK * finite
        h = TIE_BREAK / speed.max()
    else:
        cost = finite
        h = 1.0 / speed.max()
    cost = np.where(ok[:, u] & ok[:, v], cost, np.inf)
    if len(actions) and cost.shape[1]:
        best = np.argmin(cost, axis=0)
        c = cost[best, np.arange(cost.shape[1])]
    else:
        best, c = np.zeros(cost.shape[1], np.int64), np.full(cost.shape[1], np.inf)
    best = np.where(np.isfinite(c), best, -1)
    fin = np.isfinite(c) & (graph.length_m > 0)
    if fin.any():  # the cheapest cost per metre of any edge: still a lower bound, and tighter
        h = max(h, float((c[fin] / graph.length_m[fin]).min()) * (1 - 1e-12))
    return EdgeCosts(cost=c, action=best.astype(np.int64), heuristic_per_m=float(h), node_ok=ok.any(axis=0))


@dataclass(frozen=True)
class PathNoise:
    """What the listeners hear of a path (per listener, with the path's own actions).

    Attributes
    ----------
    exposure_db : (L,) sound exposure level, dB re (20 uPa)^2 s (-inf for a path of one node)
    leq_db : (L,) equivalent level over the path's duration, dB SPL
    peak_db : (L,) loudest level at the listener along the path, dB SPL
    source : the noise field that judged it
    """

    exposure_db: np.ndarray
    leq_db: np.ndarray
    peak_db: np.ndarray
    source: str


def judge(nodes: np.ndarray, action: np.ndarray, dt_s: np.ndarray, field: NoiseField,
          actions: Sequence[Action]) -> PathNoise:
    """Exposure, equivalent and peak level at each listener of a driven path.

    Parameters
    ----------
    nodes : (P,) node indices of the path
    action : (P-1,) action index of each segment
    dt_s : (P-1,) duration of each segment, s
    field : the judge (e.g. the simulator's field)
    actions : the actions ``action`` indexes
    """
    nodes, action, dt_s = np.asarray(nodes), np.asarray(action), np.asarray(dt_s, dtype=np.float64)
    n_l = len(field.listeners)
    if len(nodes) < 2:
        empty = np.full(n_l, -np.inf)
        return PathNoise(empty, empty.copy(), empty.copy(), field.source)
    level = field.levels(actions)  # (A, L, N)
    lu = level[action, :, nodes[:-1]]  # (P-1, L)
    lv = level[action, :, nodes[1:]]
    energy = (dt_s[:, None] * (10.0 ** (lu / 10.0) + 10.0 ** (lv / 10.0)) / 2).sum(axis=0)
    with np.errstate(divide="ignore"):
        exposure = 10.0 * np.log10(energy)
    total = float(dt_s.sum())
    leq = exposure - 10.0 * np.log10(total) if total > 0 else np.full(n_l, -np.inf)
    peak = np.maximum(lu, lv).max(axis=0)
    return PathNoise(exposure, leq, peak, field.source)
