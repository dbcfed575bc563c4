"""Glue of the ``pretrain`` stage: the image encoder trained on the train split's renders -> ``data/pretrain/``.

``pretrain_run`` reads panoramas of the train split (``pretrain.max_panoramas``, evenly spaced by pose id)
and of the val split (``pretrain.val_panoramas``) from the ``views`` stage, trains
:class:`anavi.models.pretrain.PretrainNet` to predict per-pixel depth and category and writes

* ``encoder.pt`` -- the encoder's state dict, the inputs it serves (rgb, depth, rgbd), its image size and
  the config (``weights: sim`` of any image model loads it; ``torch.load(weights_only=True)``);
* ``metrics.csv`` -- per epoch: training losses, validation depth MAE (m) and category accuracy of RGB-only
  inputs, and the trivial predictors' (training mean depth, most frequent category);
* ``summary.json`` -- the last epoch's metrics, panorama counts, the config;
* ``predictions.png`` -- validation panoramas: RGB, true and predicted depth, true and predicted category.
"""

from __future__ import annotations

import csv
import io
import json
import logging
from pathlib import Path

import numpy as np
import pyarrow.dataset as pads

from anavi.config import PretrainParams, block_dict
from anavi.io import atomic_write_bytes, read_dataset, samples_dir
from anavi.plotting import SEQUENTIAL_CMAP, new_figure, png_bytes, serialised, set_suptitle, set_title
from anavi.schemas import VIEWS
from anavi.vision import decode_panorama

log = logging.getLogger("anavi")

METRIC_FIELDS = ("epoch", "train_depth_l1", "train_category_ce", "val_depth_mae_m", "val_depth_mae_m_trivial",
                 "val_category_acc", "val_category_acc_trivial")


def _pick(pose_ids: list[str], n: int) -> list[int]:
    """Indices of ``n`` evenly spaced pose ids (sorted), or all."""
    order = sorted(range(len(pose_ids)), key=lambda i: pose_ids[i])
    if len(order) <= n:
        return order
    return [order[int(k)] for k in np.linspace(0, len(order) - 1, n).round().astype(int)]


def panorama_tensors(views, size: tuple[int, int]):
    """(images (N, 4, h, w) float32 as the models see them, depth (N, 1, h, w) in [0, 1], categories (N, h, w)
    int16, rgb (N, h, w, 3) uint8 for pictures) of a views table's rows at the model size ``(h, w)``."""
    import torch

    from anavi.models.data import normalise_images, prepare_image

    h, w = size
    xs, ds, cs, rgbs = [], [], [], []
    for row in views.to_pylist():
        try:
            pano = decode_panorama(row)
        except ValueError as err:
            raise ValueError(f"views: pose_id {row['pose_id']!r}: {err}") from None
        rgb, dep = prepare_image("look_rgbd", (h, w), rgb=pano.rgb, depth_m=pano.depth_m)
        xs.append(normalise_images(rgb[None], dep[None])[0])
        ds.append(dep.float())
        hh, ww = pano.category_id.shape
        rows = ((np.arange(h) + 0.5) * hh / h).astype(int)
        cols = ((np.arange(w) + 0.5) * ww / w).astype(int)
        cs.append(torch.from_numpy(pano.category_id[np.ix_(rows, cols)].astype(np.int16)))
        rgbs.append(rgb.permute(1, 2, 0).numpy())
    if not xs:
        return torch.zeros((0, 4, h, w)), torch.zeros((0, 1, h, w)), torch.zeros((0, h, w), dtype=torch.int16), []
    return torch.stack(xs), torch.stack(ds), torch.stack(cs), rgbs


