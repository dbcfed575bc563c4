"""Pictures of plans: the bird's-eye noise map with the shortest and the quiet paths (the paper's
Figure 8), and the Pareto curve of travel time against exposure over lambda."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from anavi.planning.cost import Listener, NoiseField
from anavi.planning.graph import PlanGraph
from anavi.planning.search import PlannedPath
from anavi.plotting import new_figure, png_bytes, serialised, series_style, set_title

#: Line colour of each path name (others: :func:`anavi.plotting.series_style`).
PATH_COLOURS = {"shortest": "#ffffff", "quiet": "#00e676", "simulator": "#2ca02c", "anp": "#1f77b4", "distance": "#ff7f0e"}
#: Line width of the slowest, second slowest, ... action (slower: thicker; the rest: the last width).
ACTION_WIDTH = (4.0, 2.6, 1.5)


def grid_walls(grid) -> np.ndarray:
    """(S, 2, 2) wall segments (x, y in m) of a navigability grid's floor plan: the cell edges between floor and no
    floor (the outer walls) and between two rooms (``room_id``; interior walls, doorways included).

    The ``plan`` stage reads only the grids of ``data/poses``, not the meshes; pass mesh walls
    (:func:`anavi.scenes.pose_preview.wall_segments`) to :func:`plan_figure` where a mesh is at hand.
    """
    floor = grid.has_floor
    rid = np.where(floor, grid.room_id, -2)
    cs, (ox, oy) = grid.cell_size_m, grid.origin_xy
    segs = []
    # vertical edges between columns c and c+1, horizontal ones between rows r and r+1
    dv = (floor[:, 1:] != floor[:, :-1]) | ((rid[:, 1:] != rid[:, :-1]) & (rid[:, 1:] >= 0) & (rid[:, :-1] >= 0))
    r, c = np.nonzero(dv)
    x = ox + (c + 0.5) * cs
    segs += [np.stack([np.stack([x, oy + (r - 0.5) * cs], -1), np.stack([x, oy + (r + 0.5) * cs], -1)], 1)]
    dh = (floor[1:, :] != floor[:-1, :]) | ((rid[1:, :] != rid[:-1, :]) & (rid[1:, :] >= 0) & (rid[:-1, :] >= 0))
    r, c = np.nonzero(dh)
    y = oy + (r + 0.5) * cs
    segs += [np.stack([np.stack([ox + (c - 0.5) * cs, y], -1), np.stack([ox + (c + 0.5) * cs, y], -1)], 1)]
    out = np.concatenate(segs) if segs else np.zeros((0, 2, 2))
    return out.reshape(-1, 2, 2).astype(np.float64)


def node_raster(graph: PlanGraph, values: np.ndarray) -> np.ndarray:
    """(R, C) raster of per-node values (N,) painted over every grid cell of each node; NaN elsewhere."""
    out = np.full(graph.grid.shape, np.nan)
    nav = graph.node_of >= 0
    out[nav] = np.asarray(values, dtype=np.float64)[graph.node_of[nav]]
    return out


def listener_level_raster(graph: PlanGraph, field: NoiseField, action) -> np.ndarray:
    """(R, C) level at the listeners when the robot at each cell does ``action``: dB(A) when the field and the
    action are spectral (:meth:`~anavi.planning.cost.NoiseField.spectral`), else the paper's linear dB.

    With several listeners their levels are energy-summed: ``10 log10(sum_i 10^(L_i / 10))``.
    """
    level = field.levels([action])[0]  # (L, N)
    with np.errstate(divide="ignore", invalid="ignore"):
        total = 10.0 * np.log10(np.sum(10.0 ** (level / 10.0), axis=0))
    return node_raster(graph, total)


@serialised
def plan_figure(graph: PlanGraph, level_raster: np.ndarray, paths: Mapping[str, PlannedPath],
                listeners: Sequence[Listener], title: str = "", level_label: str = "level at the listener (dB)",
                labels: Mapping[str, str] | None = None, walls: np.ndarray | None = None):
    """The bird's-eye picture of a query.

    Parameters
    ----------
    graph : planning graph (its grid gives the extent, floor and walls)
    level_raster : (R, C) dB beneath the paths (e.g. :func:`listener_level_raster`), NaN off the map
    paths : name -> path, drawn in order (``shortest`` white, dashed); segment width shows the action
        (slower: thicker)
    listeners : drawn as stars with their weights
    title : figure title
    level_label : colour bar label
    labels : legend text per path name (default: the name, time and peak are up to the caller)
    walls : (S, 2, 2) wall segments, m (default: :func:`grid_walls` of the graph's grid)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    grid = graph.grid
    ext = grid.extent()
    aspect = (ext[3] - ext[2]) / max(ext[1] - ext[0], 1e-9)
    width = 13.0 if aspect < 0.5 else 9.0
    fig, ax = plt.subplots(figsize=(width, max(4.0, min(10.0, 0.85 * width * aspect + 2.2))))
    base = np.where(grid.has_floor, np.where(grid.navigable, 0.75, 0.45), 1.0)
    ax.imshow(base, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    ras = np.ma.masked_invalid(level_raster)
    im = ax.imshow(ras, origin="lower", extent=ext, cmap="magma", interpolation="nearest", alpha=0.9)
    fig.colorbar(im, ax=ax, shrink=0.8, label=level_label)
    what = "walls (floor plan: outline and room boundaries)" if walls is None else "walls (mesh at mid robot height)"
    walls = grid_walls(grid) if walls is None else np.asarray(walls, dtype=np.float64)
    if len(walls):
        ax.add_collection(LineCollection(walls, colors="#111111", linewidths=0.9, zorder=2))
        ax.plot([], [], color="#111111", lw=0.9, label=what)
    labels = dict(labels or {})
    for k, (name, path) in enumerate(paths.items()):
        colour = PATH_COLOURS.get(name, series_style(k)["color"])
        if len(path.xy) < 2:
            continue
        segs = np.stack([path.xy[:-1], path.xy[1:]], axis=1)
        order = np.argsort([a.speed_m_s for a in path.actions])  # slowest first -> thickest
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        widths = [ACTION_WIDTH[min(int(rank[a]), len(ACTION_WIDTH) - 1)] for a in path.action]
        if name == "shortest":
            ax.add_collection(LineCollection(segs, colors="black", linewidths=np.array(widths) + 1.5, zorder=3))
            lc = LineCollection(segs, colors=colour, linewidths=widths, linestyles="--", zorder=3)
        else:
            lc = LineCollection(segs, colors=colour, linewidths=widths, zorder=4)
        ax.add_collection(lc)
        ax.plot([], [], color=colour if name != "shortest" else "black", lw=2.5,
                ls="--" if name == "shortest" else "-", label=labels.get(name, name))
    first = next(iter(paths.values()), None)
    if first is not None and len(first.xy):
        ax.plot(*first.xy[0], marker="o", ms=9, mfc="#2ca02c", mec="black", zorder=5, ls="none", label="start")
        ax.plot(*first.xy[-1], marker="s", ms=9, mfc="#d62728", mec="black", zorder=5, ls="none", label="goal")
    for i, li in enumerate(listeners):
        ax.plot(*li.xy, marker="*", ms=18, mfc="#00e5ff", mec="black", zorder=6, ls="none",
                label="listener" if i == 0 else None)
        w = "inf" if np.isinf(li.weight) else f"{li.weight:g}"
        lim = f", <= {li.limit_db:g} dB" if li.limit_db is not None else ""
        ax.annotate(f"{li.name or i} (w {w}{lim})", li.xy, xytext=(6, 6), textcoords="offset points",
                    fontsize=8, color="black", bbox={"boxstyle": "round", "fc": "white", "alpha": 0.8}, zorder=7)
    if first is not None and first.actions:
        speeds = sorted(first.actions, key=lambda a: -a.speed_m_s)
        note = "line width: " + ", ".join(f"{a.name} {a.speed_m_s:g} m/s" for a in reversed(speeds)) + \
            " (thicker = slower)"
        ax.text(0.01, 0.01, note, transform=ax.transAxes, fontsize=7, va="bottom",
                bbox={"fc": "white", "alpha": 0.8, "lw": 0})
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    set_title(ax, title, fontsize=9)
    h_in = ax.get_position().height * fig.get_figheight()  # below the x label: 0.55 in under the axes
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.55 / h_in), ncol=2, framealpha=0.9)
    return fig


