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
import torch
import torch.nn.functional as F
from torch.utils.data import Dataset

from anavi import vision
from anavi.models.bins import DB_RANGE, db_to_bin
from anavi.models.nets import IMAGE_MODELS, image_channels, n_bins

if TYPE_CHECKING:  # pyarrow (1 s with its dataset module) is imported where tables are read: not by predict
    import pyarrow as pa

    from anavi.models.train import ModelSpec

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
    want_rgb = name in IMAGE_MODELS and name != "pano_depth"
    want_depth = name in ("pano_depth", "pano_rgbd")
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


class AnpDataset(Dataset):
    """Samples of one split: ``{"dirdis": (2,), "y": (), "bin": () int64, "image": (C, h, w)}``.

    Parameters
    ----------
    labels : ``labels`` table (``anavi.schemas.labels_schema``) of the samples
    views : ``views`` table (``anavi.schemas.VIEWS``) holding (at least) every ``pose_id`` of ``labels``;
        may be None for the non-visual models
    spec : :class:`anavi.models.train.ModelSpec`

    Attributes
    ----------
    dirdis : (N, 2) float32 tensor, [direction_deg / 360, distance_m / 10]
    y : (N,) float32 tensor, max_db / 128 in [0, 1]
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
        self.rgb: torch.Tensor | None = None
        self.depth: torch.Tensor | None = None
        self.image_index = torch.zeros(len(db), dtype=torch.int64)
        self.n_images = 0
        self.n_decoded = 0
        if self.name in IMAGE_MODELS:
            self._load_images(labels, views)

    def _load_images(self, labels: pa.Table, views: pa.Table | None) -> None:
        if views is None:
            raise DataError(f"model {self.name}: a views table is required")
        view_pose = views.column("pose_id").to_pylist()
        view_row = {p: i for i, p in enumerate(view_pose)}
        poses = labels.column("pose_id").to_pylist()
        missing = sorted({p for p in poses if p not in view_row})
        if missing:
            raise DataError(f"views: no panorama for {len(missing)} pose_id(s) of the labels, e.g. {missing[0]!r}")
        unique = list(dict.fromkeys(poses))
        import pyarrow as pa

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
            self.rgb = torch.stack(rgbs)
        if depths and depths[0] is not None:
            self.depth = torch.stack(depths)
        self.n_images = len(rgbs)

    def _decode(self, pose_id: str, row: dict):
        try:
            pano = vision.decode_panorama(row)
        except ValueError as err:
            raise DataError(f"views: pose_id {pose_id!r}: {err}") from None
        self.n_decoded += 1
        return pano

    @property
    def channels(self) -> int:
        return image_channels(self.name)

    def images(self, index: torch.Tensor | np.ndarray | list[int]) -> torch.Tensor:
        """Normalised model input of stored images ``index`` (rows of the image store): (n, C, h, w) float32."""
        idx = torch.as_tensor(index, dtype=torch.int64)
        return normalise_images(None if self.rgb is None else self.rgb[idx],
                                None if self.depth is None else self.depth[idx])

    def __len__(self) -> int:
        return len(self.sample_ids)

    def __getitems__(self, indices: list[int]) -> dict[str, torch.Tensor]:
        idx = torch.as_tensor(indices, dtype=torch.int64)
        out = {"dirdis": self.dirdis[idx], "y": self.y[idx], "bin": self.bins[idx]}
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
    import pyarrow.compute as pc
    import pyarrow.dataset as pads

    from anavi.acoustics.labels import PARAMETER_KEYS
    from anavi.io import read_dataset, samples_dir
    from anavi.schemas import VIEWS, labels_schema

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
    import pyarrow.dataset as pads

    from anavi.acoustics.labels import PARAMETER_KEYS
    from anavi.io import read_dataset, samples_dir
    from anavi.schemas import VIEWS, labels_schema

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
