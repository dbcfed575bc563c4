"""Bird's-eye floor-plan pictures of scenes, coloured by material.

:func:`render_floor_plan` draws onto a matplotlib ``Axes`` (pure: no files, no pyplot state; a new figure
on the Agg canvas is made when no ``ax`` is given); :func:`floor_plan_png` returns PNG bytes.  The floor plan
is drawn from the mesh itself (floor faces, wall footprints, furniture tops), so it works for imported
meshes too; the layout adds room labels, doors (open: swing arc, closed: panel) and windows.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Arc, Patch, Rectangle
from matplotlib.transforms import offset_copy

from anavi.plotting import serialised, set_title
from anavi.png import figure_png
from anavi.scenes.layout import SceneLayout
from anavi.semantics.categories import MPCAT40
from anavi.semantics.materials import MATERIAL_NAMES, appearance
from anavi.semantics.mesh import SceneMesh

_STRUCTURE = ("floor", "wall", "ceiling", "door", "window", "void", "unlabeled")
_WINDOW_RGB = (0.35, 0.65, 0.95)


def _albedo(material_index: int) -> tuple[float, float, float]:
    return tuple(float(c) for c in appearance(MATERIAL_NAMES[int(material_index)]).albedo)  # type: ignore[return-value]


def _display(rgb: tuple[float, float, float]) -> tuple[float, float, float]:
    """Linear albedo to a display colour (gamma 2.2)."""
    return tuple(float(np.clip(c, 0.0, 1.0)) ** (1 / 2.2) for c in rgb)  # type: ignore[return-value]


def _darker(rgb: tuple[float, float, float], f: float) -> tuple[float, float, float]:
    return tuple(c * f for c in rgb)  # type: ignore[return-value]


@serialised
def render_floor_plan(mesh: SceneMesh, layout: SceneLayout, ax: Axes | None = None,
                legend: bool = True) -> Axes:
    """Draw a top-down floor plan of a scene.

    Floors are filled by the albedo of their material, walls (their footprint at floor level) in a
    dark shade of their material, furniture by the tops of its parts (higher parts drawn last) in
    their material's colour, doors and windows from the layout, room kinds as labels, a legend of the
    materials shown and a scale bar in metres.

    Parameters
    ----------
    mesh : the scene (metres, Z up)
    layout : its plan (rooms may be empty for imported meshes)
    ax : where to draw; a new 8 x 8 inch Agg figure when None
    legend : draw the material legend beside the floor plan

    Returns
    -------
    The Axes drawn on.
    """
    if ax is None:
        fig = Figure(figsize=(8, 8))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
    tri = mesh.vertices[mesh.faces]  # (F, 3, 3)
    normals = mesh.face_normals()
    cats = np.asarray(MPCAT40)[mesh.category_id]
    zmin = tri[:, :, 2].min(axis=1)
    zmax = tri[:, :, 2].max(axis=1)
    floor_z = float(np.percentile(zmax[cats == "floor"], 50)) if (cats == "floor").any() else float(zmin.min())
    shown: dict[str, str] = {}

    def polys(mask: np.ndarray, order: np.ndarray | None = None, **kw) -> None:
        idx = np.flatnonzero(mask)
        if order is not None:
            idx = idx[np.argsort(order[idx], kind="stable")]
        if not len(idx):
            return
        colours = kw.pop("colours")
        ax.add_collection(PolyCollection(tri[idx, :, :2], facecolors=[colours[i] for i in idx],
                                         edgecolors=[colours[i] for i in idx], **kw))

    mat_colour = [_display(_albedo(m)) for m in range(len(MATERIAL_NAMES))]
    face_colour = [mat_colour[m] for m in mesh.material_id]

    # floors
    up = normals[:, 2] > 0.7
    floor = (cats == "floor") & up
    polys(floor, colours=face_colour, linewidths=0.6, antialiased=False, zorder=1)
    for m in np.unique(mesh.material_id[floor]):
        shown.setdefault(MATERIAL_NAMES[m], "floor")

    # walls: footprints of wall solids standing on the floor, plus outlines of vertical wall faces
    wall = cats == "wall"
    wall_colour = [_darker(mat_colour[m], 0.45) for m in mesh.material_id]
    foot = wall & (normals[:, 2] < -0.7) & (np.abs(zmin - floor_z) < 0.05)
    if foot.any():
        polys(foot, colours=wall_colour, linewidths=0.6, antialiased=False, zorder=3)
    vert = wall & (np.abs(normals[:, 2]) < 0.3)
    if vert.any() and not foot.any():
        segs = tri[vert][:, :, :2]
        ax.add_collection(LineCollection([s[[0, 1, 2, 0]] for s in segs], colors=[wall_colour[i] for i in
                                         np.flatnonzero(vert)], linewidths=1.0, zorder=3))
    for m in np.unique(mesh.material_id[wall]):
        shown.setdefault(MATERIAL_NAMES[m], "wall")

    # furniture: tops of parts, low to high
    furn = ~np.isin(cats, _STRUCTURE) & (normals[:, 2] > 0.5)
    polys(furn, order=zmax, colours=face_colour, linewidths=0.5, zorder=4)
    edge = ~np.isin(cats, _STRUCTURE) & (normals[:, 2] > 0.5)
    if edge.any():  # thin outlines make adjacent parts of one colour readable
        ax.add_collection(PolyCollection(tri[edge][:, :, :2], facecolors="none", edgecolors=(0, 0, 0, 0.25),
                                         linewidths=0.25, zorder=4.5))
    for m in np.unique(mesh.material_id[~np.isin(cats, _STRUCTURE)]):
        shown.setdefault(MATERIAL_NAMES[m], "furniture")

    # doors and windows
    door_rgb = _display(appearance("wood_door").albedo) if "wood_door" in MATERIAL_NAMES else (0.5, 0.3, 0.1)
    t = layout.wall_thickness_m or 0.15
    for o in layout.openings:
        p0, p1 = np.array([o.x0, o.y0]), np.array([o.x1, o.y1])
        if o.kind == "window":
            ax.plot([o.x0, o.x1], [o.y0, o.y1], color=_WINDOW_RGB, lw=3.0, solid_capstyle="butt", zorder=5)
            continue
        if o.closed:
            ax.plot([o.x0, o.x1], [o.y0, o.y1], color=_darker(door_rgb, 0.7), lw=4.0, solid_capstyle="butt",
                    zorder=5)
        else:
            width = float(np.linalg.norm(p1 - p0))
            horizontal = abs(o.y1 - o.y0) < 1e-9
            hinge = p0 + (np.array([0.0, t / 2]) if horizontal else np.array([t / 2, 0.0]))
            leaf = hinge + (np.array([0.0, width]) if horizontal else np.array([width, 0.0]))
            ax.add_patch(Arc(tuple(hinge), 2 * width, 2 * width, angle=0.0, theta1=0, theta2=90,
                             color=(0.25, 0.25, 0.25), lw=0.7, zorder=5))
            ax.plot([hinge[0], leaf[0]], [hinge[1], leaf[1]], color=(0.25, 0.25, 0.25), lw=0.9, zorder=5)
    # room labels
    for r in layout.rooms:
        w = r.x1 - r.x0
        ax.text((r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2,
                f"{r.room_id}: {r.kind.replace('_', ' ')}\n{r.area_m2:.1f} m²",
                ha="center", va="center", fontsize=6.5 if w >= 2.6 else 5.0, zorder=6,
                bbox={"boxstyle": "round,pad=0.15", "fc": (1, 1, 1, 0.7), "ec": "none"})

    lo, hi = mesh.bounds
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1.0))
    pad = 0.04 * span + 0.3
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - 2 * pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.tick_params(labelsize=7)
    # scale bar below the floor plan
    bar = next(b for b in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0) if b >= 0.15 * span)
    bx, by = lo[0], lo[1] - 1.1 * pad
    ax.add_patch(Rectangle((bx, by), bar, 0.012 * span, color="black", zorder=7))
    ax.text(bx + bar + 0.01 * span, by, f"{bar:g} m", ha="left", va="bottom", fontsize=7, zorder=7)
    if legend and shown:
        handles = [Patch(facecolor=mat_colour[MATERIAL_NAMES.index(n)], edgecolor="k", lw=0.3,
                         label=f"{n} ({role})") for n, role in shown.items()]
        handles += [Patch(facecolor=_WINDOW_RGB, label="window"),
                    Patch(facecolor=_darker(door_rgb, 0.7), label="closed door")]
        below = offset_copy(ax.transAxes, fig=ax.figure, y=-30, units="points")  # under the x label
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), bbox_transform=below, ncol=4,
                  fontsize=6, frameon=False, handlelength=1.2, columnspacing=1.0)
    return ax


@serialised
def floor_plan_figure(mesh: SceneMesh, layout: SceneLayout, title: str | None = None) -> Figure:
    """The floor plan of :func:`render_floor_plan` on its own 8 x 8 in Figure (x, y in m; long titles wrapped)."""
    fig = Figure(figsize=(8, 8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    render_floor_plan(mesh, layout, ax=ax)
    if title:
        set_title(ax, title, fontsize=9)
    return fig


@serialised
def floor_plan_png(mesh: SceneMesh, layout: SceneLayout, title: str | None = None, dpi: int = 120) -> bytes:
    """The floor plan of :func:`floor_plan_figure` as PNG bytes."""
    return figure_png(floor_plan_figure(mesh, layout, title), dpi=dpi, bbox_inches="tight")
