"""The picture of ``anavi predict --grid``: a panorama over its prediction heatmap (the paper's real-panorama figure).

The heatmap's columns are the panorama's: both axes share one horizontal axis in panorama pixels, the
heatmap cell of direction ``k`` covers the panorama columns :func:`grid_edges` ``[k] .. [k + 1]`` and
holds the prediction for the azimuth at their middle (:func:`anavi.vision.camera.position_azimuth_deg`),
so a listener seen in a column of the panorama is predicted in the cells below it.  Bearings run
clockwise from 45 degrees at the left edge (the panorama convention); ticks are at every 45 degrees.
"""

from __future__ import annotations

import numpy as np

from anavi.plotting import png_bytes, serialised, set_title
from anavi.vision.camera import N_VIEWS, azimuth_to_column, position_azimuth_deg

TICK_STEP_DEG = 45.0


def grid_edges(width_px: int, n: int) -> np.ndarray:
    """Horizontal edges of ``n`` equal heatmap cells over a ``4 x width_px`` panorama, px: (n + 1,) from 0 to 4W."""
    if int(n) < 1:
        raise ValueError(f"grid_edges: needs at least one direction, got {n}")
    return np.linspace(0.0, N_VIEWS * float(width_px), int(n) + 1)


def grid_directions(width_px: int, n: int = 128) -> np.ndarray:
    """Directions of ``n`` heatmap cells spread evenly over a ``4 x width_px`` panorama, left to right.

    Returns
    -------
    (n,) float64 azimuths (degrees CCW from +x, in [0, 360)) at the middle of each cell of :func:`grid_edges`.
    """
    e = grid_edges(width_px, n)
    return position_azimuth_deg((e[:-1] + e[1:]) / 2.0, width_px)


def _distance_edges(distances_m: np.ndarray) -> np.ndarray:
    """Row edges of the heatmap: midpoints between distances, half a step beyond the ends (0.25 m for one row)."""
    d = np.asarray(distances_m, dtype=np.float64)
    if d.size == 1:
        return np.array([d[0] - 0.25, d[0] + 0.25])
    mid = (d[:-1] + d[1:]) / 2.0
    return np.concatenate([[d[0] - (mid[0] - d[0])], mid, [d[-1] + (d[-1] - mid[-1])]])


def _bearing_ticks(width_px: int, scale: float) -> tuple[np.ndarray, list[str]]:
    """Positions (image px) and labels of the round bearings 45, 0, 315, ..., 90, 45 from left to right."""
    az = np.mod(45.0 - TICK_STEP_DEG * np.arange(int(360 / TICK_STEP_DEG) + 1), 360.0)
    pos = (azimuth_to_column(az, width_px) + 0.5) % (N_VIEWS * width_px)
    pos[0], pos[-1] = 0.0, N_VIEWS * width_px  # 45 deg is both edges
    return pos * scale, [f"{a:.0f}°" for a in az]


def colour_limits(db: np.ndarray) -> tuple[float, float]:
    """The colour scale of the heatmap: the data's range rounded outwards (to whole dB when it spans 5 dB
    or more, else to 0.1 dB), at least 0.5 dB wide."""
    lo, hi = float(np.nanmin(db)), float(np.nanmax(db))
    step = 1.0 if hi - lo >= 5.0 else 0.1
    lo, hi = np.floor(lo / step + 1e-9) * step, np.ceil(hi / step - 1e-9) * step
    if hi - lo < 0.5:
        mid = (lo + hi) / 2.0
        lo, hi = mid - 0.25, mid + 0.25
    return round(lo, 6), round(hi, 6)


@serialised
def prediction_grid_png(image: np.ndarray | None, width_px: int, distances_m: np.ndarray, db: np.ndarray,
                        title: str, mark_db: float | None = 96.0) -> bytes:
    """PNG of :func:`prediction_grid_figure` (same parameters)."""
    return png_bytes(prediction_grid_figure(image, width_px, distances_m, db, title, mark_db))


@serialised
def prediction_grid_figure(image: np.ndarray | None, width_px: int, distances_m: np.ndarray, db: np.ndarray,
                           title: str, mark_db: float | None = 96.0):
    """The panorama (when given) above the (direction, distance) prediction heatmap, columns aligned.

    The heatmap axes (``fig.axes[0]``) and the panorama axes (``fig.axes[1]``) have the same horizontal
    extent, in the image's pixels; the colour bar (last axes) sits to the right of both.

    Parameters
    ----------
    image : (H, 4W', 3) uint8 RGB panorama, (H, 4W') depth panorama (m; drawn in grey, inf as the
        farthest), or None for models without an image
    width_px : view width ``W`` the directions were computed for (:func:`grid_directions`)
    distances_m : (R,) ascending distances, m
    db : (D, R) predicted max dB; row ``k`` belongs to the heatmap cell ``k`` of :func:`grid_edges`
    title : figure title (model, distances, file)
    mark_db : draw the contour of this level when the data reaches it (dB; None: none)

    Returns
    -------
    matplotlib Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, r = db.shape
    pano_w = float(image.shape[1]) if image is not None else float(N_VIEWS * width_px)
    scale = pano_w / (N_VIEWS * width_px)  # heatmap px -> image px (the image may be of another width)
    x_edges = grid_edges(width_px, d) * scale
    y_edges = _distance_edges(distances_m)
    rows = 2 if image is not None else 1
    heights = [1.0, 1.6][-rows:]
    fig = plt.figure(figsize=(10, 2.2 + 2.6 * rows))
    gs = fig.add_gridspec(rows, 2, width_ratios=[1.0, 0.018], height_ratios=heights, wspace=0.02, hspace=0.08)
    ax = fig.add_subplot(gs[-1, 0])
    if image is not None:
        top = fig.add_subplot(gs[0, 0], sharex=ax)
        if image.ndim == 2:
            depth = np.where(np.isfinite(image), image, np.nanmax(np.where(np.isfinite(image), image, 0.0)))
            top.imshow(depth, cmap="gray_r", aspect="auto", extent=(0, pano_w, image.shape[0], 0))
        else:
            top.imshow(image, aspect="auto", extent=(0, pano_w, image.shape[0], 0))
        top.set_yticks([])
        top.tick_params(labelbottom=False)
        set_title(top, title, fontsize=10)
    else:
        set_title(ax, title, fontsize=10)
    lo, hi = colour_limits(db)
    mesh = ax.pcolormesh(x_edges, y_edges, db.T, cmap="magma", vmin=lo, vmax=hi, shading="flat")
    contour = mark_db is not None and d >= 2 and r >= 2 and np.nanmax(db) >= mark_db >= np.nanmin(db)
    if contour:
        xc = (x_edges[:-1] + x_edges[1:]) / 2.0
        ax.contour(xc, np.asarray(distances_m, dtype=np.float64), db.T, levels=[mark_db], colors="cyan",
                   linewidths=1.2)
    ax.set_xlim(0.0, pano_w)
    ax.set_ylim(y_edges[0], y_edges[-1])
    pos, labels = _bearing_ticks(width_px, scale)
    ax.set_xticks(pos, labels)
    ax.set_xlabel("listener bearing (degrees counter-clockwise from the scene's +x axis; the panorama's columns)")
    ax.set_ylabel("distance (m)")
    if r == 1:
        ax.set_yticks([float(distances_m[0])])
    label = "predicted max level (dB)" + (f"; cyan: {mark_db:.0f} dB" if contour else "")
    fig.colorbar(mesh, cax=fig.add_subplot(gs[-1, 1]), label=label)
    return fig
