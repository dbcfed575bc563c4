"""The planning graph: a scene's navigability grid, coarsened into blocks, 8-connected.

The planner works on blocks of ``stride`` x ``stride`` grid cells (``stride = lattice_m / cell_size_m``;
``lattice_m`` 0.2 m on the 0.1 m grid of the embedded default merges four cells into one node and makes
every search about four times cheaper).  Within a block, the navigable cells that connect to each other
through the block form one node (a block cut by a wall gives two).  Two nodes are joined when some cell
of one is an 8-neighbour of some cell of the other and the floor step between them is at most
``max_step_m`` (the rule of :func:`anavi.scenes.navigability.nav_graph`).  So the coarse graph connects
exactly what the grid connects (a one-cell-wide doorway stays open), and with
``lattice_m == cell_size_m`` it *is* the grid's 8-connected graph.

Each node stands at its *representative cell*: the member cell nearest to the mean position of its
cells; noise values and rooms are those of that cell.  An edge is as long as the straight line between
the two representative cells, m (``lattice_m`` or ``lattice_m * sqrt(2)`` between full blocks), so the
Euclidean distance is a lower bound of every path's length (the A* heuristic stays admissible).  The
straight line between two representatives may cut within one block of an inflated obstacle corner.

A point (start, goal) plans from the node of its grid cell; the hop from the point to the node's
representative (at most ``(stride - 1) * cell_size_m * sqrt(2)``) is not part of a path's time or exposure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from anavi.scenes.navigability import NavGrid, nav_graph


class PlanningError(ValueError):
    """Bad planning input (points off the map, bad weights, unknown preset); the message names it."""


class NoFeasiblePath(PlanningError):
    """No path from start to goal respects the hard limits (or the lattice does not connect them)."""


@dataclass(frozen=True, eq=False)
class PlanGraph:
    """The coarse planning graph of one scene.

    Attributes
    ----------
    grid : the navigability grid it was built from
    stride : block edge in grid cells (>= 1)
    max_step_m : largest floor step between neighbouring cells, m
    cells : (N, 2) int64 (row, col) representative grid cell of each node
    xy : (N, 2) float64 centre of each node's representative cell, m
    edges : (E, 2) int64 node pairs (u < v), each undirected edge once
    length_m : (E,) float64 edge length (distance between the representatives), m
    component : (N,) int64 connected component of each node
    node_of : (R, C) int64 node of each navigable grid cell, -1 elsewhere
    """

    grid: NavGrid
    stride: int
    max_step_m: float
    cells: np.ndarray
    xy: np.ndarray
    edges: np.ndarray
    length_m: np.ndarray
    component: np.ndarray
    node_of: np.ndarray
    _nx: list = field(default_factory=list, repr=False)

    @property
    def n_nodes(self) -> int:
        return len(self.cells)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @property
    def lattice_m(self) -> float:
        """Block edge, m."""
        return self.stride * self.grid.cell_size_m

    def networkx(self) -> nx.Graph:
        """The graph as an undirected ``networkx.Graph`` (built once); edge attribute ``e`` = edge index."""
        if not self._nx:
            g = nx.Graph()
            g.add_nodes_from(range(self.n_nodes))
            g.add_edges_from((u, v, {"e": i}) for i, (u, v) in enumerate(self.edges.tolist()))
            self._nx.append(g)
        return self._nx[0]

    def csr(self, weight: np.ndarray | None = None) -> sp.csr_matrix:
        """(N, N) symmetric sparse matrix of edge weights (default: lengths, m); inf weights are left out."""
        w = self.length_m if weight is None else np.asarray(weight, dtype=np.float64)
        ok = np.isfinite(w)
        u, v = self.edges[ok, 0], self.edges[ok, 1]
        return sp.csr_matrix((np.concatenate([w[ok], w[ok]]), (np.concatenate([u, v]), np.concatenate([v, u]))),
                             shape=(self.n_nodes, self.n_nodes))

    def room_of(self, nodes) -> np.ndarray:
        """Room id of nodes (grid ``room_id`` of the representative cells; -1 outside rooms)."""
        c = self.cells[np.asarray(nodes, dtype=np.int64)]
        return self.grid.room_id[c[:, 0], c[:, 1]]

    # ------------------------------------------------------------------- points
    def snap(self, xy, what: str = "point") -> int:
        """The node a point plans from: the node of its grid cell.

        Parameters
        ----------
        xy : (x, y) of the point, m
        what : its name in error messages (``start``, ``goal``)

        Raises
        ------
        PlanningError
            When the point is not finite, lies outside the grid or on a cell that is not navigable.
        """
        x, y = _point(xy, what)
        r, c = (int(v) for v in self.grid.world_to_cell(x, y))
        if not bool(self.grid.in_bounds(r, c)):
            raise PlanningError(f"{what} ({x:.2f}, {y:.2f}) lies outside the navigability grid "
                                f"(x {_span(self.grid, 0)}, y {_span(self.grid, 1)})")
        if not self.grid.navigable[r, c]:
            raise PlanningError(f"{what} ({x:.2f}, {y:.2f}) is not navigable (grid cell row {r}, col {c})")
        return int(self.node_of[r, c])

    def endpoints(self, start_xy, goal_xy) -> tuple[int, int]:
        """(start, goal) nodes, checked to be connected.

        Raises
        ------
        PlanningError
            A point off the grid or not navigable, or start and goal in different components.
        """
        s, g = self.snap(start_xy, "start"), self.snap(goal_xy, "goal")
        if self.component[s] != self.component[g]:
            cs, cg = (int(self.grid.component[tuple(self.cells[n])]) for n in (s, g))
            raise PlanningError(f"start and goal lie in different navigable components ({cs} and {cg}): "
                                "no path joins them")
        return s, g


def _point(xy, what: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in xy)
    except (TypeError, ValueError):
        raise PlanningError(f"{what}: expected two numbers x, y, got {xy!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise PlanningError(f"{what}: coordinates must be finite, got ({x}, {y})")
    return x, y


def _span(grid: NavGrid, axis: int) -> str:
    e = grid.extent()
    return f"{e[2 * axis]:.2f}..{e[2 * axis + 1]:.2f}"


def lattice_stride(grid: NavGrid, lattice_m: float) -> int:
    """``lattice_m / cell_size_m`` as an integer >= 1.

    Raises
    ------
    PlanningError
        When ``lattice_m`` is not a positive whole multiple of the grid's cell size.
    """
    k = float(lattice_m) / grid.cell_size_m
    if not np.isfinite(k) or round(k) < 1 or abs(k - round(k)) > 1e-6:
        raise PlanningError(f"lattice_m = {lattice_m} must be a whole multiple (>= 1) of the grid's cell size "
                            f"{grid.cell_size_m:g} m")
    return round(k)


def build_graph(grid: NavGrid, lattice_m: float | None = None, max_step_m: float = 0.2) -> PlanGraph:
    """The planning graph of a navigability grid (see the module docstring).

    Parameters
    ----------
    grid : navigability grid of the scene
    lattice_m : block edge, m, a whole multiple of ``grid.cell_size_m`` (None: the grid's cell size)
    max_step_m : largest floor step between two neighbouring grid cells, m (``poses.max_step_m``)

    Returns
    -------
    PlanGraph
    """
    k = 1 if lattice_m is None else lattice_stride(grid, lattice_m)
    fine, fine_of = nav_graph(grid, max_step_m)  # (n, n) over navigable cells, row-major
    rows, cols = np.nonzero(grid.navigable)
    n = len(rows)
    up = sp.triu(fine, k=1).tocoo()
    fu, fv = up.row.astype(np.int64), up.col.astype(np.int64)
    block = (rows // k) * (-(-grid.shape[1] // k)) + cols // k
    inside = block[fu] == block[fv]
    # pieces: cells of one block joined through that block
    if n:
        within = sp.csr_matrix((np.ones(int(inside.sum())), (fu[inside], fv[inside])), shape=(n, n))
        _, piece = connected_components(within, directed=False)
    else:
        piece = np.zeros(0, np.int64)
    piece = piece.astype(np.int64)
    n_nodes = int(piece.max()) + 1 if n else 0
    # representative: the member cell nearest to the mean position of the piece's cells
    count = np.bincount(piece, minlength=n_nodes)
    mr = np.bincount(piece, rows, minlength=n_nodes) / np.maximum(count, 1)
    mc = np.bincount(piece, cols, minlength=n_nodes) / np.maximum(count, 1)
    d2 = (rows - mr[piece]) ** 2 + (cols - mc[piece]) ** 2
    order = np.lexsort((rows * grid.shape[1] + cols, d2, piece))
    first = np.unique(piece[order], return_index=True)[1]
    rep = order[first]
    cells = np.column_stack([rows[rep], cols[rep]]).astype(np.int64)
    x, y = grid.cell_to_world(cells[:, 0], cells[:, 1])
    xy = np.column_stack([x, y]) if n else np.zeros((0, 2))
    # edges: pieces with an 8-neighbour fine edge between them
    a, b = piece[fu[~inside]], piece[fv[~inside]]
    pairs = np.unique(np.column_stack([np.minimum(a, b), np.maximum(a, b)]), axis=0) if len(a) else \
        np.zeros((0, 2), np.int64)
    length = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T) if len(pairs) else np.zeros(0)
    node_of = np.full(grid.shape, -1, dtype=np.int64)
    node_of[rows, cols] = piece
    g = PlanGraph(grid=grid, stride=k, max_step_m=float(max_step_m), cells=cells, xy=xy,
                  edges=pairs.astype(np.int64), length_m=np.asarray(length, dtype=np.float64),
                  component=np.zeros(n_nodes, np.int64), node_of=node_of)
    del fine_of
    if n_nodes:
        _, comp = connected_components(g.csr(), directed=False)
        object.__setattr__(g, "component", comp.astype(np.int64))
    return g
