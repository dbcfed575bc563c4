"""Datasets over the pipeline's ``labels`` and ``views`` shards for the ANP models.

Inputs are normalised as in the paper: ``dirdis = [direction_deg / 360, distance_m / 10]``; RGB with
the ImageNet mean/std; depth as ``clip(depth_m, 0, 10) / 10`` with ``inf`` (no hit) -> 1.  The target
is ``y = max_db / 128`` clamped to [0, 1].

Panoramas are decoded once per ``pose_id`` and resized once to the spec's ``image_height`` x
``image_width`` (bilinear, antialiased), then kept in memory as uint8 (RGB) / float16 (depth)
tensors.  The ``ego`` model's image is the 90-degree window :func:`anavi.vision.ego_crop` of the
full-resolution panorama (view width = panorama width / 4), resized to ``image_height`` x
``image_width // 4`` (one quarter of the panorama, i.e. the same pixel density).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as pads
import torch
import torch.nn.functional as F
from torch.utils.data import Dataset

from anavi import vision
from anavi.acoustics.labels import PARAMETER_KEYS
from anavi.io import read_dataset, samples_dir
from anavi.models.bins import DB_RANGE, db_to_bin
from anavi.models.nets import DEPTH_MODELS, IMAGE_MODELS, image_channels, n_bins
from anavi.schemas import VIEWS, labels_schema

if TYPE_CHECKING:  # pyarrow (1 s with its dataset module) is imported where tables are read: not by predict
    import pyarrow as pa

    from anavi.config import ModelSpec

__all__ = ["IMAGENET_MEAN", "IMAGENET_STD", "MAX_DEPTH_M", "AnpDataset", "DataError", "load_sample", "load_split",
           "prepare_image"]

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
MAX_DEPTH_M = 10.0


class DataError(ValueError):
    """Labels or views that cannot be turned into model inputs; the message names the sample or pose."""


def _resize(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """(C, H, W) float -> (C, h, w) float, bilinear with antialiasing (identity at equal size)."""
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    return F.interpolate(x[None], size=size, mode="bilinear", antialias=True, align_corners=False)[0]


def _depth_norm(depth_m: np.ndarray) -> np.ndarray:
    d = np.asarray(depth_m, dtype=np.float32)
    d = np.where(np.isfinite(d), np.clip(d, 0.0, MAX_DEPTH_M), MAX_DEPTH_M)  # inf (no hit) -> 10 m; NaN too
    return d / MAX_DEPTH_M


def prepare_image(name: str, size: tuple[int, int], rgb: np.ndarray | None = None,
                  depth_m: np.ndarray | None = None, direction_deg: float | None = None
                  ) -> tuple[torch.Tensor | None, torch.Tensor | None]:
    """Stored (not yet ImageNet-normalised) image tensors of one panorama for a model.

    Parameters
    ----------
    name : model name (see :data:`anavi.models.nets.MODEL_NAMES`)
    size : (image_height, image_width) of the panorama input, px
    rgb : (H, 4W, 3) uint8 panorama, needed by every model but ``pano_depth``
    depth_m : (H, 4W) float depth, m (inf: no hit), needed by ``pano_depth`` / ``pano_rgbd``
    direction_deg : listener direction, degrees; the ``ego`` model crops with :func:`anavi.vision.ego_crop`

    Returns
    -------
    (rgb (3, h, w) uint8 or None, depth (1, h, w) float16 in [0, 1] or None)
    """
    want_rgb = name in IMAGE_MODELS and image_channels(name) != 1
    want_depth = name in DEPTH_MODELS
    h, w = int(size[0]), int(size[1])
    rgb_t = depth_t = None
    if want_rgb:
        if rgb is None:
            raise DataError(f"model {name}: an RGB panorama is required")
        img = np.asarray(rgb)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise DataError(f"model {name}: panorama rgb must be (H, W, 3) uint8, got {img.shape} {img.dtype}")
        if name == "ego":
            if img.shape[1] % 4:
                raise DataError(f"model ego: panorama width {img.shape[1]} is not 4 x view width")
            img = vision.ego_crop(img, float(direction_deg), img.shape[1] // 4)
            w = max(1, w // 4)
        x = torch.from_numpy(np.array(img, dtype=np.float32)).permute(2, 0, 1)
        rgb_t = _resize(x, (h, w)).round().clamp(0, 255).to(torch.uint8)
    if want_depth:
        if depth_m is None:
            raise DataError(f"model {name}: a depth panorama is required")
        d = np.asarray(depth_m)
        if d.ndim != 2:
            raise DataError(f"model {name}: depth_m must be (H, W), got {d.shape}")
        depth_t = _resize(torch.from_numpy(_depth_norm(d))[None], (h, w)).clamp(0, 1).to(torch.float16)
    return rgb_t, depth_t


def normalise_images(rgb: torch.Tensor | None, depth: torch.Tensor | None) -> torch.Tensor:
    """Model input from stored tensors: (N, 3, h, w) uint8 and/or (N, 1, h, w) float16 -> (N, C, h, w) float32.

    RGB is scaled to [0, 1] and normalised with the ImageNet mean/std; depth is used as stored ([0, 1]).
    """
    parts = []
    if rgb is not None:
        mean = torch.tensor(IMAGENET_MEAN, device=rgb.device).view(1, 3, 1, 1)
        std = torch.tensor(IMAGENET_STD, device=rgb.device).view(1, 3, 1, 1)
        parts.append((rgb.float() / 255.0 - mean) / std)
    if depth is not None:
        parts.append(depth.float())
    return torch.cat(parts, dim=1)


def _geometry(labels: pa.Table, sample_ids: list[str]) -> torch.Tensor:
    """(N, 3) float32 [line of sight, same room, log10 geodesic / m] of the labels rows (the oracle's input and
    the direction-aware models' auxiliary targets); NaN columns when the table lacks them."""
    names = labels.column_names
    n = labels.num_rows
    if not {"line_of_sight", "same_room", "geodesic_m"} <= set(names):
        return torch.full((n, 3), float("nan"))
    los = labels.column("line_of_sight").to_numpy(zero_copy_only=False).astype(np.float32)
    same = labels.column("same_room").to_numpy(zero_copy_only=False).astype(np.float32)
    geo = labels.column("geodesic_m").to_numpy(zero_copy_only=False).astype(np.float64)
    if not np.isfinite(geo).all():
        bad = int(np.argmax(~np.isfinite(geo)))
        raise DataError(f"labels: sample {sample_ids[bad]!r} has non-finite geodesic_m")
    return torch.from_numpy(np.stack([los, same, np.log10(np.maximum(geo, 0.1)).astype(np.float32)], 1))


class AnpDataset(Dataset):
    """Samples of one split: ``{"dirdis": (2,), "y": (), "bin": () int64, "image": (C, h, w)}``.

    Parameters
    ----------
    labels : ``labels`` table (``anavi.schemas.labels_schema``) of the samples
    views : ``views`` table (``anavi.schemas.VIEWS``) holding (at least) every ``pose_id`` of ``labels``;
        may be None for the non-visual models
    spec : :class:`anavi.config.ModelSpec`

    Attributes
    ----------
    dirdis : (N, 2) float32 tensor, [direction_deg / 360, distance_m / 10]
    y : (N,) float32 tensor, max_db / 128 in [0, 1]
    gains : (N, K) float64 tensor, the octave transfer gains re free field at 1 m (``gain_db_<fc>`` columns, dB;
        K = 0 for labels without them); gain_keys : their column names
    bins : (N,) int64 tensor, class of max_db for ``pano_ceM`` (zeros otherwise)
    image_index : (N,) int64 tensor, row of the sample's image in the stored image tensors
    n_images : number of stored images (unique pose_ids; one per sample for ``ego``)
    sample_ids : list of the N sample ids

    ``__getitems__`` gathers a whole batch at once (used by ``torch.utils.data.DataLoader``).
    """

    def __init__(self, labels: pa.Table, views: pa.Table | None, spec: ModelSpec) -> None:
        self.name = spec.name
        self.size = (int(spec.image_height), int(spec.image_width))
        self.sample_ids = labels.column("sample_id").to_pylist()
        dist = labels.column("distance_m").to_numpy().astype(np.float64)
        dirn = labels.column("direction_deg").to_numpy().astype(np.float64)
        db = labels.column("max_db").to_numpy().astype(np.float64)
        for field, v in (("distance_m", dist), ("direction_deg", dirn), ("max_db", db)):
            bad = ~np.isfinite(v)
            if bad.any():
                raise DataError(f"labels: sample {self.sample_ids[int(np.argmax(bad))]!r} has non-finite {field}")
        if (dist < 0).any():
            raise DataError(f"labels: sample {self.sample_ids[int(np.argmax(dist < 0))]!r} has negative distance_m")
        self.direction_deg = np.mod(dirn, 360.0)
        self.distance_m = dist
        self.max_db = db
        self.dirdis = torch.from_numpy(np.stack([self.direction_deg / 360.0, dist / 10.0], 1).astype(np.float32))
        self.y = torch.from_numpy(np.clip(db / DB_RANGE, 0.0, 1.0).astype(np.float32))
        m = n_bins(self.name)
        self.bins = torch.from_numpy(db_to_bin(db, m) if m else np.zeros(len(db), dtype=np.int64))
        self.geo = _geometry(labels, self.sample_ids)
        self.gain_keys = tuple(c for c in labels.column_names if c.startswith("gain_db_"))
        self.gains = torch.from_numpy(np.stack(
            [labels.column(k).to_numpy(zero_copy_only=False).astype(np.float64) for k in self.gain_keys], 1)
            if self.gain_keys else np.zeros((len(db), 0)))
        self._rgb: torch.Tensor | None = None
        self._depth: torch.Tensor | None = None
        self._digest = None
        self._views = None
        self.image_index = torch.zeros(len(db), dtype=torch.int64)
        self.n_images = 0
        self.n_decoded = 0
        self.image_keys: list[str] = []  # what each stored image is (pose_id, or pose_id@direction for ego)
        self._pending: tuple[pa.Table, pa.Table] | None = None
        if self.name in IMAGE_MODELS:
            self._index_images(labels, views)

    def _index_images(self, labels: pa.Table, views: pa.Table | None) -> None:
        """Which image each sample uses; the panoramas are decoded on first use (:meth:`images`), so that a
        frozen encoder's cached features need no decoding at all."""
        if views is None:
            raise DataError(f"model {self.name}: a views table is required")
        poses = labels.column("pose_id").to_pylist()
        have = set(views.column("pose_id").to_pylist())
        missing = sorted({p for p in poses if p not in have})
        if missing:
            raise DataError(f"views: no panorama for {len(missing)} pose_id(s) of the labels, e.g. {missing[0]!r}")
        if self.name == "ego":
            self.image_keys = [f"{p}@{d:.6f}" for p, d in zip(poses, self.direction_deg)]
            by_pose: dict[str, list[int]] = {}
            for i, p in enumerate(poses):
                by_pose.setdefault(p, []).append(i)
            order = np.zeros(len(poses), dtype=np.int64)
            k = 0
            for p in dict.fromkeys(poses):
                for i in by_pose[p]:
                    order[i] = k
                    k += 1
            self.image_index = torch.from_numpy(order)
            self.image_keys = [self.image_keys[i] for i in np.argsort(order, kind="stable")]
        else:
            unique = list(dict.fromkeys(poses))
            per_pose = {p: i for i, p in enumerate(unique)}
            self.image_keys = unique
            self.image_index = torch.tensor([per_pose[p] for p in poses], dtype=torch.int64)
        self.n_images = len(self.image_keys)
        self._pending = (labels, views)
        self._digest: str | None = None
        self._views = views

    def content_digest(self) -> str:
        """SHA-256 (hex) of what the stored images are made of: the image keys (pose ids; with the
        direction for ``ego``) and the panoramas' stored bytes (PNG and depth) -- the features cache key."""
        if self._digest is None:
            import hashlib

            import pyarrow as pa

            h = hashlib.sha256("\x1f".join(self.image_keys).encode())
            if self._views is not None:
                rows = {p: i for i, p in enumerate(self._views.column("pose_id").to_pylist())}
                unique = list(dict.fromkeys(k.split("@", 1)[0] for k in self.image_keys))
                need = self._views.take(pa.array([rows[p] for p in unique], type=pa.int64()))
                for col in ("rgb_png", "depth_f16"):
                    for v in need.column(col).to_pylist():
                        h.update(hashlib.sha256(v).digest())
            self._digest = h.hexdigest()
        return self._digest

    def ensure_images(self) -> None:
        """Decode and resize the panoramas now (once)."""
        if self._pending is not None:
            labels, views = self._pending
            self._pending = None
            self._load_images(labels, views)

    def _load_images(self, labels: pa.Table, views: pa.Table) -> None:
        view_pose = views.column("pose_id").to_pylist()
        view_row = {p: i for i, p in enumerate(view_pose)}
        poses = labels.column("pose_id").to_pylist()
        unique = list(dict.fromkeys(poses))

        need = views.take(pa.array([view_row[p] for p in unique], type=pa.int64()))
        cols = [c for c in ("height_px", "width_px", "rgb_png", "depth_f16", "material_ids_i16",
                            "category_ids_i16", "camera_x", "camera_y", "camera_z", "pitch_deg")
                if c in need.column_names]
        need = need.select(cols).to_pylist()
        per_pose = {p: i for i, p in enumerate(unique)}
        rgbs, depths = [], []
        if self.name == "ego":  # one crop per sample, cut from the full-resolution panorama
            by_pose: dict[str, list[int]] = {}
            for i, p in enumerate(poses):
                by_pose.setdefault(p, []).append(i)
            order = np.zeros(len(poses), dtype=np.int64)
            k = 0
            for p, row in zip(unique, need):
                pano = self._decode(p, row)
                for i in by_pose[p]:
                    r, _ = prepare_image(self.name, self.size, rgb=pano.rgb, direction_deg=self.direction_deg[i])
                    rgbs.append(r)
                    order[i] = k
                    k += 1
            self.image_index = torch.from_numpy(order)
        else:
            for p, row in zip(unique, need):
                pano = self._decode(p, row)
                r, d = prepare_image(self.name, self.size, rgb=pano.rgb, depth_m=pano.depth_m)
                rgbs.append(r)
                depths.append(d)
            self.image_index = torch.tensor([per_pose[p] for p in poses], dtype=torch.int64)
        if rgbs and rgbs[0] is not None:
            self._rgb = torch.stack(rgbs)
        if depths and depths[0] is not None:
            self._depth = torch.stack(depths)
        self.n_images = len(rgbs)

    def _decode(self, pose_id: str, row: dict):
        try:
            pano = vision.decode_panorama(row)
        except ValueError as err:
            raise DataError(f"views: pose_id {pose_id!r}: {err}") from None
        self.n_decoded += 1
        return pano

    @property
    def rgb(self) -> torch.Tensor | None:
        """(n_images, 3, h, w) uint8 stored RGB images (decoded on first use), or None."""
        self.ensure_images()
        return self._rgb

    @property
    def depth(self) -> torch.Tensor | None:
        """(n_images, 1, h, w) float16 stored depth in [0, 1] (m / 10; decoded on first use), or None."""
        self.ensure_images()
        return self._depth

    @property
    def channels(self) -> int:
        return image_channels(self.name)

    def images(self, index: torch.Tensor | np.ndarray | list[int]) -> torch.Tensor:
        """Normalised model input of stored images ``index`` (rows of the image store): (n, C, h, w) float32."""
        idx = torch.as_tensor(index, dtype=torch.int64)
        rgb, depth = self.rgb, self.depth
        return normalise_images(None if rgb is None else rgb[idx], None if depth is None else depth[idx])

    def __len__(self) -> int:
        return len(self.sample_ids)

    def __getitems__(self, indices: list[int]) -> dict[str, torch.Tensor]:
        idx = torch.as_tensor(indices, dtype=torch.int64)
        out = {"dirdis": self.dirdis[idx], "y": self.y[idx], "bin": self.bins[idx], "geo": self.geo[idx]}
        if self.n_images:
            out["image"] = self.images(self.image_index[idx])
        return out

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {k: v[0] for k, v in self.__getitems__([int(i)]).items()}


def load_split(labels_dir: str | Path, views_dir: str | Path | None, split: str
               ) -> tuple[pa.Table, pa.Table | None]:
    """Read one split of the ``labels`` and ``views`` stage outputs (their ``samples`` hive datasets).

    Parameters
    ----------
    labels_dir, views_dir : the stage folders (``data/labels``, ``data/views``); ``views_dir`` None skips views
    split : ``train``, ``val`` or ``test``

    Returns
    -------
    (labels, views): the split's labels, and the views rows of the pose_ids the labels use (None when
    ``views_dir`` is None).

    Raises
    ------
    DataError
        When the split has no labels or views lack a pose_id (``SchemaError`` of ``anavi.io``
        propagates for files of another schema version).
    """
    where = pads.field("split") == split
    labels = read_dataset(samples_dir(labels_dir), labels_schema(PARAMETER_KEYS), filter=where)
    if labels.num_rows == 0:
        raise DataError(f"{samples_dir(labels_dir)}: no labels for split {split!r}")
    if views_dir is None:
        return labels, None
    views = read_dataset(samples_dir(views_dir), VIEWS, filter=where)
    poses = pc.unique(labels.column("pose_id"))
    views = views.filter(pc.is_in(views.column("pose_id"), value_set=poses))
    have = set(views.column("pose_id").to_pylist())
    missing = [p for p in poses.to_pylist() if p not in have]
    if missing:
        raise DataError(f"{samples_dir(views_dir)}: no views for {len(missing)} pose_id(s) of split {split!r}, "
                        f"e.g. {missing[0]!r}")
    return labels, views


def load_sample(labels_dir: str | Path, views_dir: str | Path | None, sample_id: str) -> tuple[dict, dict | None]:
    """One sample of the ``labels`` stage output and the ``views`` row of its robot position.

    Parameters
    ----------
    labels_dir, views_dir : the stage folders (``data/labels``, ``data/views``); ``views_dir`` None skips views
    sample_id : the sample's id (``home_0003-p00012-l04``)

    Returns
    -------
    (label row as a dict: distance_m, direction_deg, max_db, split, scene_id, pose_id, ...;
    the views row of its pose_id (decode with :func:`anavi.vision.decode_panorama`), or None)

    Raises
    ------
    DataError
        When no sample has that id, or its robot position has no panorama.
    """
    root = samples_dir(labels_dir)
    labels = read_dataset(root, labels_schema(PARAMETER_KEYS), filter=pads.field("sample_id") == sample_id)
    if labels.num_rows == 0:
        raise DataError(f"{root}: no sample with sample_id {sample_id!r}")
    row = labels.slice(0, 1).to_pylist()[0]
    if views_dir is None:
        return row, None
    vroot = samples_dir(views_dir)
    views = read_dataset(vroot, VIEWS, filter=pads.field("pose_id") == row["pose_id"],
                         partition={"split": row["split"], "scene_id": row["scene_id"]})
    if views.num_rows == 0:
        raise DataError(f"{vroot}: no panorama for pose_id {row['pose_id']!r} of sample {sample_id!r}")
    return row, views.slice(0, 1).to_pylist()[0]