def plan_png(*args, **kwargs) -> bytes:
    """PNG bytes of :func:`plan_figure` (same arguments)."""
    return png_bytes(plan_figure(*args, **kwargs))


def _spread_labels(ax, fig, items, min_px: float = 14.0) -> None:
    """Annotate ``(x, y, text, colour)`` points, leaving out a label that would sit within ``min_px`` pixels of
    one already placed (the small-lambda points crowd at the origin)."""
    fig.canvas.draw()  # the axis limits and the transform are final now
    placed: list[np.ndarray] = []
    for x, y, text, colour in items:
        xy = ax.transData.transform((x, y))
        if any(np.hypot(*(xy - q)) < min_px for q in placed):
            continue
        placed.append(xy)
        ax.annotate(text, (x, y), fontsize=7, xytext=(4, 4), textcoords="offset points", color=colour)


@serialised
def pareto_figure(points: Sequence[Mapping], main_lambda: float | None = None, title: str = ""):
    """Mean time overhead against mean exposure change, one curve per cost source over lambda.

    Lambda labels are drawn at the points where they do not overlap (from the largest lambda down); the
    stage's lambda is circled and always labelled.

    Parameters
    ----------
    points : rows with ``source``, ``noise_lambda``, ``time_overhead_pct``, ``d_exposure_db`` (means over
        triples, judged by the simulator) and optionally ``d_peak_db``
    main_lambda : lambda of the stage's quiet paths (circled)
    title : figure title

    Returns
    -------
    matplotlib Figure (one axes, one line per cost source)
    """
    fig = new_figure((8.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    sources = list(dict.fromkeys(p["source"] for p in points))
    items, main_items = [], []
    for k, src in enumerate(sources):
        pts = sorted((p for p in points if p["source"] == src), key=lambda p: p["noise_lambda"])
        x = [p["time_overhead_pct"] for p in pts]
        y = [p["d_exposure_db"] for p in pts]
        style = series_style(k)
        colour = PATH_COLOURS.get(src, style["color"])
        ax.plot(x, y, marker=style["marker"], ms=5, color=colour, label=f"{src} cost")
        for p in reversed(pts):
            item = (p["time_overhead_pct"], p["d_exposure_db"], f"\u03bb={p['noise_lambda']:g}", colour)
            if main_lambda is not None and np.isclose(p["noise_lambda"], main_lambda):
                ax.plot(p["time_overhead_pct"], p["d_exposure_db"], marker="o", ms=13, mfc="none", mec=colour)
                main_items.append(item)
            else:
                items.append(item)
    ax.axhline(0, color="k", lw=0.8)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("travel time overhead vs shortest path (%, mean over triples)")
    ax.set_ylabel("exposure change vs shortest path (dB, simulator judge)")
    set_title(ax, title or "Pareto curve over lambda (labels: lambda; circled: the stage's lambda)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="cost source", title_fontsize=8)
    _spread_labels(ax, fig, main_items + items)
    return fig


def pareto_png(*args, **kwargs) -> bytes:
    """PNG bytes of :func:`pareto_figure` (same arguments)."""
    return png_bytes(pareto_figure(*args, **kwargs))
