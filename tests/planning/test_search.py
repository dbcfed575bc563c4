"""The planner's search: shortest at lambda 0, quiet detours, hard limits, A* against Dijkstra, bad input."""

from __future__ import annotations

import math
from itertools import pairwise

import networkx as nx
import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from anavi.planning import (
    PRESETS,
    Listener,
    NoFeasiblePath,
    PlanningError,
    astar,
    build_graph,
    distance_field,
    edge_costs,
    field_from_rasters,
    get_preset,
    plan_path,
)
from tests.support.planning import ACTIONS, make_grid, two_route_scene

VMAX = max(a.speed_m_s for a in ACTIONS)


@pytest.mark.parametrize("lattice_m", [0.1, 0.2])
def test_lambda_zero_is_the_shortest_time_path(lattice_m):
    grid, max_db, lxy, start, goal = two_route_scene()
    g = build_graph(grid, lattice_m)
    f = field_from_rasters(g, [Listener(lxy, 1.0)], [max_db], "sim")
    p = plan_path(g, f, ACTIONS, start, goal, 0.0)
    s, t = g.endpoints(start, goal)
    shortest_m = nx.dijkstra_path_length(g.networkx(), s, t, weight=lambda u, v, d: g.length_m[d["e"]])
    assert p.time_s == pytest.approx(shortest_m / VMAX, rel=1e-9)
    assert p.length_m == pytest.approx(shortest_m, rel=1e-9)
    assert set(p.action_names) == {"fast"}
    assert 1 in set(g.room_of(p.nodes))  # the short route crosses the listener's room


def test_infinite_weight_listener_behind_a_wall_is_avoided():
    grid, max_db, lxy, start, goal = two_route_scene()
    g = build_graph(grid, 0.2)
    f = field_from_rasters(g, [Listener(lxy, math.inf)], [max_db], "sim")
    for lam in (0.0, 1.0):  # its exposure comes first, whatever lambda is
        p = plan_path(g, f, ACTIONS, start, goal, lam)
        assert 1 not in set(g.room_of(p.nodes)), "the path entered the listener's room"
        assert set(p.action_names) == {"slow"}  # the slowest action is the quietest in energy per metre
        # and it is quieter at the listener than the shortest path
        short = plan_path(g, f.with_listeners([Listener(lxy, 1.0)]), ACTIONS, start, goal, 0.0)
        assert p.judge(f).exposure_db[0] < short.judge(f).exposure_db[0] - 10


def test_room_is_crossed_when_no_detour_exists():
    grid, max_db, lxy, start, goal = two_route_scene()
    nav = grid.navigable.copy()
    nav[:20, 40:60] = False  # block the southern detour
    g2 = make_grid(nav, grid.room_id)
    g = build_graph(g2, 0.2)
    f = field_from_rasters(g, [Listener(lxy, math.inf)], [max_db], "sim")
    p = plan_path(g, f, ACTIONS, start, goal, 1.0)
    assert 1 in set(g.room_of(p.nodes))
    assert set(p.action_names) == {"slow"}


def test_lambda_trades_time_for_exposure():
    grid, max_db, lxy, start, goal = two_route_scene()
    g = build_graph(grid, 0.2)
    f = field_from_rasters(g, [Listener(lxy, 1.0)], [max_db], "sim")
    times, exposures = [], []
    for lam in (0.0, 0.01, 0.1, 1.0, 10.0, 100.0):
        p = plan_path(g, f, ACTIONS, start, goal, lam)
        times.append(p.time_s)
        exposures.append(p.judge(f).exposure_db[0])
    assert all(b >= a - 1e-9 for a, b in pairwise(times))
    assert all(b <= a + 1e-9 for a, b in pairwise(exposures))
    assert exposures[-1] < exposures[0] - 10


def _weight(costs):
    w = costs.cost

    def fn(u, v, d):
        c = w[d["e"]]
        return None if math.isinf(c) else c

    return fn