def pretrain_run(cfg: PretrainParams, views_dir: str | Path, out_dir: str | Path, progress: bool = True) -> dict:
    """Train the encoder on ``views_dir``'s train panoramas and write ``out_dir`` (see the module docstring).

    Raises
    ------
    anavi.models.data.DataError, ValueError
        No train or val panoramas, or a panorama that does not decode (the message names the pose).
    """
    import torch

    from anavi.models.pretrain import predict_maps, pretrain

    torch.set_num_threads(cfg.threads)
    torch.use_deterministic_algorithms(True)
    size = (cfg.image_height, cfg.image_width)
    splits = {}
    for split, n in (("train", cfg.max_panoramas), ("val", cfg.val_panoramas)):
        views = read_dataset(samples_dir(views_dir), VIEWS, filter=pads.field("split") == split)
        if views.num_rows == 0:
            raise ValueError(f"{samples_dir(views_dir)}: no {split} panoramas to pretrain on (run the views stage)")
        keep = _pick(views.column("pose_id").to_pylist(), n)
        splits[split] = panorama_tensors(views.take(keep), size)
    log.info("pretrain: %d train / %d val panoramas at %d x %d px", len(splits["train"][0]), len(splits["val"][0]),
             *size)
    ck, rows = pretrain(splits["train"][:3], splits["val"][:3], cfg, progress=progress, log=log)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    torch.save(ck, buf)
    atomic_write_bytes(out / "encoder.pt", buf.getvalue())
    text = io.StringIO()
    wr = csv.DictWriter(text, fieldnames=METRIC_FIELDS, extrasaction="ignore", lineterminator="\n")
    wr.writeheader()
    for r in rows:
        wr.writerow({k: f"{r[k]:.6g}" if isinstance(r[k], float) else r[k] for k in METRIC_FIELDS})
    atomic_write_bytes(out / "metrics.csv", text.getvalue().encode())
    vx, vd, vc, vrgb = splits["val"]
    k = min(4, len(vx))
    rgb_only = vx[:k].clone()
    rgb_only[:, 3] = 0.0
    depth_hat, cat_hat = predict_maps(ck, rgb_only)
    fig = predictions_figure(vrgb[:k], vd[:k, 0].numpy() * 10.0, depth_hat, vc[:k].numpy(), cat_hat)
    atomic_write_bytes(out / "predictions.png", png_bytes(fig))
    summary = {"n_train_panoramas": len(splits["train"][0]), "n_val_panoramas": len(vx), "image_size": list(size),
               "inputs": ck["inputs"], "metrics": ck["metrics"], "pretrain": block_dict(cfg)}
    atomic_write_bytes(out / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())
    return {**summary, "seconds": sum(r["seconds"] for r in rows)}  # the wall time goes to the run record only


@serialised
def predictions_figure(rgb: list[np.ndarray], depth: np.ndarray, depth_hat: np.ndarray, cat: np.ndarray,
                       cat_hat: np.ndarray):
    """The pretrained encoder's validation pictures: per panorama, the RGB input, the depth and category maps and
    their predictions from RGB.

    Parameters
    ----------
    rgb : n (H, W, 3) uint8 panoramas; depth, depth_hat : (n, h, w) depth, m (drawn 0-10 m)
    cat, cat_hat : (n, h, w) category ids (-1: none)

    Returns
    -------
    matplotlib Figure (5 columns per row, a colour bar for depth in m and one for the category id)
    """
    fig = new_figure((16, 1.25 * len(rgb) + 1.0), layout="constrained")
    n = len(rgb)
    axes = fig.subplots(n, 5, squeeze=False)
    titles = ("RGB (the input)", "depth", "depth predicted from RGB", "category", "category predicted from RGB")
    depth_im = cat_im = None
    for i in range(n):
        panels = (rgb[i], depth[i], depth_hat[i], cat[i], cat_hat[i])
        for j, (ax, img) in enumerate(zip(axes[i], panels)):
            if j in (1, 2):
                depth_im = ax.imshow(img, cmap=SEQUENTIAL_CMAP, vmin=0, vmax=10, aspect="auto")
            elif j in (3, 4):
                cat_im = ax.imshow(np.where(img < 0, 0, img), cmap="tab20", vmin=0, vmax=41, aspect="auto",
                                   interpolation="nearest")
            else:
                ax.imshow(img, aspect="auto")
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                set_title(ax, titles[j], fontsize=9)
    if depth_im is not None:
        fig.colorbar(depth_im, ax=axes[:, 1:3], shrink=0.9, label="depth (m)")
        fig.colorbar(cat_im, ax=axes[:, 3:5], shrink=0.9, label="category id (0: none)")
    set_suptitle(fig, "Encoder pretrained on the train renders: validation panoramas (depth 0-10 m)", fontsize=10)
    return fig
