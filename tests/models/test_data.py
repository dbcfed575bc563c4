"""AnpDataset over synthetic labels/views tables: normalisation, decode-once, ego crop, errors."""

import numpy as np
import pyarrow as pa
import pytest
import torch

from anavi import vision
from anavi.config import ModelSpec
from anavi.io import write_partition
from anavi.models.data import IMAGENET_MEAN, IMAGENET_STD, AnpDataset, DataError, load_split
from anavi.schemas import VIEWS
from tests.support.tables import LABELS, make_tables


def spec(name, **kw):
    return ModelSpec(name=name, image_height=32, image_width=128, **kw)


def test_dirdis_and_target_normalisation():
    labels, _ = make_tables(n_poses=2, per_pose=3)
    ds = AnpDataset(labels, None, spec("dirdismlp"))
    d = labels.column("direction_deg").to_numpy()
    r = labels.column("distance_m").to_numpy()
    np.testing.assert_allclose(ds.dirdis.numpy(), np.stack([d / 360, r / 10], 1), rtol=1e-6)
    np.testing.assert_allclose(ds.y.numpy(), labels.column("max_db").to_numpy() / 128, rtol=1e-6)
    item = ds[1]
    assert set(item) == {"dirdis", "y", "bin", "geo"} and item["dirdis"].shape == (2,)
    assert item["geo"].shape == (3,)  # line of sight, same room, log geodesic ratio: auxiliary targets


def test_decodes_each_panorama_once(monkeypatch):
    labels, views = make_tables(n_poses=5, per_pose=4)
    calls = []
    real = vision.decode_panorama
    monkeypatch.setattr(vision, "decode_panorama", lambda row: calls.append(1) or real(row))
    ds = AnpDataset(labels, views, spec("pano_rgbd"))
    assert not calls and ds.n_images == 5 and len(ds) == 20  # indexed, decoded on first use
    ds.ensure_images()
    ds.ensure_images()
    assert len(calls) == 5
    assert ds.rgb.dtype == torch.uint8 and ds.rgb.shape == (5, 3, 32, 128)
    assert ds.depth.dtype == torch.float16 and ds.depth.shape == (5, 1, 32, 128)
    batch = ds.__getitems__([0, 5, 19])
    assert batch["image"].shape == (3, 4, 32, 128)


def test_pano_image_normalisation_at_native_size():
    labels, views = make_tables(n_poses=2, per_pose=1)
    pano = vision.decode_panorama(views.slice(0, 1).to_pylist()[0])
    ds = AnpDataset(labels, views, spec("pano_rgbd"))
    img = ds[0]["image"].numpy()
    rgb = (pano.rgb.astype(np.float32) / 255 - np.array(IMAGENET_MEAN)) / np.array(IMAGENET_STD)
    np.testing.assert_allclose(img[:3], rgb.transpose(2, 0, 1), atol=1e-5)
    depth = np.where(np.isinf(pano.depth_m), 1.0, np.clip(pano.depth_m, 0, 10) / 10)
    np.testing.assert_allclose(img[3], depth, atol=1e-3)
    assert img[3, 0, 0] == 1.0  # inf -> 1


def test_resize_once_to_spec_size():
    labels, views = make_tables(n_poses=2, per_pose=2, h=64, w4=256)
    ds = AnpDataset(labels, views, spec("pano"))
    assert ds.rgb.shape == (2, 3, 32, 128)


def test_ego_uses_vision_ego_crop(monkeypatch):
    labels, views = make_tables(n_poses=3, per_pose=2)
    seen = []
    real = vision.ego_crop
    monkeypatch.setattr(vision, "ego_crop", lambda p, d, w: seen.append((d, w)) or real(p, d, w))
    ds = AnpDataset(labels, views, spec("ego"))
    ds.ensure_images()
    assert len(seen) == 6 and all(w == 32 for _, w in seen)
    np.testing.assert_allclose([d for d, _ in seen], labels.column("direction_deg").to_numpy())
    # the stored crop equals a direct call (native size: 32 x 128 panorama -> 32 x 32 view)
    rows = views.to_pylist()
    k = 4
    pose = labels.column("pose_id")[k].as_py()
    pano = vision.decode_panorama(next(r for r in rows if r["pose_id"] == pose))
    crop = real(pano.rgb, labels.column("direction_deg")[k].as_py(), 32)
    got = ds.rgb[ds.image_index[k]].permute(1, 2, 0).numpy()
    np.testing.assert_array_equal(got, crop)


def test_missing_view_is_an_error():
    labels, views = make_tables(n_poses=3, per_pose=1)
    with pytest.raises(DataError, match="home_0001-p00002"):
        AnpDataset(labels, views.slice(0, 2), spec("pano"))


def test_undecodable_png_is_an_error():
    labels, views = make_tables(n_poses=2, per_pose=1)
    col = views.schema.get_field_index("rgb_png")
    bad = views.set_column(col, VIEWS.field("rgb_png"), pa.array([b"garbage", b"garbage"], pa.binary()))
    ds = AnpDataset(labels, bad, spec("pano"))
    with pytest.raises(DataError, match="rgb_png"):
        ds.ensure_images()


def test_negative_distance_and_nan_direction_are_errors():
    labels, _ = make_tables(n_poses=1, per_pose=2)
    i = labels.schema.get_field_index("distance_m")
    neg = labels.set_column(i, LABELS.field("distance_m"), pa.array([-1.0, 2.0]))
    with pytest.raises(DataError, match="negative distance_m"):
        AnpDataset(neg, None, spec("dirdismlp"))
    j = labels.schema.get_field_index("direction_deg")
    nan = labels.set_column(j, LABELS.field("direction_deg"), pa.array([float("nan"), 2.0]))
    with pytest.raises(DataError, match="direction_deg"):
        AnpDataset(nan, None, spec("dirdismlp"))


def test_load_split_reads_shards(tmp_path):
    labels, views = make_tables(n_poses=3, per_pose=2, split="val")
    write_partition(labels, tmp_path / "labels" / "samples", LABELS)
    write_partition(views, tmp_path / "views" / "samples", VIEWS)
    lab, vw = load_split(tmp_path / "labels", tmp_path / "views", "val")
    assert lab.num_rows == 6 and vw.num_rows == 3
    with pytest.raises(DataError, match="no labels for split 'train'"):
        load_split(tmp_path / "labels", tmp_path / "views", "train")
