"""A* search over the planning graph with the noise-aware cost of :mod:`anavi.planning.cost`.

The search is networkx's ``astar_path`` on :meth:`PlanGraph.networkx` with each edge weighing its cost
under the query (removed edges are hidden).  The heuristic is the straight-line distance to the goal
times the cheapest cost per metre of any edge of the query, ``h(x) = |x - x_goal| * min_e cost(e) /
length(e)``.  That rate is at least the time per metre at the top speed, ``1 / max(speed)`` (the
exposure term is >= 0), so ``h`` is at least the straight-line time at top speed; it is admissible and
consistent because every edge costs at least its length times the rate and edges are as long as the
straight line between their nodes, so A* returns a cheapest path.  With an infinite-weight listener
the time term is scaled by :data:`anavi.planning.cost.TIE_BREAK` and the rate with it.

Noise makes the cost per metre vary by orders of magnitude over a scene, so the straight-line bound
alone leaves A* exploring most of the graph.  The heuristic is therefore the larger of it and the ALT
bound (A*, landmarks and the triangle inequality; Goldberg & Harrelson 2005): with the cheapest costs
``d(L, .)`` from a few landmark nodes ``L`` under the same edge costs (computed once per set of edge
costs with scipy's Dijkstra and reused by every query on it), ``|d(L, goal) - d(L, x)|`` is a lower
bound of the cost from ``x`` to the goal by the triangle inequality of an undirected graph, and it is
consistent; the maximum of consistent heuristics is consistent.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import networkx as nx
import numpy as np
from scipy.sparse.csgraph import dijkstra

from anavi.planning.actions import Action, check_actions
from anavi.planning.cost import EXPOSURE_REF_DB, EdgeCosts, NoiseField, PathNoise, edge_costs, judge
from anavi.planning.graph import NoFeasiblePath, PlanGraph, PlanningError

#: Landmarks of the ALT heuristic (cheapest costs from them are computed once per query's edge costs).
LANDMARKS = 4


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """A path with an action per segment.

    Attributes
    ----------
    nodes : (P,) node indices, start first
    cells : (P, 2) (row, col) grid cell of each node
    xy : (P, 2) node positions, m
    action : (P-1,) action index of each segment (into ``actions``)
    actions : the robot's actions
    dt_s : (P-1,) duration of each segment, s
    cost : the path's cost under its query (s, or exposure units with an infinite-weight listener)
    noise_lambda : lambda of the query
    source : the noise field it was planned with
    """

    nodes: np.ndarray
    cells: np.ndarray
    xy: np.ndarray
    action: np.ndarray
    actions: tuple[Action, ...]
    dt_s: np.ndarray
    cost: float
    noise_lambda: float
    source: str

    @property
    def time_s(self) -> float:
        """Travel time, s."""
        return float(self.dt_s.sum())

    @property
    def length_m(self) -> float:
        """Path length, m."""
        return float(np.hypot(*np.diff(self.xy, axis=0).T).sum()) if len(self.xy) > 1 else 0.0

    @property
    def action_names(self) -> list[str]:
        """Action of each segment, by name."""
        return [self.actions[a].name for a in self.action]

    @property
    def speed_m_s(self) -> np.ndarray:
        """(P-1,) speed of each segment, m/s."""
        return np.array([self.actions[a].speed_m_s for a in self.action], dtype=np.float64)

    def action_shares(self) -> dict[str, float]:
        """Fraction of the path's time spent in each action."""
        t = self.time_s
        return {a.name: (float(self.dt_s[self.action == k].sum()) / t if t > 0 else 0.0)
                for k, a in enumerate(self.actions)}

    def judge(self, field: NoiseField) -> PathNoise:
        """What the listeners of ``field`` hear of this path (see :func:`anavi.planning.cost.judge`)."""
        return judge(self.nodes, self.action, self.dt_s, field, self.actions)


def landmark_nodes(graph: PlanGraph, k: int = LANDMARKS) -> np.ndarray:
    """``k`` landmarks spread over the graph: farthest-point sampling (straight-line distance) from the
    node farthest from the centroid, per component in proportion to its size (at least one each)."""
    out = []
    comps, sizes = np.unique(graph.component, return_counts=True)
    for c, n_c in zip(comps, sizes):
        nodes = np.flatnonzero(graph.component == c)
        m = max(1, round(k * n_c / graph.n_nodes)) if n_c > 1 else 1
        xy = graph.xy[nodes]
        pick = [int(np.argmax(((xy - xy.mean(axis=0)) ** 2).sum(axis=1)))]
        d = np.hypot(*(xy - xy[pick[0]]).T)
        for _ in range(min(m, len(nodes)) - 1):
            pick.append(int(np.argmax(d)))
            d = np.minimum(d, np.hypot(*(xy - xy[pick[-1]]).T))
        out += nodes[pick].tolist()
    return np.array(out, dtype=np.int64)


