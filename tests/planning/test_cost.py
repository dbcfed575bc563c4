"""Cost and judge in closed form; action levels from params and from the recordings' profiles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anavi.config import PlanParams
from anavi.planning import (
    Action,
    Listener,
    PlanningError,
    actions_from_params,
    actions_from_profiles,
    build_graph,
    distance_field,
    edge_costs,
    field_from_rasters,
    plan_path,
)
from tests.support.planning import ACTIONS, make_grid


def corridor(length_cells: int = 52):
    nav = np.zeros((5, length_cells), dtype=bool)
    nav[2, 1:-1] = True
    return make_grid(nav)


def test_exposure_and_peak_in_closed_form():
    # a straight 0.1 m-grid corridor at a constant 90 dB label: every segment heard at S + 90 - 120
    grid = corridor()
    g = build_graph(grid, 0.1)
    f = field_from_rasters(g, [Listener((2.0, 1.0))], [np.full(grid.shape, 90.0)], "const")
    start, goal = (0.15, 0.25), (5.05, 0.25)
    for lam, name in ((0.0, "fast"), (1000.0, "slow")):
        p = plan_path(g, f, ACTIONS, start, goal, lam)
        a = next(a for a in ACTIONS if a.name == name)
        assert set(p.action_names) == {name}
        assert p.length_m == pytest.approx(4.9)
        assert p.time_s == pytest.approx(4.9 / a.speed_m_s)
        level = a.source_db + 90.0 - 120.0
        n = p.judge(f)
        assert n.peak_db[0] == pytest.approx(level)
        assert n.leq_db[0] == pytest.approx(level)
        assert n.exposure_db[0] == pytest.approx(level + 10 * math.log10(p.time_s))


def test_edge_cost_formula():
    grid = corridor(6)
    g = build_graph(grid, 0.1)
    m = np.full(grid.shape, 80.0)
    m[2, 2] = 90.0
    li = [Listener((0.3, 0.25), 2.0), Listener((0.1, 0.25), 0.5)]
    f = field_from_rasters(g, li, [m, m - 10], "t")
    lam, ref = 0.7, 30.0
    c = edge_costs(g, f, ACTIONS, lam, ref)
    e = int(np.flatnonzero((g.cells[g.edges[:, 0], 1] == 1) & (g.cells[g.edges[:, 1], 1] == 2))[0])
    best = []
    for a in ACTIONS:
        dt = 0.1 / a.speed_m_s
        q = [(10 ** ((a.source_db + mu - 120 - ref) / 10) + 10 ** ((a.source_db + mv - 120 - ref) / 10)) / 2
             for mu, mv in ((80.0, 90.0), (70.0, 80.0))]
        best.append(dt + lam * dt * (2.0 * q[0] + 0.5 * q[1]))
    assert c.cost[e] == pytest.approx(min(best))
    assert c.action[e] == int(np.argmin(best))
    # the A* rate: the cheapest cost per metre of any edge, never below the time per metre at top speed
    assert c.heuristic_per_m == pytest.approx((c.cost / g.length_m).min())
    assert c.heuristic_per_m >= 1.0


def test_distance_field_is_the_heuristic():
    grid = corridor()
    g = build_graph(grid, 0.2)
    f = distance_field(g, [Listener((0.05, 0.25))])
    r = np.hypot(*(g.xy - (0.05, 0.25)).T)
    assert np.allclose(f.max_db[0], 120 - 20 * np.log10(np.maximum(r, 0.1)))


def test_unknown_cells_are_never_entered():
    grid = corridor()
    g = build_graph(grid, 0.1)
    m = np.full(grid.shape, 80.0)
    m[2, 30] = np.nan  # a hole in the map cuts the corridor
    f = field_from_rasters(g, [Listener((1.0, 0.25))], [m], "holey")
    with pytest.raises(PlanningError, match="no feasible path"):
        plan_path(g, f, ACTIONS, (0.15, 0.25), (5.05, 0.25), 1.0)
    with pytest.raises(PlanningError, match="lies outside the holey noise map"):
        plan_path(g, f, ACTIONS, (3.05, 0.25), (5.05, 0.25), 1.0)


def test_actions_from_params_and_profiles(tmp_path):
    defaults = actions_from_params(PlanParams().actions)
    assert [a.name for a in defaults] == ["slow", "normal", "fast"]
    path = tmp_path / "action_profiles.csv"
    path.write_text(
        "robot,action,speed,velocity_m_s,level_unit,n,laeq_db\n"
        "stretch,forward,fast,1.0,dB SPL,3,80.0\n"
        "stretch,turn,fast,,dB SPL,2,70.0\n"
        "stretch,forward,slow,0.2,dBFS,2,-20.0\n"
        "go2,running,fast,2.0,dB SPL,1,98.0\n"
    )
    actions, origin = actions_from_profiles(path, "Stretch", defaults)
    fast = next(a for a in actions if a.name == "fast")
    assert fast.source_db == pytest.approx(10 * math.log10((10**8 + 10**7) / 2))  # energy mean of 80 and 70
    assert fast.speed_m_s == 1.0
    assert origin == {"slow": "params", "normal": "params", "fast": "recordings"}  # dBFS is never used
    bad = tmp_path / "bad.csv"
    bad.write_text("robot,action,laeq_db\nstretch,fast,70\n")
    with pytest.raises(PlanningError, match="lack column 'speed'"):
        actions_from_profiles(bad, "stretch", defaults)
    bad.write_text("robot,action,speed,laeq_db\nstretch,forward,fast,loud\n")
    with pytest.raises(PlanningError, match="row 1: laeq_db 'loud' is not a finite number"):
        actions_from_profiles(bad, "stretch", defaults)


def test_bad_actions():
    with pytest.raises(PlanningError, match="speed_m_s must be finite and > 0"):
        Action("stop", 0.0, 50.0)
    from anavi.planning import check_actions

    with pytest.raises(PlanningError, match="unique"):
        check_actions([Action("a", 1.0, 50.0), Action("a", 2.0, 60.0)])
