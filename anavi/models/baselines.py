"""The paper's non-visual baselines (Heuristic, DisLinReg, DirDisMLP), the look models' distance law alone
(DistanceLaw) and a reference row, OracleGeometry.

All take the normalised direction-distance input ``dirdis`` (N, 2) = [direction_deg / 360,
distance_m / 10] and return the normalised label ``y_hat`` = max dB / 128, shape (N, 1).
:class:`OracleGeometry` also takes the pair's map geometry ``geo`` (N, 3) = [line of sight (0/1),
same room (0/1), log10 geodesic distance / m] (:data:`GEOMETRY_KEYS`): what a robot with a map of the
building would know, the yardstick of how much of the geometry a visual model recovers.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from anavi.models.bins import DB_RANGE

__all__ = ["GEOMETRY_KEYS", "MIN_DISTANCE_M", "DirDisMlp", "DisLinReg", "DistanceLaw", "Heuristic", "OracleGeometry", "heuristic_db"]

#: columns of the geometry input ``geo`` (and of the auxiliary targets of the direction-aware models)
GEOMETRY_KEYS = ("line_of_sight", "same_room", "log10_geodesic_m")

MIN_DISTANCE_M = 0.1  # the heuristic clips r to >= 0.1 m (the law diverges at r = 0): at most 140 dB


def heuristic_db(r_m: float | np.ndarray) -> np.ndarray:
    """Free-field spherical spreading: ``120 - 20 log10(r)`` dB (120 dB at 1 m).

    Parameters
    ----------
    r_m : float or (N,) array, robot -> listener distance, m; clipped to >= 0.1 m
        (:data:`MIN_DISTANCE_M`) so that r = 0 gives 140 dB instead of infinity.

    Returns
    -------
    float64 array of the shape of ``r_m``, dB (not clipped to [0, 128]).
    """
    r = np.asarray(r_m, dtype=np.float64)
    if np.isnan(r).any() or (r < 0).any():
        raise ValueError("heuristic_db: r_m must be >= 0 and not NaN")
    return 120.0 - 20.0 * np.log10(np.maximum(r, MIN_DISTANCE_M))


class Heuristic(nn.Module):
    """:func:`heuristic_db` as a module: ``y_hat = heuristic_db(10 * dirdis[:, 1]) / 128``, no parameters."""

    def forward(self, dirdis: torch.Tensor, image: torch.Tensor | None = None) -> torch.Tensor:
        r = torch.clamp(dirdis[:, 1:2] * 10.0, min=MIN_DISTANCE_M)
        return (120.0 - 20.0 * torch.log10(r)) / DB_RANGE


class DisLinReg(nn.Module):
    """Linear regression on distance: ``y_hat = a + b * r / 10``, fitted in closed form by :meth:`fit`."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("coef", torch.zeros(2))  # (a, b)

    def fit(self, dirdis: torch.Tensor, y: torch.Tensor) -> DisLinReg:
        """Least squares (``torch.linalg.lstsq``) of ``y`` (N,) on ``[1, dirdis[:, 1]]``."""
        x = dirdis[:, 1].double()
        if x.numel() < 2:
            raise ValueError("DisLinReg.fit: needs at least 2 samples")
        a = torch.stack([torch.ones_like(x), x], dim=1)
        sol = torch.linalg.lstsq(a, y.double().reshape(-1, 1), driver="gelsd").solution.reshape(2)
        self.coef.copy_(sol.to(self.coef.dtype))
        return self

    def forward(self, dirdis: torch.Tensor, image: torch.Tensor | None = None) -> torch.Tensor:
        return self.coef[0] + self.coef[1] * dirdis[:, 1:2]


