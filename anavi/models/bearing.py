"""Where in a panorama the listener is: bearings to panorama columns, and readouts along a bearing.

The panorama geometry is :mod:`anavi.vision.camera`'s: four 90-degree pinhole views joined left to
right clockwise seen from above, the left edge looking at +45 degrees.  :func:`bearing_fraction` is the
torch twin of :func:`anavi.vision.camera.azimuth_to_column` (as a fraction of the panorama's width, so
that it serves any resolution: images and encoder feature maps alike).

* :func:`read_columns` -- a feature map's columns at a bearing (circular linear interpolation), a window
  of neighbouring columns around it: what a direction-aware model looks at;
* :func:`depth_profile` / :func:`profile_at` -- the nearest surface per row band of a depth panorama, and
  its value along a bearing: "how far does the view reach in the listener's direction".

Every function is differentiable where it reads features and vectorised over a batch.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["PROFILE_BINS", "bearing_fraction", "bearing_sincos", "depth_profile", "log_ratio", "profile_at",
           "read_columns"]

#: row bands of :func:`depth_profile` (elevation -45..45 degrees in 8 bands of ~11 degrees)
PROFILE_BINS = 8


def bearing_fraction(direction_deg: torch.Tensor) -> torch.Tensor:
    """Fractional panorama position (0..1 of the width, continuous column centre) looking at a bearing.

    Parameters
    ----------
    direction_deg : (N,) azimuths, degrees counter-clockwise from +x (any finite value)

    Returns
    -------
    (N,) float in [0, 1): ``(azimuth_to_column(direction, W) + 0.5) / (4 W)`` for every view width W.
    """
    phi = torch.remainder(-direction_deg.double(), 360.0)  # clockwise angle from +x
    k = torch.remainder(torch.floor((phi + 45.0) / 90.0), 4.0)
    beta = torch.remainder(phi - 90.0 * k + 45.0, 360.0) - 45.0  # angle within view k, [-45, 45)
    x = 0.5 * (1.0 + torch.tan(torch.deg2rad(beta)))  # 0..1 across the view
    return torch.remainder((k + x) / 4.0, 1.0).to(direction_deg.dtype if direction_deg.is_floating_point()
                                                  else torch.float32)


def bearing_sincos(direction_deg: torch.Tensor) -> torch.Tensor:
    """(N,) bearings, degrees -> (N, 2) [sin, cos]: a periodic encoding (no seam at 0/360 degrees)."""
    rad = torch.deg2rad(direction_deg.float())
    return torch.stack([torch.sin(rad), torch.cos(rad)], dim=1)


def read_columns(fmap: torch.Tensor, direction_deg: torch.Tensor, offsets: tuple[int, ...] = (-1, 0, 1)
                 ) -> torch.Tensor:
    """The columns of a panorama feature map at each sample's bearing.

    Parameters
    ----------
    fmap : (N, C, h, w) feature map of a panorama (its width spans 360 degrees, as the panorama)
    direction_deg : (N,) listener bearings, degrees
    offsets : columns read, in feature-map columns relative to the bearing's (each ``360 / w`` degrees)

    Returns
    -------
    (N, C * h * len(offsets)) -- every channel of every row at each offset, linearly interpolated between
    the two nearest columns, wrapping around the seam.
    """
    n, c, h, w = fmap.shape
    centre = bearing_fraction(direction_deg).to(fmap.dtype) * w - 0.5  # continuous column index
    out = []
    for off in offsets:
        x = centre + off
        i0 = torch.floor(x)
        t = (x - i0).view(n, 1, 1)
        i0 = torch.remainder(i0.long(), w)
        i1 = torch.remainder(i0 + 1, w)
        g0 = fmap.gather(3, i0.view(n, 1, 1, 1).expand(n, c, h, 1))[..., 0]
        g1 = fmap.gather(3, i1.view(n, 1, 1, 1).expand(n, c, h, 1))[..., 0]
        out.append(((1 - t) * g0 + t * g1).reshape(n, c * h))
    return torch.cat(out, dim=1)


def depth_profile(depth: torch.Tensor, bins: int = PROFILE_BINS) -> torch.Tensor:
    """Nearest surface per row band and column of depth panoramas.

    Parameters
    ----------
    depth : (N, 1, H, W) depth, any unit (the models' normalised depth: m / 10, 1 = no hit or >= 10 m)
    bins : row bands (H must be a multiple)

    Returns
    -------
    (N, bins, W): the minimum depth of each band of ``H / bins`` rows, per column.
    """
    hgt = depth.shape[2]
    if hgt % bins:
        raise ValueError(f"depth_profile: image height {hgt} is not a multiple of {bins} row bands")
    return -F.max_pool2d(-depth.float(), kernel_size=(hgt // bins, 1))[:, 0]


def profile_at(profile: torch.Tensor, direction_deg: torch.Tensor, half_window: int = 1) -> torch.Tensor:
    """A :func:`depth_profile` along each sample's bearing: the minimum over ``2 half_window + 1`` columns
    around the bearing's column, linearly interpolated between the two nearest column positions (so
    that the reading moves continuously with the bearing, the seam included).

    Parameters
    ----------
    profile : (N, B, W) per-panorama profiles
    direction_deg : (N,) bearings, degrees

    Returns
    -------
    (N, B) nearest depth per row band along the bearing (the profile's unit).
    """
    n, b, w = profile.shape
    x = bearing_fraction(direction_deg).to(profile.dtype) * w - 0.5  # continuous column index
    i0 = torch.floor(x)
    t = (x - i0).view(n, 1)
    i0 = i0.long()

    def window_min(centre: torch.Tensor) -> torch.Tensor:
        cols = torch.stack([torch.remainder(centre + d, w) for d in range(-half_window, half_window + 1)], dim=1)
        return profile.gather(2, cols.view(n, 1, -1).expand(n, b, cols.shape[1])).min(dim=2).values

    return (1 - t) * window_min(i0) + t * window_min(i0 + 1)


def log_ratio(depth_m: torch.Tensor, distance_m: torch.Tensor, limit: float = 3.0) -> torch.Tensor:
    """``log(depth / distance)`` clamped to +-``limit``: > 0 when the view reaches past the listener."""
    r = distance_m.clamp_min(0.05).view(-1, *([1] * (depth_m.dim() - 1)))
    return torch.log(depth_m.clamp_min(0.05) / r).clamp(-limit, limit)
