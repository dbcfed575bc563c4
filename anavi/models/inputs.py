"""Checks of the inputs a user gives a trained model, and the range of inputs it was trained on.

* :func:`check_panorama`, :func:`check_depth` -- a panorama is four 90-degree views side by side, so
  it is about 4 x as wide as high (exactly: the model's ``image_width / image_height``); depth is
  metres along each pixel's ray, ``> 0``, with ``inf`` where the ray hits nothing (the convention of
  :mod:`anavi.vision.render`).  Anything else is a ``ValueError`` naming the input.
* :class:`TrainRange` -- the distances and directions of a model's training samples, stored in its
  checkpoint at train time; :meth:`TrainRange.outside` words the queries that lie outside it, which
  :func:`warn_outside` issues as an :class:`OutOfRangeWarning` (a prediction there is an extrapolation,
  not an error).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["ASPECT_TOLERANCE", "SECTOR_DEG", "OutOfRangeWarning", "TrainRange", "check_depth", "check_panorama",
           "warn_outside"]

ASPECT_TOLERANCE = 0.05  # relative deviation of width / height from the model's input aspect that is accepted
SECTOR_DEG = 10.0  # directions are covered in sectors of this width (deg)
N_SECTORS = round(360.0 / SECTOR_DEG)


class OutOfRangeWarning(UserWarning):
    """A distance or direction outside those a model was trained on: the prediction extrapolates."""


def _check_aspect(shape: tuple[int, ...], aspect: float, what: str) -> None:
    h, w = int(shape[0]), int(shape[1])
    if h < 1 or w < 4:
        raise ValueError(f"{what}: {w}x{h} px is too small for a panorama of four views")
    if abs(w / h / aspect - 1.0) > ASPECT_TOLERANCE:
        eg_h = 64
        raise ValueError(f"{what}: {w}x{h} px is not a panorama of four 90-degree views side by side, "
                         f"which is {aspect:g} x as wide as high (e.g. {round(aspect * eg_h)}x{eg_h})")


def check_panorama(rgb: np.ndarray, aspect: float = 4.0, what: str = "panorama") -> None:
    """Raise ``ValueError`` unless ``rgb`` is an (H, W, 3) uint8 panorama with ``W / H`` within 5 % of ``aspect``.

    Parameters
    ----------
    rgb : (H, W, 3) uint8 image
    aspect : expected width / height (4 for four square 90-degree views; a model's
        ``image_width / image_height``)
    what : name of the input in the message (a file name)
    """
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ValueError(f"{what}: a panorama must be (H, W, 3) uint8 RGB, got shape {a.shape} {a.dtype}")
    _check_aspect(a.shape, aspect, what)


def check_depth(depth_m: np.ndarray, aspect: float = 4.0, what: str = "depth") -> None:
    """Raise ``ValueError`` unless ``depth_m`` is an (H, W) depth panorama of values > 0 m or ``inf`` (no hit).

    Parameters
    ----------
    depth_m : (H, W) float, metres along each pixel's ray; ``+inf`` where the ray hits nothing
    aspect : expected width / height, as for :func:`check_panorama`
    what : name of the input in the message
    """
    d = np.asarray(depth_m)
    if d.ndim != 2:
        raise ValueError(f"{what}: depth must be one channel (H, W), got shape {d.shape}")
    if not np.issubdtype(d.dtype, np.number) or np.issubdtype(d.dtype, np.complexfloating):
        raise ValueError(f"{what}: depth must be real numbers (m), got dtype {d.dtype}")
    _check_aspect(d.shape, aspect, what)
    d = d.astype(np.float64, copy=False)
    bad = ~(d > 0)  # NaN, -inf, 0 and negative values; +inf (no hit) passes
    if bad.any():
        r, c = np.unravel_index(int(np.argmax(bad)), d.shape)
        raise ValueError(f"{what}: {int(bad.sum())} of {d.size} depth values are not > 0 m "
                         f"(e.g. {d[r, c]:g} at row {r}, column {c}); depth is metres along the ray, inf where "
                         "nothing is hit")


def _fmt_deg(a: float, b: float) -> str:
    return f"{a:g}-{b:g} deg"


@dataclass(frozen=True)
class TrainRange:
    """Distances and directions of a model's training samples.

    Attributes
    ----------
    distance_m : (min, max) training distance, m
    direction_deg : (min, max) training direction in [0, 360), degrees CCW from the scene's +x axis
    direction_sectors : (36,) training samples per 10-degree sector ``[10 k, 10 k + 10)``
    n_samples : number of training samples
    """

    distance_m: tuple[float, float]
    direction_deg: tuple[float, float]
    direction_sectors: tuple[int, ...]
    n_samples: int

    @classmethod
    def of(cls, direction_deg: np.ndarray, distance_m: np.ndarray) -> TrainRange:
        """The range of (N,) training directions (deg, any finite value; taken mod 360) and distances (m)."""
        dirs = np.mod(np.asarray(direction_deg, dtype=np.float64).ravel(), 360.0)
        dist = np.asarray(distance_m, dtype=np.float64).ravel()
        if dirs.size == 0 or dirs.size != dist.size:
            raise ValueError("TrainRange: needs as many directions as distances, at least one")
        sectors = np.bincount(np.minimum((dirs // SECTOR_DEG).astype(np.int64), N_SECTORS - 1),
                              minlength=N_SECTORS)
        return cls((float(dist.min()), float(dist.max())), (float(dirs.min()), float(dirs.max())),
                   tuple(int(n) for n in sectors), int(dirs.size))

    def to_dict(self) -> dict:
        """Plain lists and numbers (what checkpoints and ``summary.json`` store)."""
        return {"distance_m": list(self.distance_m), "direction_deg": list(self.direction_deg),
                "direction_sectors": list(self.direction_sectors), "n_samples": self.n_samples}

    @classmethod
    def from_dict(cls, d: dict | None) -> TrainRange | None:
        """Inverse of :meth:`to_dict`; None for None (a checkpoint written before ranges were stored)."""
        if not d:
            return None
        return cls(tuple(float(v) for v in d["distance_m"]), tuple(float(v) for v in d["direction_deg"]),
                   tuple(int(v) for v in d["direction_sectors"]), int(d["n_samples"]))

    def empty_sectors(self, direction_deg: np.ndarray) -> np.ndarray:
        """(D,) bool: the directions (deg, taken mod 360) that fall in a sector without training samples."""
        k = np.minimum((np.mod(np.asarray(direction_deg, dtype=np.float64), 360.0) // SECTOR_DEG).astype(np.int64),
                       N_SECTORS - 1)
        return np.asarray(self.direction_sectors)[k] == 0

    def outside(self, direction_deg: np.ndarray, distance_m: np.ndarray) -> list[str]:
        """Sentences naming the queried distances and directions that lie outside this range (empty: none).

        Parameters
        ----------
        direction_deg : (D,) queried directions, degrees (taken mod 360)
        distance_m : (R,) queried distances, m
        """
        out = []
        dist = np.asarray(distance_m, dtype=np.float64).ravel()
        lo, hi = self.distance_m
        far = (dist < lo) | (dist > hi)
        trained = f"the model was trained on distances {lo:.2f}-{hi:.2f} m"
        if far.any():
            if dist.size == 1:
                out.append(f"distance {dist[0]:.3g} m lies outside the training range: {trained}; "
                           "the prediction is an extrapolation")
            else:
                out.append(f"{int(far.sum())} of {dist.size} distances ({dist[far].min():.3g}-{dist[far].max():.3g} m) "
                           f"lie outside the training range: {trained}")
        dirs = np.mod(np.asarray(direction_deg, dtype=np.float64).ravel(), 360.0)
        empty = self.empty_sectors(dirs)
        if empty.any():
            n_cov = sum(1 for n in self.direction_sectors if n)
            covered = f"its {self.n_samples} training samples cover {n_cov} of {N_SECTORS} {SECTOR_DEG:g}-degree sectors"
            if dirs.size == 1:
                k = int(dirs[0] // SECTOR_DEG)
                out.append(f"direction {dirs[0]:g} deg lies in a sector without training samples "
                           f"({_fmt_deg(SECTOR_DEG * k, SECTOR_DEG * (k + 1))}): {covered}")
            else:
                out.append(f"{int(empty.sum())} of {dirs.size} directions lie in sectors without training samples: "
                           f"{covered}")
        return out


def warn_outside(train_range: TrainRange | dict | None, direction_deg, distance_m, model: str,
                 stacklevel: int = 3) -> None:
    """Issue an :class:`OutOfRangeWarning` per sentence of :meth:`TrainRange.outside` (nothing without a range)."""
    r = TrainRange.from_dict(train_range) if isinstance(train_range, dict) or train_range is None else train_range
    if r is None:
        return
    for msg in r.outside(direction_deg, distance_m):
        warnings.warn(f"{model}: {msg}", OutOfRangeWarning, stacklevel=stacklevel)
