"""The ego view: the 90-degree window of a panorama centred on a direction.

:func:`ego_crop` is the single function that training, previews and checks use to cut the listener
direction's view out of a panorama (column geometry in :mod:`anavi.vision.camera`).
"""

from __future__ import annotations

import math

import numpy as np

from anavi.vision.camera import N_VIEWS, azimuth_to_column


def ego_start_column(direction_deg: float, width_px: int) -> int:
    """First panorama column (0..4W-1) of the ego window of ``direction_deg`` (see :func:`ego_crop`)."""
    try:
        direction = float(direction_deg)
    except (TypeError, ValueError):
        raise ValueError(f"ego_crop: direction_deg must be a number, got {direction_deg!r}") from None
    if not math.isfinite(direction):
        raise ValueError(f"ego_crop: direction_deg must be finite, got {direction_deg!r}")
    if not isinstance(width_px, (int, np.integer)) or isinstance(width_px, bool) or width_px <= 0:
        raise ValueError(f"ego_crop: width_px must be a positive integer, got {width_px!r}")
    centre = float(azimuth_to_column(direction, int(width_px)))
    start = math.floor(centre - (width_px - 1) / 2.0 + 0.5)
    return start % (N_VIEWS * int(width_px))


def ego_crop(panorama: np.ndarray, direction_deg: float, width_px: int) -> np.ndarray:
    """The ``width_px`` columns (90 degrees) of a panorama centred on the column looking at a direction.

    Parameters
    ----------
    panorama : (H, 4W, ...) array
        Any per-pixel panorama: rgb (H, 4W, 3), depth (H, 4W), material or category ids (H, 4W).
    direction_deg : float
        Azimuth to look at, degrees counter-clockwise from +x (the poses table's ``direction_deg``).
        Values outside [0, 360) are taken modulo 360.
    width_px : int
        ``W``, the width of one view (the crop is ``W`` columns wide).

    Returns
    -------
    (H, W, ...) array of the same dtype: the window whose centre (between its two middle columns for
    even ``W``) is nearest the continuous column :func:`~anavi.vision.camera.azimuth_to_column` of
    ``direction_deg``; it wraps around the panorama seam.  For directions 0, 270, 180 and 90 it is
    exactly view 0, 1, 2 and 3.

    Raises
    ------
    ValueError
        When ``direction_deg`` is NaN or infinite, or the panorama is not ``4 * width_px`` wide.
    """
    start = ego_start_column(direction_deg, width_px)
    pano = np.asarray(panorama)
    if pano.ndim < 2 or pano.shape[1] != N_VIEWS * width_px:
        raise ValueError(f"ego_crop: panorama of shape {pano.shape} is not (H, {N_VIEWS} * {width_px}, ...)")
    cols = (start + np.arange(width_px)) % (N_VIEWS * width_px)
    if start + width_px <= N_VIEWS * width_px:
        return pano[:, start:start + width_px].copy()
    return np.take(pano, cols, axis=1)