@pytest.mark.parametrize("seed", range(6))
def test_astar_agrees_with_dijkstra(seed):
    rng = np.random.default_rng(seed)
    nav = rng.random((14, 18)) > 0.25
    grid = make_grid(nav)
    g = build_graph(grid, 0.1 if seed % 2 else 0.2)
    big = np.flatnonzero(g.component == np.bincount(g.component).argmax())
    listeners = [Listener(tuple(g.xy[rng.choice(big)] + 0.01), float(rng.uniform(0, 3))) for _ in range(2)]
    listeners.append(Listener(tuple(g.xy[rng.choice(big)]), 1.0, float(rng.uniform(40, 60))))
    f = field_from_rasters(g, listeners, [rng.uniform(60, 100, grid.shape) for _ in listeners], "random")
    lam = float(rng.choice([0.0, 0.05, 1.0, 20.0]))
    costs = edge_costs(g, f, ACTIONS, lam)
    mat = dijkstra(g.csr(costs.cost), directed=False)
    G = g.networkx()
    for _ in range(8):
        s, t = (int(v) for v in rng.choice(big, 2, replace=False))
        try:
            d_nx = nx.dijkstra_path_length(G, s, t, weight=_weight(costs))
        except nx.NetworkXNoPath:
            assert math.isinf(mat[s, t])
            with pytest.raises(nx.NetworkXNoPath):
                astar(g, costs, s, t)
            continue
        path = astar(g, costs, s, t)
        cost = sum(costs.cost[G.edges[a, b]["e"]] for a, b in pairwise(path))
        assert cost == pytest.approx(d_nx, rel=1e-9)
        assert cost == pytest.approx(mat[s, t], rel=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_hard_limits_hold_or_no_feasible_path(seed):
    rng = np.random.default_rng(100 + seed)
    grid, max_db, lxy, start, goal = two_route_scene()
    g = build_graph(grid, 0.2)
    noisy = max_db + rng.normal(0, 3, max_db.shape)
    n_feasible = n_infeasible = 0
    for limit in np.linspace(10, 55, 10):
        li = Listener(lxy, float(rng.uniform(0.1, 2)), float(limit))
        f = field_from_rasters(g, [li], [noisy], "sim")
        lam = float(rng.choice([0.0, 0.3, 3.0]))
        try:
            p = plan_path(g, f, ACTIONS, start, goal, lam)
        except NoFeasiblePath as err:
            assert "no feasible path" in str(err)
            n_infeasible += 1
            # really none: the cells where the slowest action keeps to the limit do not join start and goal
            costs = edge_costs(g, f, ACTIONS, lam)
            s, t = g.endpoints(start, goal)
            mat = dijkstra(g.csr(np.where(np.isfinite(costs.cost), 1.0, np.inf)), directed=False, indices=s)
            assert math.isinf(mat[t]) or not costs.node_ok[s] or not costs.node_ok[t]
            continue
        n_feasible += 1
        assert p.judge(f).peak_db[0] <= limit + 1e-9
    assert n_feasible and n_infeasible


def test_no_feasible_path_names_the_limit():
    grid, max_db, lxy, start, goal = two_route_scene()
    g = build_graph(grid, 0.2)
    f = field_from_rasters(g, [Listener(lxy, 1.0, 5.0)], [max_db], "sim")
    with pytest.raises(NoFeasiblePath, match=r"start itself breaks listener 0's limit of 5 dB"):
        plan_path(g, f, ACTIONS, start, goal, 1.0)
    # start and goal quiet enough, but both routes loud: 75 dB outside -> slow 17 dB; room 95 dB -> slow 37 dB
    lim = np.where(grid.room_id == 1, 95.0, 75.0)
    lim[:20, :] = 95.0  # make the southern detour as loud as the room
    f = field_from_rasters(g, [Listener(lxy, 1.0, 30.0)], [lim], "sim")
    with pytest.raises(NoFeasiblePath, match="every route from start to goal"):
        plan_path(g, f, ACTIONS, start, goal, 1.0)


def test_bad_input():
    grid, _, lxy, start, goal = two_route_scene()
    g = build_graph(grid, 0.2)
    f = distance_field(g, [Listener(lxy)])
    with pytest.raises(PlanningError, match="lambda must be finite and >= 0"):
        plan_path(g, f, ACTIONS, start, goal, -1.0)
    with pytest.raises(PlanningError, match="lambda must be finite"):
        plan_path(g, f, ACTIONS, start, goal, math.inf)
    with pytest.raises(PlanningError, match="weight must be >= 0"):
        Listener(lxy, -0.5)
    with pytest.raises(PlanningError, match="weight must be >= 0"):
        Listener(lxy, float("nan"))
    with pytest.raises(PlanningError, match="unknown preset 'nap'"):
        get_preset("nap")
    with pytest.raises(PlanningError, match="not navigable"):
        plan_path(g, f, ACTIONS, (5.0, 3.5), goal, 1.0)
    from anavi.planning import check_listeners

    with pytest.raises(PlanningError, match=r"listener 0 at \(50.00, 1.00\) lies outside the map"):
        check_listeners(grid, [Listener((50.0, 1.0))])


def test_presets_match_config():
    from typing import get_args

    from anavi.config import PlanParams

    names = set(get_args(get_args(PlanParams.model_fields["preset"].annotation)[0]))
    assert names == set(PRESETS)
    assert PRESETS["empty_home"].noise_lambda == 0 and PRESETS["empty_home"].limit_db is None
    assert PRESETS["sleeping"].limit_db < PRESETS["video_call"].limit_db
