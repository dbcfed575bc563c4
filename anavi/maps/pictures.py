"""Pictures of acoustic maps over the bird's-eye view of a scene.

:func:`map_png` draws one or more maps of one scene side by side: each map's raster
(:meth:`~anavi.maps.LevelMap.raster`) in dB over the navigability grid
(floor the robot cannot use in grey) and the walls at mid robot height from the mesh (as the poses
preview draws them), the anchor (listener: white star; robot: black triangle), the sampled cells
(small dots) and the cells at or above ``mark_db`` (black outline of the region, squares on the
sampled cells; the paper marks >= 96 dB).  Without a reference the maps share one colour scale; with
``reference`` (usually the simulator's map) each other map gets a row of its own: the reference and the map on
a scale chosen from those two maps, and the error ``map - reference`` on a diverging scale centred on 0 dB
(red: too loud).
:func:`error_png` draws only the error maps.  Drawing holds :data:`anavi.plotting.MPL_LOCK`.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from PIL import Image

from anavi.maps.levelmap import LevelMap, MapError, difference
from anavi.plotting import (
    DIVERGING_CMAP,
    SEQUENTIAL_CMAP,
    diverging_norm,
    serialised,
    set_suptitle,
    set_title,
    shared_norm,
)
from anavi.png import figure_png, image_png
from anavi.scenes.navigability import NavGrid
from anavi.scenes.pose_preview import nice_length, wall_segments

__all__ = ["error_png", "map_figure", "map_png", "stack_pngs"]

_BACKGROUND = ListedColormap(["#ffffff", "#d4d4d4", "#ececec"])  # no floor, floor not navigable, other component


def _walls(grid: NavGrid, mesh) -> np.ndarray:
    if mesh is None:
        return np.zeros((0, 2, 2))

    fz = grid.floor_z[grid.navigable] if grid.navigable.any() else grid.floor_z[grid.has_floor]
    return wall_segments(mesh, float(np.median(fz)) + 0.5 if len(fz) else 0.5)


def _background(ax, grid: NavGrid) -> None:
    code = np.zeros(grid.shape, dtype=np.int8)
    code[grid.has_floor] = 1
    code[grid.navigable] = 2
    xmin, xmax, ymin, ymax = grid.extent()
    ax.imshow(code, origin="lower", extent=(xmin, xmax, ymin, ymax), cmap=_BACKGROUND, vmin=0, vmax=2,
              interpolation="nearest", zorder=0)


def _scale_bar(ax, grid: NavGrid) -> None:
    xmin, xmax, ymin, ymax = grid.extent()
    span = xmax - xmin
    bar = nice_length(span)
    bx, by = xmin + 0.03 * span, ymin + 0.04 * (ymax - ymin)
    ax.plot([bx, bx + bar], [by, by], color="black", lw=3, solid_capstyle="butt", zorder=7)
    ax.text(bx + bar / 2, by + 0.015 * (ymax - ymin), f"{bar:g} m", ha="center", va="bottom", fontsize=7,
            zorder=7, bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})


def _anchor(ax, lm: LevelMap) -> None:
    x, y = lm.anchor_xyz[:2]
    if lm.kind == "fixed_listener":
        ax.scatter([x], [y], marker="*", s=220, facecolors="white", edgecolors="black", linewidths=1.2, zorder=9)
    else:
        ax.scatter([x], [y], marker="^", s=120, facecolors="black", edgecolors="white", linewidths=1.2, zorder=9)


def _panel(ax, grid: NavGrid, lm: LevelMap, raster: np.ndarray, cmap, norm, walls: np.ndarray,
           mark_db: float | None, title: str):
    _background(ax, grid)
    xmin, xmax, ymin, ymax = grid.extent()
    im = ax.imshow(np.ma.masked_invalid(raster), origin="lower", extent=(xmin, xmax, ymin, ymax), cmap=cmap,
                   norm=norm, interpolation="nearest", zorder=1)
    if len(walls):
        ax.add_collection(LineCollection(walls, colors="#222222", linewidths=0.8, zorder=3))
    x, y = lm.cells_xyz[:, 0], lm.cells_xyz[:, 1]
    ax.scatter(x, y, s=2, color="black", alpha=0.35, linewidths=0, zorder=4)
    if mark_db is not None:
        with np.errstate(invalid="ignore"):
            loud = raster >= mark_db
        if loud.any() and not loud[np.isfinite(raster)].all():
            X, Y = grid.cell_centres()
            ax.contour(X, Y, loud.astype(float), levels=[0.5], colors="black", linewidths=1.1, zorder=5)
        hot = np.isfinite(lm.max_db) & (lm.max_db >= mark_db)
        if hot.any():
            ax.scatter(x[hot], y[hot], marker="s", s=16, facecolors="none", edgecolors="black", linewidths=0.8,
                       zorder=6)
    _anchor(ax, lm)
    _scale_bar(ax, grid)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    set_title(ax, title, fontsize=8)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
    ax.tick_params(labelsize=7)
    return im


def _level_title(lm: LevelMap, title: str | None, mark_db: float | None) -> str:
    head = title or f"{lm.scene_id} {lm.kind} ({lm.source})"
    v = lm.max_db[np.isfinite(lm.max_db)]
    if not len(v):
        return f"{head}\nno values"
    loud = f", {int((v >= mark_db).sum())} cells >= {mark_db:g} dB" if mark_db is not None else ""
    return f"{head}\n{len(lm)} cells, {v.min():.1f}-{v.max():.1f} dB{loud}"


def _error_title(d: LevelMap) -> str:
    v = d.max_db[np.isfinite(d.max_db)]
    stats = f"MAE {np.abs(v).mean():.1f} dB, bias {v.mean():+.1f} dB" if len(v) else "no common values"
    return f"error: {d.source}\n{stats}"


def _layout(maps: list, reference, errors_only: bool, ncols: int | None, titles: list, mark_db, grid):
    """The panels, row by row: ``[(kind, map, raster, title, group)]`` per row; panels of one ``group`` share a
    colour scale (``level:<k>`` / ``error:<k>``)."""
    if reference is None:
        level = [("level", m, m.raster(grid), _level_title(m, t, mark_db), "level") for m, t in zip(maps, titles)]
        cols = ncols or len(level)
        return [level[i:i + cols] for i in range(0, len(level), cols)]
    ref_title = next((t for m, t in zip(maps, titles) if m is reference), None)
    errors = []
    for k, (m, t) in enumerate((m, t) for m, t in zip(maps, titles) if m is not reference):
        d = difference(m, reference)
        if t:
            d = d.with_values(d.max_db, f"{t} - {reference.source}")
        errors.append((k, m, t, d))
    if not errors:
        raise MapError("map_png: nothing to draw (the only map is the reference)")
    if errors_only:
        panels = [("error", d, d.raster(grid), _error_title(d), "error") for _, _, _, d in errors]
        cols = ncols or len(panels)
        return [panels[i:i + cols] for i in range(0, len(panels), cols)]
    ref_raster = reference.raster(grid)
    head = ref_title or f"{reference.source}"
    return [[("level", reference, ref_raster, _level_title(reference, f"{head} (scale shared with {t or m.source})",
                                                           mark_db), f"level:{k}"),
             ("level", m, m.raster(grid), _level_title(m, t, mark_db), f"level:{k}"),
             ("error", d, d.raster(grid), _error_title(d), f"error:{k}")] for k, m, t, d in errors]


@serialised
def map_figure(grid: NavGrid, maps: Sequence[LevelMap], titles: Sequence[str] | None = None, *,
               reference: LevelMap | None = None, mesh=None, mark_db: float | None = 96.0,
               vmin: float | None = None, vmax: float | None = None, error_limit_db: float | None = None,
               suptitle: str | None = None, ncols: int | None = None, errors_only: bool = False,
               level_label: str = "max level (dB, labels' units)") -> Figure:
    """The figure of :func:`map_png` (Agg canvas, not registered with pyplot: nothing to close).

    Without ``reference``: every map in one row (or rows of ``ncols``) on one shared sequential scale (the finite
    min and max of all maps, :func:`anavi.plotting.shared_norm`).  With ``reference`` (the simulator's map): one
    row per other map -- the reference, the map, and the error ``map - reference`` -- where the reference and the
    map share a scale chosen from those two maps only and the error has a diverging scale centred on 0 dB
    (:func:`anavi.plotting.diverging_norm`), each with its own colour bar.  Every raster image carries the gid
    ``"<group>|<source>"`` (group ``level``, ``level:<k>``, ``error`` or ``error:<k>``) for tests; panels have
    x and y labelled in m; there are no empty panels.

    Parameters
    ----------
    grid : the scene's NavGrid (every map must be of this scene)
    maps : LevelMaps of one scene, drawn left to right
    titles : one title per map (default: scene, kind and source)
    reference : a map to compare against (usually the simulator's, one of ``maps``)
    mesh : SceneMesh for the walls (optional)
    mark_db : outline cells at or above this level, dB (None: no marks)
    vmin, vmax : dB range of every level scale (default: per comparison, see above)
    error_limit_db : +- range of every error scale, dB (default: the largest |error| of the panel's map)
    suptitle : figure title
    ncols : panels per row without ``reference`` or with ``errors_only`` (default: all in one row)
    errors_only : draw only the error panels (needs ``reference``; one scale shared by them)
    level_label : the level colour bars' label (the values' quantity and unit)
    """
    maps = list(maps)
    if not maps:
        raise MapError("map_png: no maps to draw")
    if titles is not None and len(titles) != len(maps):
        raise MapError(f"map_png: {len(titles)} titles for {len(maps)} maps")
    scene = {m.scene_id for m in maps} | ({reference.scene_id} if reference is not None else set())
    if len(scene) > 1:
        raise MapError(f"map_png: maps of several scenes ({', '.join(sorted(scene))}); draw one scene per picture")
    if errors_only and reference is None:
        raise MapError("map_png: errors_only needs a reference map")
    titles = list(titles) if titles is not None else [None] * len(maps)
    rows = _layout(maps, reference, errors_only, ncols, titles, mark_db, grid)
    groups: dict[str, list] = {}
    for row in rows:
        for kind, lm, _, _, group in row:
            groups.setdefault(group, []).append(lm.max_db)
    norms = {g: (diverging_norm(*v, limit=error_limit_db) if g.startswith("error")
                 else shared_norm(*v, vmin=vmin, vmax=vmax)) for g, v in groups.items()}

    cols = max(len(r) for r in rows)
    xmin, xmax, ymin, ymax = grid.extent()
    w_m, h_m = xmax - xmin, ymax - ymin
    pw = 4.2
    ph = float(np.clip(pw * h_m / max(w_m, 1e-6), 2.2, 6.5)) + 0.9
    fig = Figure(figsize=(pw * cols + 1.6, ph * len(rows) + (0.7 if suptitle else 0.0) + 0.4), dpi=110,
                 layout="constrained")
    FigureCanvasAgg(fig)
    walls = _walls(grid, mesh)
    subfigs = fig.subfigures(len(rows), 1, squeeze=False)[:, 0]
    for sub, row in zip(subfigs, rows):
        axes = sub.subplots(1, len(row), squeeze=False)[0]
        by_group: dict[str, tuple[list, object, str]] = {}
        for ax, (kind, lm, raster, title, group) in zip(axes, row):
            cmap = DIVERGING_CMAP if kind == "error" else SEQUENTIAL_CMAP
            im = _panel(ax, grid, lm, raster, cmap, norms[group], walls, mark_db if kind == "level" else None, title)
            im.set_gid(f"{group}|{lm.source}")
            label = level_label if kind == "level" else (
                f"error (dB, {lm.source})" if group != "error" else "error (dB, map - reference)")
            by_group.setdefault(group, ([], im, label))[0].append(ax)
        for group, (axs, im, label) in by_group.items():
            sub.colorbar(im, ax=axs, shrink=0.9, label=label)
    handles = [Line2D([], [], marker="*", ls="", markersize=11, markerfacecolor="white", markeredgecolor="black",
                      label="listener (anchor)"),
               Line2D([], [], marker="^", ls="", markersize=8, markerfacecolor="black", markeredgecolor="white",
                      label="robot (anchor)"),
               Line2D([], [], marker=".", ls="", color="black", alpha=0.5, label="sampled cell"),
               Line2D([], [], color="#222222", lw=1.0, label="walls (mesh at mid robot height)")]
    if mark_db is not None and not errors_only:
        handles.append(Line2D([], [], marker="s", ls="-", color="black", markerfacecolor="none",
                              label=f">= {mark_db:g} dB"))
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize=7, frameon=False)
    if suptitle:
        set_suptitle(fig, suptitle, fontsize=10)
    return fig


@serialised
def map_png(grid: NavGrid, maps: Sequence[LevelMap], titles: Sequence[str] | None = None, *,
            reference: LevelMap | None = None, mesh=None, mark_db: float | None = 96.0, vmin: float | None = None,
            vmax: float | None = None, error_limit_db: float | None = None, suptitle: str | None = None,
            ncols: int | None = None, level_label: str = "max level (dB, labels' units)") -> bytes:
    """One or more maps of one scene side by side over its bird's-eye view, as PNG bytes.

    See :func:`map_figure` for the parameters; write the bytes with ``anavi.io.atomic_write_bytes``.

    Raises
    ------
    MapError
        No maps, maps of several scenes, or titles that do not match the maps.
    """
    fig = map_figure(grid, maps, titles, reference=reference, mesh=mesh, mark_db=mark_db, vmin=vmin, vmax=vmax,
                     error_limit_db=error_limit_db, suptitle=suptitle, ncols=ncols, level_label=level_label)
    return figure_png(fig)


@serialised
def error_png(grid: NavGrid, maps: Sequence[LevelMap], reference: LevelMap, titles: Sequence[str] | None = None, *,
              mesh=None, limit_db: float | None = None, suptitle: str | None = None,
              ncols: int | None = None) -> bytes:
    """Error maps ``map - reference`` (dB, diverging scale: red too loud, blue too quiet) as PNG bytes."""
    fig = map_figure(grid, maps, titles, reference=reference, mesh=mesh, mark_db=None, error_limit_db=limit_db,
                     suptitle=suptitle, ncols=ncols, errors_only=True)
    return figure_png(fig)


def stack_pngs(pngs: Sequence[bytes], gap_px: int = 12) -> bytes:
    """PNG pictures stacked top to bottom (centred, white background) into one PNG."""
    images = []
    for b in pngs:
        with Image.open(io.BytesIO(b)) as im:
            images.append(im.convert("RGB"))
    if not images:
        raise MapError("stack_pngs: no pictures")
    width = max(im.width for im in images)
    height = sum(im.height for im in images) + gap_px * (len(images) - 1)
    sheet = Image.new("RGB", (width, height), "white")
    y = 0
    for im in images:
        sheet.paste(im, ((width - im.width) // 2, y))
        y += im.height + gap_px
    return image_png(sheet)
