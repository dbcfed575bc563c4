"""Panorama camera geometry: which azimuth each panorama column looks at, and the rays of each pixel.

The panorama is four pinhole views of 90 degrees horizontal field of view (square pixels, focal length
``f = W / 2`` px for a view ``W`` px wide), joined left to right *clockwise seen from above* so that they
tile without seams:

* view ``k`` (``k = 0..3``) faces azimuth ``(-90 k) mod 360`` degrees, i.e. 0, 270, 180, 90;
* azimuth is ``atan2(dy, dx)`` in degrees, counter-clockwise from the scene's +x axis (Z up), which is
  the ``direction_deg`` convention of the poses table;
* pixel column ``x`` (0..W-1, centre at ``x + 0.5``) of view ``k`` looks at azimuth
  ``-90 k - atan((x + 0.5 - W/2) / (W/2))`` (degrees, mod 360), so the panorama's left edge looks at
  +45 degrees and column ``u`` of the panorama is column ``u mod W`` of view ``u // W``;
* pixel row ``y`` (row 0 at the top) looks up at elevation ``atan((H/2 - (y + 0.5)) / f)``, plus the
  camera pitch (positive: looking up) when the renders are randomised.
"""

from __future__ import annotations

import numpy as np

N_VIEWS = 4
VIEW_FOV_DEG = 90.0


def _check_size(width_px: int, height_px: int | None = None) -> None:
    for name, v in (("width_px", width_px), ("height_px", height_px)):
        if v is None:
            continue
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v <= 0:
            raise ValueError(f"camera: {name} must be a positive integer, got {v!r}")


def view_yaw_deg(k: int | np.ndarray) -> np.ndarray:
    """Azimuth (deg, [0, 360)) that view ``k`` (0..3) faces: 0, 270, 180, 90."""
    return np.mod(-90.0 * np.asarray(k, dtype=np.float64), 360.0)


def column_azimuth_deg(u: np.ndarray | int, width_px: int) -> np.ndarray:
    """Azimuth each panorama column looks at.

    Parameters
    ----------
    u : int or array of int
        Panorama column(s), 0..4W-1 (values outside are taken modulo 4W).
    width_px : int
        Width ``W`` of one view, px (the panorama is ``4 W`` wide).

    Returns
    -------
    ndarray of float64, same shape as ``u``
        Azimuth in degrees in [0, 360), counter-clockwise from +x.
    """
    _check_size(width_px)
    u = np.mod(np.asarray(u, dtype=np.int64), N_VIEWS * width_px)
    return position_azimuth_deg(u + 0.5, width_px)


def position_azimuth_deg(x_px: np.ndarray | float, width_px: int) -> np.ndarray:
    """Azimuth at a continuous horizontal position of the panorama (pixel-edge coordinates).

    Parameters
    ----------
    x_px : float or array
        Position from the panorama's left edge, px: 0 is the left edge, ``u + 0.5`` the centre of
        column ``u``, ``4W`` the right edge (values outside [0, 4W] are taken modulo 4W).
    width_px : int
        Width ``W`` of one view, px.

    Returns
    -------
    ndarray of float64, same shape as ``x_px``
        Azimuth in degrees in [0, 360), counter-clockwise from +x (the left edge looks at 45).
    """
    _check_size(width_px)
    p = np.mod(np.asarray(x_px, dtype=np.float64), N_VIEWS * width_px)
    k = np.minimum(np.floor(p / width_px), N_VIEWS - 1)
    half = width_px / 2.0
    az = -90.0 * k - np.degrees(np.arctan((p - k * width_px - half) / half))
    return np.mod(az, 360.0)


def azimuth_to_column(az_deg: np.ndarray | float, width_px: int) -> np.ndarray:
    """Continuous panorama column looking at an azimuth: the inverse of :func:`column_azimuth_deg`.

    Parameters
    ----------
    az_deg : float or array
        Azimuth(s), degrees, any finite value (taken modulo 360).
    width_px : int
        Width ``W`` of one view, px.

    Returns
    -------
    ndarray of float64, same shape as ``az_deg``
        Fractional column in [0, 4W): the integer ``c`` is the centre of panorama column ``c``, so
        ``azimuth_to_column(column_azimuth_deg(u)) == u``.  The value is taken modulo ``4W``; the
        few directions between the centre of the last column and the panorama's left edge (+45 deg)
        map to [4W - 0.5, 4W).  ``floor(c + 0.5) mod 4W`` is the nearest column.

    Raises
    ------
    ValueError
        When an azimuth is NaN or infinite.
    """
    _check_size(width_px)
    az = np.asarray(az_deg, dtype=np.float64)
    if not np.isfinite(az).all():
        raise ValueError(f"azimuth_to_column: azimuth must be finite, got {az_deg!r}")
    az = np.mod(az, 360.0)
    # clockwise angle from the panorama's left edge (+45 deg), in [0, 360)
    phi = np.mod(45.0 - az, 360.0)
    k = np.minimum(np.floor(phi / 90.0), N_VIEWS - 1)
    within = phi - 90.0 * k - 45.0  # angle right of the view centre, [-45, 45)
    half = width_px / 2.0
    col = k * width_px + half - 0.5 + half * np.tan(np.radians(within))
    return np.mod(col, N_VIEWS * width_px)


def view_rays(width_px: int, height_px: int, yaw_deg: float, pitch_deg: float = 0.0) -> np.ndarray:
    """Unit ray direction of every pixel of one pinhole view.

    Parameters
    ----------
    width_px, height_px : int
        View size ``W`` x ``H``, px; the horizontal field of view is 90 deg (``f = W / 2`` px).
    yaw_deg : float
        Azimuth the optical axis faces, degrees counter-clockwise from +x.
    pitch_deg : float
        Elevation of the optical axis, degrees (positive: looking up).

    Returns
    -------
    ndarray, (H, W, 3) float64
        Unit directions in the scene frame (Z up); row 0 is the top of the image.
    """
    _check_size(width_px, height_px)
    yaw, pitch = np.radians(float(yaw_deg)), np.radians(float(pitch_deg))
    fwd = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
    right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    up = np.cross(right, fwd)
    f = width_px / 2.0
    s = (np.arange(width_px) + 0.5 - width_px / 2.0) / f  # (W,) right offset on the image plane
    t = (height_px / 2.0 - (np.arange(height_px) + 0.5)) / f  # (H,) up offset
    rays = fwd + s[None, :, None] * right + t[:, None, None] * up
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def panorama_rays(width_px: int, height_px: int, pitch_deg: float = 0.0) -> np.ndarray:
    """Unit ray directions of the whole panorama: the 4 views side by side.

    Returns
    -------
    ndarray, (H, 4W, 3) float64
        Column ``u`` belongs to view ``u // W`` (facing ``-90 (u // W)`` deg).
    """
    return np.concatenate([view_rays(width_px, height_px, float(view_yaw_deg(k)), pitch_deg)
                           for k in range(N_VIEWS)], axis=1)
