"""Bird's-eye preview of a scene's navigability grid and sampled robot/listener pairs.

One picture per scene for a person judging it: navigable cells of the largest component (light
green) and of other components (light orange), floor the robot cannot use (grey), no floor (white),
walls at mid robot height from the mesh (dark lines), rooms from the layout (outlines and labels) or
from the grid's ``room_id`` (boundaries), the circle centres (small crosses), and a few robot ->
listener pairs as arrows (robot dot, listener ring) coloured by line of sight.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import trimesh
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from anavi.plotting import serialised, set_title
from anavi.png import figure_png
from anavi.scenes.layout import SceneLayout
from anavi.scenes.navigability import NavGrid
from anavi.scenes.sampling import circle_centres
from anavi.semantics.mesh import SceneMesh

_CELL_COLOURS = ListedColormap(["#ffffff", "#b9b9b9", "#bfe6b0", "#f6cf99"])
_LOS, _NLOS = "#1f77b4", "#d62728"


def _pick_pairs(df: pd.DataFrame, n_pairs: int) -> pd.DataFrame:
    """Up to ``n_pairs`` rows, one per pose where possible, evenly spread over the table."""
    if n_pairs <= 0 or df.empty:
        return df.iloc[:0]
    firsts = df.drop_duplicates("pose_id")
    pool = firsts if len(firsts) >= n_pairs else df
    idx = np.unique(np.round(np.linspace(0, len(pool) - 1, min(n_pairs, len(pool)))).astype(int))
    return pool.iloc[idx]


def nice_length(span_m: float) -> float:
    """The longest of 0.5, 1, 2, 5, 10, ... m that fits in a fifth of ``span_m``."""
    nice = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0]
    fits = [v for v in nice if v <= span_m / 5]
    return fits[-1] if fits else nice[0]


def wall_segments(mesh: SceneMesh, z: float) -> np.ndarray:
    lines = trimesh.intersections.mesh_plane(mesh.to_trimesh(), plane_normal=[0, 0, 1], plane_origin=[0, 0, z])
    return np.asarray(lines)[:, :, :2] if len(lines) else np.zeros((0, 2, 2))


@serialised
def render_poses(
    grid: NavGrid,
    poses: pa.Table | pd.DataFrame,
    mesh: SceneMesh | None,
    layout: SceneLayout | None,
    n_pairs: int,
    ax=None,
    n_centres: int | None = None,
    title: str | None = None,
):
    """Draw the bird's-eye preview of one scene.

    Parameters
    ----------
    grid : the scene's navigability grid
    poses : its rows of :data:`anavi.schemas.POSES` (may be empty)
    mesh : the scene mesh, for walls at mid robot height (optional)
    layout : the floor plan, for room outlines and names (optional; else ``grid.room_id`` boundaries)
    n_pairs : number of robot -> listener arrows to draw
    ax : matplotlib axes to draw into (a new figure when ``None``)
    n_centres : number of circle centres to draw (default: ``max(centre_index) + 1`` of ``poses``)
    title : first title line (default: the scene id of ``poses`` or of ``layout``)

    Returns
    -------
    matplotlib.figure.Figure (Agg canvas, not registered with pyplot: nothing to close)
    """
    df = poses.to_pandas() if isinstance(poses, pa.Table) else pd.DataFrame(poses)
    xmin, xmax, ymin, ymax = grid.extent()
    if ax is None:
        w, h = xmax - xmin, ymax - ymin
        scale = 8.0 / max(w, h)  # inches per metre: the longer side gets 8 in
        fig = Figure(figsize=(max(3.0, w * scale) + 3.0, max(3.0, h * scale) + 1.3), dpi=110)
        FigureCanvasAgg(fig)  # the Agg canvas: no pyplot, no global backend state
        ax = fig.subplots()
    else:
        fig = ax.figure

    # cells: 0 none, 1 floor, 2 navigable (component 0), 3 navigable (other components)
    code = np.zeros(grid.shape, dtype=np.int8)
    code[grid.has_floor] = 1
    code[grid.navigable & (grid.component == 0)] = 2
    code[grid.navigable & (grid.component > 0)] = 3
    ax.imshow(code, origin="lower", extent=(xmin, xmax, ymin, ymax), cmap=_CELL_COLOURS, vmin=0, vmax=3,
              interpolation="nearest", zorder=0)

    if mesh is not None:
        fz = grid.floor_z[grid.navigable] if grid.navigable.any() else grid.floor_z[grid.has_floor]
        z = float(np.median(fz)) + 0.5 if len(fz) else 0.5
        seg = wall_segments(mesh, z)
        if len(seg):
            ax.add_collection(LineCollection(seg, colors="#333333", linewidths=0.8, zorder=2))

    if layout is not None and layout.rooms:
        for room in layout.rooms:
            ax.add_patch(Rectangle((room.x0, room.y0), room.x1 - room.x0, room.y1 - room.y0, fill=False,
                                   edgecolor="#7a5ca8", linewidth=0.9, linestyle="--", zorder=3))
            ax.text((room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2, f"{room.room_id}: {room.kind}",
                    ha="center", va="center", fontsize=7, color="#4b2f7a", zorder=6,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7})
    elif (grid.room_id >= 0).any():
        rid = grid.room_id
        edge_v = (rid[:, 1:] != rid[:, :-1]) & (rid[:, 1:] >= 0) & (rid[:, :-1] >= 0)
        edge_h = (rid[1:, :] != rid[:-1, :]) & (rid[1:, :] >= 0) & (rid[:-1, :] >= 0)
        cs, (ox, oy) = grid.cell_size_m, grid.origin_xy
        r, c = np.nonzero(edge_v)
        xs = ox + (c + 0.5) * cs
        segs = [((x, oy + (rr - 0.5) * cs), (x, oy + (rr + 0.5) * cs)) for x, rr in zip(xs, r)]
        r, c = np.nonzero(edge_h)
        ys = oy + (r + 0.5) * cs
        segs += [((ox + (cc - 0.5) * cs, y), (ox + (cc + 0.5) * cs, y)) for y, cc in zip(ys, c)]
        if segs:
            ax.add_collection(LineCollection(segs, colors="#7a5ca8", linewidths=0.9, zorder=3))
        X, Y = grid.cell_centres()
        for k in np.unique(rid[rid >= 0]):
            m = rid == k
            ax.text(X[m].mean(), Y[m].mean(), f"room {k}", ha="center", va="center", fontsize=7,
                    color="#4b2f7a", zorder=6)

    if grid.navigable.any():
        n_c = n_centres
        if n_c is None and len(df):
            n_c = int(df["centre_index"].max()) + 1
        if n_c:
            cen = circle_centres(grid, n_c)
            ax.scatter(cen[:, 0], cen[:, 1], marker="x", s=14, linewidths=0.8, color="#555555", zorder=4)

    pairs = _pick_pairs(df, n_pairs)
    for row in pairs.itertuples(index=False):
        colour = _LOS if row.line_of_sight else _NLOS
        ax.annotate("", xy=(row.listener_x, row.listener_y), xytext=(row.source_x, row.source_y),
                    arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.1, "shrinkA": 3, "shrinkB": 5},
                    zorder=5)
    if len(pairs):
        ax.scatter(pairs.source_x, pairs.source_y, s=22, color="black", zorder=6)
        ax.scatter(pairs.listener_x, pairs.listener_y, s=34, facecolors="none",
                   edgecolors=np.where(pairs.line_of_sight, _LOS, _NLOS), linewidths=1.4, zorder=6)

    # scale bar, bottom left
    span = xmax - xmin
    bar = nice_length(span)
    bx, by = xmin + 0.03 * span, ymin + 0.04 * (ymax - ymin)
    ax.plot([bx, bx + bar], [by, by], color="black", lw=3, solid_capstyle="butt", zorder=7)
    ax.text(bx + bar / 2, by + 0.015 * (ymax - ymin), f"{bar:g} m", ha="center", va="bottom", fontsize=8,
            zorder=7, bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})

    name = title
    if name is None:
        name = str(df["scene_id"].iloc[0]) if len(df) and "scene_id" in df else (layout.scene_id if layout else "scene")
    n_los = int(df["line_of_sight"].sum()) if len(df) else 0
    set_title(
        ax,
        f"{name}: {grid.navigable_area_m2:.1f} m$^2$ navigable of {grid.floor_area_m2:.1f} m$^2$ floor, "
        f"{grid.n_components} component(s)\n{len(df)} samples, "
        f"{df['pose_id'].nunique() if len(df) else 0} robot poses, {n_los} with line of sight; "
        f"{len(pairs)} pairs shown",
        fontsize=9,
    )
    handles = [
        Patch(color="#bfe6b0", label="navigable (largest component)"),
        Patch(color="#f6cf99", label="navigable (other components)"),
        Patch(color="#b9b9b9", label="floor, not navigable"),
        Line2D([], [], marker="x", ls="", color="#555555", label="circle centre"),
        Line2D([], [], marker="o", ls="", color="black", label="robot"),
        Line2D([], [], color=_LOS, label="line of sight"),
        Line2D([], [], color=_NLOS, label="occluded"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    return fig


@serialised
def render_poses_png(grid: NavGrid, poses, mesh: SceneMesh | None, layout: SceneLayout | None,
                     n_pairs: int, **kwargs) -> bytes:
    """:func:`render_poses` as PNG bytes; write them with ``atomic_write_bytes``."""
    fig = render_poses(grid, poses, mesh, layout, n_pairs, **kwargs)
    return figure_png(fig, bbox_inches="tight")
