"""The planning graph: the grid's own graph at stride 1, connectivity kept when coarsened, snapping errors."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from anavi.planning import PlanningError, build_graph
from anavi.scenes.navigability import nav_graph
from tests.support.planning import make_grid, two_route_scene


def test_stride_one_is_the_grid_graph():
    grid = two_route_scene()[0]
    g = build_graph(grid, 0.1)
    fine, node_of = nav_graph(grid, 0.2)
    assert g.n_nodes == fine.shape[0] == grid.navigable.sum()
    assert g.n_edges == fine.nnz // 2
    # same cells, same edge set, same lengths
    assert np.array_equal(g.node_of, node_of)
    assert abs(g.csr() - fine).max() < 1e-12


@pytest.mark.parametrize("lattice_m", [0.2, 0.3, 0.5])
def test_coarse_graph_keeps_components_and_narrow_doors(lattice_m):
    # two rooms joined by a doorway one cell wide at an odd row: a plain sub-sampled lattice would cut it
    nav = np.zeros((31, 41), dtype=bool)
    nav[1:30, 1:20] = True
    nav[1:30, 21:40] = True
    nav[15, 20] = True  # the doorway
    nav[1:5, 36:40] = False
    nav[2:4, 37:39] = True  # an island: its own component
    grid = make_grid(nav)
    g = build_graph(grid, lattice_m)
    assert g.n_nodes < grid.navigable.sum()
    # node components agree with the grid's components, cell by cell
    comp_of_cell = g.component[g.node_of[grid.navigable]]
    grid_comp = grid.component[grid.navigable]
    pairs = set(zip(comp_of_cell.tolist(), grid_comp.tolist()))
    assert len(pairs) == len(set(grid_comp.tolist())) == len(set(comp_of_cell.tolist())) == 2
    s, t = g.endpoints((0.5, 0.5), (3.5, 2.5))  # left room -> right room through the door
    assert nx.has_path(g.networkx(), s, t)
    # every edge is at least as long as the straight line between its nodes (admissible heuristic)
    d = np.hypot(*(g.xy[g.edges[:, 0]] - g.xy[g.edges[:, 1]]).T)
    assert np.allclose(g.length_m, d)
    assert g.length_m.min() > 0


def test_node_representatives_are_member_cells():
    grid = two_route_scene()[0]
    g = build_graph(grid, 0.2)
    r, c = g.cells.T
    assert grid.navigable[r, c].all()
    assert np.array_equal(g.node_of[r, c], np.arange(g.n_nodes))
    n_comp, _ = connected_components(g.csr(), directed=False)
    assert n_comp == grid.n_components


def test_lattice_must_be_a_multiple_of_the_cell():
    grid = two_route_scene()[0]
    with pytest.raises(PlanningError, match="whole multiple"):
        build_graph(grid, 0.15)
    with pytest.raises(PlanningError, match="whole multiple"):
        build_graph(grid, 0.05)


def test_bad_points():
    grid, _, _, start, goal = two_route_scene()
    g = build_graph(grid, 0.2)
    with pytest.raises(PlanningError, match="start .* lies outside the navigability grid"):
        g.endpoints((-5.0, 1.0), goal)
    with pytest.raises(PlanningError, match=r"goal \(5.00, 3.50\) is not navigable"):
        g.endpoints(start, (5.0, 3.5))  # inside the central block
    with pytest.raises(PlanningError, match="finite"):
        g.endpoints((float("nan"), 1.0), goal)
    with pytest.raises(PlanningError, match="two numbers"):
        g.endpoints(("a", 1.0), goal)


def test_different_components():
    nav = np.zeros((20, 40), dtype=bool)
    nav[2:18, 2:18] = True
    nav[2:18, 22:38] = True
    g = build_graph(make_grid(nav), 0.2)
    with pytest.raises(PlanningError, match="different navigable components"):
        g.endpoints((1.0, 1.0), (3.0, 1.0))