class DistanceLaw(nn.Module):
    """The direction-aware models' distance law alone: ``y_hat = a + b r / 10 + c log10 r`` (r in m, clamped to
    >= 0.05 m), fitted in closed form by :meth:`fit` on the training labels exactly as
    :meth:`anavi.models.nets.LookNet.fit_base` fits the law those models correct -- so the vision claims'
    comparison with it isolates what the images add."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("coef", torch.zeros(3))  # (a, b, c)

    @staticmethod
    def features(dirdis: torch.Tensor) -> torch.Tensor:
        """(N, 2) [direction / 360, distance / 10 m] -> (N, 3) float64 [1, r / 10, log10 r]."""
        r = (dirdis[:, 1].double() * 10.0).clamp_min(0.05)
        return torch.stack([torch.ones_like(r), r / 10.0, torch.log10(r)], dim=1)

    def fit(self, dirdis: torch.Tensor, y: torch.Tensor) -> DistanceLaw:
        """Least squares (``torch.linalg.lstsq``) of ``y`` (N,) (dB / 128) on :meth:`features`."""
        if dirdis.shape[0] < 3:
            raise ValueError("DistanceLaw.fit: needs at least 3 samples")
        sol = torch.linalg.lstsq(self.features(dirdis), y.double().reshape(-1, 1), driver="gelsd").solution
        self.coef.copy_(sol.reshape(3).to(self.coef.dtype))
        return self

    def forward(self, dirdis: torch.Tensor, image: torch.Tensor | None = None) -> torch.Tensor:
        return (self.features(dirdis) @ self.coef.double()).to(dirdis.dtype).reshape(-1, 1)


class DirDisMlp(nn.Module):
    """DirDisMLP: 2 -> 8 -> 8 -> 1, each hidden layer Linear -> BatchNorm1d -> ReLU."""

    def __init__(self) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(2, 8), nn.BatchNorm1d(8), nn.ReLU(),
            nn.Linear(8, 8), nn.BatchNorm1d(8), nn.ReLU(),
            nn.Linear(8, 1),
        )

    def forward(self, dirdis: torch.Tensor, image: torch.Tensor | None = None) -> torch.Tensor:
        return self.net(dirdis)


class OracleGeometry(nn.Module):
    """Least squares of ``y`` on distance and map geometry, fitted in closed form by :meth:`fit`.

    Features: 1, log10 r, line of sight, same room without line of sight, log10(geodesic / r) (how much
    longer the walk than the straight line) and log10 r times each of the two path flags (a different
    fall-off with distance per path type); r = ``10 * dirdis[:, 1]`` m, clipped to >= 0.1 m.
    ``forward(dirdis, geo)``: ``geo`` (N, 3) as :data:`GEOMETRY_KEYS`.
    """

    N_FEATURES = 7

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("coef", torch.zeros(self.N_FEATURES))

    @staticmethod
    def features(dirdis: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        """(N, 7) float64 design matrix of :class:`OracleGeometry`."""
        lr = torch.log10(torch.clamp(dirdis[:, 1].double() * 10.0, min=MIN_DISTANCE_M))
        los = geo[:, 0].double()
        same = geo[:, 1].double() * (1.0 - los)
        detour = geo[:, 2].double() - lr
        return torch.stack([torch.ones_like(lr), lr, los, same, detour, los * lr, same * lr], dim=1)

    def fit(self, dirdis: torch.Tensor, geo: torch.Tensor, y: torch.Tensor) -> OracleGeometry:
        """Least squares (``torch.linalg.lstsq``, minimum norm) of ``y`` (N,) on :meth:`features`."""
        if dirdis.shape[0] < 2:
            raise ValueError("OracleGeometry.fit: needs at least 2 samples")
        a = self.features(dirdis, geo)
        sol = torch.linalg.lstsq(a, y.double().reshape(-1, 1), driver="gelsd").solution.reshape(-1)
        self.coef.copy_(sol.to(self.coef.dtype))
        return self

    def forward(self, dirdis: torch.Tensor, geo: torch.Tensor | None = None) -> torch.Tensor:
        if geo is None:
            raise ValueError("oracle_geometry needs the pair's map geometry (line of sight, same room, geodesic "
                             "distance): it is a reference row, not a model of what the robot sees")
        return (self.features(dirdis, geo) @ self.coef.double()).to(dirdis.dtype).reshape(-1, 1)