def heuristic(graph: PlanGraph, costs: EdgeCosts, goal: int) -> np.ndarray:
    """(N,) admissible, consistent estimate of the cost from every node to ``goal`` (module docstring):
    ``max(|x - x_goal| * heuristic_per_m, max_k |d(L_k, goal) - d(L_k, x)|)``."""
    h = np.hypot(*(graph.xy - graph.xy[goal]).T) * costs.heuristic_per_m
    if not costs.landmarks:
        costs.landmarks.append(dijkstra(graph.csr(costs.cost), directed=False, indices=landmark_nodes(graph)))
    d = costs.landmarks[0]  # (K, N)
    with np.errstate(invalid="ignore"):
        alt = np.abs(d[:, goal][:, None] - d)
    alt[~np.isfinite(alt)] = 0.0
    return np.maximum(h, alt.max(axis=0) * (1 - 1e-9))


def astar(graph: PlanGraph, costs: EdgeCosts, start: int, goal: int) -> list[int]:
    """Node sequence of a cheapest path under ``costs`` (networkx A*).

    Raises
    ------
    networkx.NetworkXNoPath
        When the edges left by the hard limits do not join start and goal.
    """
    w = costs.cost.tolist()
    h = heuristic(graph, costs, goal).tolist()

    def weight(u, v, d):
        c = w[d["e"]]
        return c if c != float("inf") else None

    return nx.astar_path(graph.networkx(), int(start), int(goal), heuristic=lambda a, b: h[a], weight=weight)


def path_from_nodes(graph: PlanGraph, costs: EdgeCosts, nodes: Sequence[int], actions: Sequence[Action],
                    noise_lambda: float, source: str) -> PlannedPath:
    """A :class:`PlannedPath` of a node sequence, with each segment's best action under ``costs``."""
    nodes = np.asarray(nodes, dtype=np.int64)
    g = graph.networkx()
    eid = np.array([g.edges[int(a), int(b)]["e"] for a, b in pairwise(nodes.tolist())], dtype=np.int64)
    act = costs.action[eid] if len(eid) else np.zeros(0, np.int64)
    speed = np.array([a.speed_m_s for a in actions])
    dt = graph.length_m[eid] / speed[act] if len(eid) else np.zeros(0)
    return PlannedPath(nodes=nodes, cells=graph.cells[nodes], xy=graph.xy[nodes], action=act,
                       actions=tuple(actions), dt_s=dt, cost=float(costs.cost[eid].sum()),
                       noise_lambda=float(noise_lambda), source=source)


def plan_path(graph: PlanGraph, field: NoiseField, actions: Sequence[Action], start_xy, goal_xy,
              noise_lambda: float, ref_db: float = EXPOSURE_REF_DB, costs: EdgeCosts | None = None
              ) -> PlannedPath:
    """The cheapest path from ``start_xy`` to ``goal_xy`` under travel time + lambda x exposure.

    Parameters
    ----------
    graph : planning graph of the scene
    field : max_db of the listeners (their weights and hard limits included)
    actions : the robot's actions
    start_xy, goal_xy : (x, y), m, on navigable cells of one component
    noise_lambda : lambda >= 0 (0: the fastest path)
    ref_db : reference level of the exposure, dB
    costs : edge costs computed before for the same field, actions, lambda and ref_db (reused)

    Raises
    ------
    PlanningError
        A point off the map, not navigable, or start and goal in different components.
    NoFeasiblePath
        The hard limits leave no path (the message names the limits and where they bite).
    """
    actions = check_actions(actions)
    s, g = graph.endpoints(start_xy, goal_xy)
    if costs is None:
        costs = edge_costs(graph, field, actions, noise_lambda, ref_db)
    for node, what in ((s, "start"), (g, "goal")):
        unknown = [k for k in range(len(field.listeners)) if not np.isfinite(field.max_db[k, node])]
        if unknown:
            x, y = graph.xy[node]
            raise PlanningError(f"{what} ({x:.2f}, {y:.2f}) lies outside the {field.source} noise map of listener "
                                f"{unknown[0]} (no value there: another component?)")
        if not costs.node_ok[node]:
            raise NoFeasiblePath(f"no feasible path: the {what} itself breaks {_limits_text(field, actions, node)}")
    try:
        nodes = astar(graph, costs, s, g)
    except nx.NetworkXNoPath:
        lim = [f"listener {k} <= {li.limit_db:g} dB" for k, li in enumerate(field.listeners) if li.limit_db is not None]
        raise NoFeasiblePath(
            "no feasible path: every route from start to goal passes a cell where even the quietest action "
            f"breaks the hard limits ({', '.join(lim) or 'none'}; cost source {field.source})"
        ) from None
    return path_from_nodes(graph, costs, nodes, actions, noise_lambda, field.source)


def _limits_text(field: NoiseField, actions: Sequence[Action], node: int) -> str:
    level = field.levels(actions)[:, :, node]  # (A, L)
    parts = []
    for k, li in enumerate(field.listeners):
        quiet = float(level[:, k].min())
        if li.limit_db is not None and quiet > li.limit_db:
            parts.append(f"listener {k}'s limit of {li.limit_db:g} dB (quietest action: {quiet:.1f} dB)")
    return "; ".join(parts) or "the hard limits"
