"""The picture of ``anavi predict --grid``: a panorama over its prediction heatmap (the paper's real-panorama figure).

The heatmap's columns are aligned with the panorama's: column ``u`` of the panorama looks at azimuth
:func:`anavi.vision.camera.column_azimuth_deg` ``(u)``, and the heatmap shows the predicted max dB of a
listener in that direction (x) at each distance (y).
"""

from __future__ import annotations

import numpy as np

from anavi.plotting import png_bytes, serialised
from anavi.vision.camera import column_azimuth_deg


def grid_directions(width_px: int, n: int = 128) -> np.ndarray:
    """Directions (degrees CCW from +x) of ``n`` panorama columns spread evenly over a ``4 x width_px`` panorama.

    Returns
    -------
    (n,) float64 azimuths in [0, 360), ordered as the panorama's columns (left to right).
    """
    cols = np.linspace(0, 4 * width_px - 1, n).round().astype(np.int64)
    return column_azimuth_deg(cols, width_px)


@serialised
def prediction_grid_png(panorama_rgb: np.ndarray | None, directions_deg: np.ndarray, distances_m: np.ndarray,
                        db: np.ndarray, title: str, mark_db: float | None = 96.0) -> bytes:
    """PNG of the panorama (when given) above the (direction, distance) prediction heatmap.

    Parameters
    ----------
    panorama_rgb : (H, 4W, 3) uint8 or None
    directions_deg : (D,) directions of the heatmap's columns, left to right (:func:`grid_directions`)
    distances_m : (R,) distances, m
    db : (D, R) predicted max dB
    title : figure title (model, file)
    mark_db : draw the contour of this level (dB; None: none)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 2 if panorama_rgb is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(10, 2.2 + 2.6 * rows), squeeze=False,
                             gridspec_kw={"height_ratios": [1, 1.6][-rows:]})
    d = db.shape[0]
    if panorama_rgb is not None:
        ax = axes[0, 0]
        ax.imshow(panorama_rgb, aspect="auto")
        ax.set_axis_off()
        ax.set_title(title)
    ax = axes[-1, 0]
    extent = (-0.5, d - 0.5, float(distances_m[0]), float(distances_m[-1]))
    im = ax.imshow(db.T, origin="lower", aspect="auto", extent=extent, cmap="magma", vmin=0, vmax=128)
    if mark_db is not None and np.nanmax(db) >= mark_db:
        ax.contour(np.arange(d), distances_m, db.T, levels=[mark_db], colors="cyan", linewidths=1.2)
    azimuths = np.asarray(directions_deg)
    ticks = np.linspace(0, d - 1, 9).round().astype(int)
    ax.set_xticks(ticks, [f"{azimuths[t]:.0f}" for t in ticks])
    ax.set_xlabel("listener direction (degrees CCW from +x; columns as in the panorama)")
    ax.set_ylabel("distance (m)")
    if panorama_rgb is None:
        ax.set_title(title)
    fig.colorbar(im, ax=ax, label="predicted max dB" + (f" (cyan: {mark_db:.0f} dB)" if mark_db else ""))
    return png_bytes(fig)

