"""Training loop: overfitting, per-epoch StepLR, checkpoints, resume, prediction and bad input."""

import csv

import numpy as np
import pytest
import torch

from anavi.config import ModelSpec
from anavi.models.checkpoint import CheckpointError
from anavi.models.data import AnpDataset
from anavi.models.predict import load_checkpoint, predict, predict_one
from anavi.models.train import train_model
from tests.support.tables import make_tables


def spec(name, **kw):
    base = {"image_height": 32, "image_width": 128, "epochs": 60, "patience": 1000, "weight_decay": 0.0}
    return ModelSpec(name=name, **{**base, **kw})


def rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def overfit(name, tmp_path, offset_db=15.0, **kw):
    s = spec(name, **kw)
    labels, views = make_tables(n_poses=16, per_pose=4, offset_db=offset_db)
    ds = AnpDataset(labels, views, s)
    res = train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    losses = [float(r["train_loss"]) for r in rows(tmp_path / "metrics.csv")]
    assert losses[-1] < losses[0] / 10, losses
    return res, ds


def test_overfit_dirdismlp(tmp_path):
    # 64 samples whose label is a function of distance only (no per-panorama offset)
    res, _ = overfit("dirdismlp", tmp_path, offset_db=0.0, epochs=150, batch_size=16)
    assert res["epochs_run"] == 150


def test_overfit_pano_frozen_cached_features(tmp_path):
    res, _ = overfit("pano", tmp_path, frozen=True, epochs=40, batch_size=16)
    assert res["best_val_mae_db"] < 5.0


def test_overfit_pano_end_to_end(tmp_path):
    overfit("pano", tmp_path, epochs=10, batch_size=64, lr=0.01)


@pytest.mark.parametrize("name", ["ego", "pano_depth", "pano_rgbd", "pano_ce16"])
def test_other_image_models_train_end_to_end(tmp_path, name):
    """Every other input (ego crop, depth, RGB-D) and the classifier head train through the encoder: two
    epochs end to end lower the training loss and change the encoder's weights (``pano`` overfits above)."""
    s = spec(name, epochs=2, batch_size=16, lr=0.003, image_height=16, image_width=64)
    labels, views = make_tables(n_poses=8, per_pose=4, h=16, w4=64)
    ds = AnpDataset(labels, views, s)
    from anavi.models.checkpoint import build_model

    torch.manual_seed(s.seed)
    start = {k: v.clone() for k, v in build_model(s).encoder.state_dict().items()}  # the seeded initialisation
    train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    losses = [float(r["train_loss"]) for r in rows(tmp_path / "metrics.csv")]
    assert len(losses) == 2 and losses[1] < losses[0], losses
    model, _ = load_checkpoint(tmp_path / "best.pt", expect_name=name)
    moved = [k for k, v in model.encoder.state_dict().items() if v.is_floating_point() and not torch.equal(v, start[k])]
    assert any("conv1" in k for k in moved), "the first convolution did not train"


def test_overfit_ce_frozen(tmp_path):
    res, ds = overfit("pano_ce16", tmp_path, frozen=True, epochs=50, batch_size=16)
    model, _ = load_checkpoint(res["checkpoint"], expect_name="pano_ce16")
    pred = predict(model, ds, device="cpu")
    assert pred.shape == (64,) and np.all(np.isin(pred, (np.arange(16) + 0.5) * 8))


def test_steplr_steps_per_epoch(tmp_path):
    s = spec("dirdismlp", epochs=12, batch_size=8, lr=0.01)  # 8 batches per epoch
    labels, _ = make_tables(n_poses=16, per_pose=4)
    ds = AnpDataset(labels, None, s)
    train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    lrs = [float(r["lr"]) for r in rows(tmp_path / "metrics.csv")]
    np.testing.assert_allclose(lrs[:10], 0.01)
    np.testing.assert_allclose(lrs[10:], 0.0095)


def test_checkpoint_round_trip_and_errors(tmp_path):
    s = spec("pano", frozen=True, epochs=3, batch_size=16)
    labels, views = make_tables(n_poses=4, per_pose=4)
    ds = AnpDataset(labels, views, s)
    res = train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    ck = torch.load(res["checkpoint"], weights_only=True)
    assert set(ck) >= {"state_dict", "spec", "epoch", "val_loss"} and ck["spec"]["name"] == "pano"
    m1, _ = load_checkpoint(res["checkpoint"])
    m2, spec2 = load_checkpoint(res["checkpoint"], expect_name="pano")
    assert spec2 == s
    p1, p2 = predict(m1, ds, device="cpu"), predict(m2, ds, device="cpu")
    np.testing.assert_array_equal(p1, p2)
    assert p1.shape == (16,) and np.all((p1 >= 0) & (p1 <= 128))
    # predict_one on the raw (native-size) panorama agrees with the dataset path
    from anavi import vision
    pano = vision.decode_panorama(views.slice(0, 1).to_pylist()[0])
    one = predict_one((m1, spec2), pano.rgb, labels["direction_deg"][0].as_py(), labels["distance_m"][0].as_py())
    assert one == pytest.approx(p1[0], abs=1e-3)
    with pytest.raises(CheckpointError, match="expected 'ego'"):
        load_checkpoint(res["checkpoint"], expect_name="ego")
    bad = tmp_path / "corrupt.pt"
    bad.write_bytes(b"\x00garbage")
    with pytest.raises(CheckpointError, match="corrupt.pt"):
        load_checkpoint(bad)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "absent.pt")


def test_predict_one_bad_input_and_direction_wrap(tmp_path):
    s = spec("pano", frozen=True, epochs=2, batch_size=16)
    labels, views = make_tables(n_poses=4, per_pose=4)
    ds = AnpDataset(labels, views, s)
    res = train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    rgb = np.random.default_rng(0).integers(0, 256, (48, 200, 3), dtype=np.uint8)  # any size
    a = predict_one(res["checkpoint"], rgb, 30.0, 2.0)
    assert 0 <= a <= 128
    assert predict_one(res["checkpoint"], rgb, 390.0, 2.0) == pytest.approx(a, abs=1e-4)
    with pytest.raises(ValueError, match="distance_m"):
        predict_one(res["checkpoint"], rgb, 30.0, -1.0)
    with pytest.raises(ValueError, match="direction_deg"):
        predict_one(res["checkpoint"], rgb, float("nan"), 2.0)


def test_resume_from_last(tmp_path):
    labels, _ = make_tables(n_poses=8, per_pose=4)
    full = spec("dirdismlp", epochs=6, batch_size=8)
    ds = AnpDataset(labels, None, full)
    train_model(full, ds, ds, tmp_path / "a", device="cpu", progress=False)
    ref = [r["train_loss"] for r in rows(tmp_path / "a" / "metrics.csv")]
    # interrupt after 3 epochs: same run, but stopped early, then resumed with the full spec
    out = tmp_path / "b"
    train_model(full.model_copy(update={"epochs": 3}), ds, ds, out, device="cpu", progress=False)
    ck = torch.load(out / "last.pt", weights_only=True)
    ck["spec"] = full.model_dump()
    torch.save(ck, out / "last.pt")
    res = train_model(full, ds, ds, out, device="cpu", progress=False)
    assert res["epochs_run"] == 3
    got = [r["train_loss"] for r in rows(out / "metrics.csv")]
    assert [float(x) for x in got] == pytest.approx([float(x) for x in ref], rel=1e-5)
    with pytest.raises(CheckpointError, match="another spec"):
        train_model(full.model_copy(update={"lr": 0.5}), ds, ds, out, device="cpu", progress=False)


def test_early_stopping(tmp_path):
    labels, _ = make_tables(n_poses=8, per_pose=4)
    s = spec("dirdismlp", epochs=200, batch_size=8, lr=0.5, patience=2)
    tr = AnpDataset(labels, None, s)
    va = AnpDataset(make_tables(n_poses=8, per_pose=4, seed=5)[0], None, s)
    res = train_model(s, tr, va, tmp_path, device="cpu", progress=False)
    assert res["epochs_run"] < 200 and res["epochs_run"] == res["best_epoch"] + 3


@pytest.mark.parametrize("name", ["heuristic", "dislinreg"])
def test_closed_form_baselines(tmp_path, name):
    s = spec(name)
    labels, _ = make_tables(n_poses=8, per_pose=4)
    ds = AnpDataset(labels, None, s)
    res = train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    model, _ = load_checkpoint(res["checkpoint"], expect_name=name)
    pred = predict(model, ds, device="cpu")
    if name == "heuristic":
        r = labels["distance_m"].to_numpy()
        np.testing.assert_allclose(pred, np.clip(120 - 20 * np.log10(r), 0, 128), rtol=1e-5)
    else:
        resid = np.abs(pred - labels["max_db"].to_numpy()).mean()
        assert resid < np.abs(labels["max_db"].to_numpy() - labels["max_db"].to_numpy().mean()).mean()
    assert predict_one(res["checkpoint"], None, 10.0, 1.0) == pytest.approx(
        120.0 if name == "heuristic" else predict_one((model, s), None, 99.0, 1.0), abs=1e-4)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
@pytest.mark.parametrize("frozen", [True, False])
def test_train_and_predict_on_cuda(tmp_path, frozen):
    s = spec("pano", frozen=frozen, epochs=2, batch_size=16)
    labels, views = make_tables(n_poses=4, per_pose=4)
    ds = AnpDataset(labels, views, s)
    res = train_model(s, ds, ds, tmp_path, device="cuda", progress=False)
    model, _ = load_checkpoint(res["checkpoint"], expect_name="pano")
    np.testing.assert_allclose(predict(model, ds, device="cuda"), predict(model, ds, device="cpu"), atol=1e-2)


def test_checkpoint_stores_the_training_range_and_predict_warns_outside_it(tmp_path):
    import warnings

    from anavi.models.inputs import OutOfRangeWarning, TrainRange
    from anavi.models.predict import predict_grid

    s = spec("pano", frozen=True, epochs=1, batch_size=16)
    labels, views = make_tables(n_poses=4, per_pose=4)
    ds = AnpDataset(labels, views, s)
    res = train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    rng = TrainRange.of(ds.direction_deg, ds.distance_m)
    assert res["train_range"] == rng.to_dict()
    model, _ = load_checkpoint(res["checkpoint"])
    assert model.train_range == rng
    rgb = np.zeros((32, 128, 3), np.uint8)
    inside = float(ds.direction_deg[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        predict_one(res["checkpoint"], rgb, inside, float(np.median(ds.distance_m)))
    with pytest.warns(OutOfRangeWarning, match=r"pano: distance 100 m lies outside .* trained on distances "
                                               rf"{rng.distance_m[0]:.2f}-{rng.distance_m[1]:.2f} m"):
        predict_one(res["checkpoint"], rgb, inside, 100.0)
    with pytest.warns(OutOfRangeWarning, match=r"of 3 distances \(0-1e\+06 m\) lie outside"):
        predict_grid(res["checkpoint"], rgb, [inside], [0.0, 5.0, 1e6])
    # a checkpoint written before ranges were stored: no warning
    ck = torch.load(res["checkpoint"], weights_only=True)
    del ck["train_range"]
    torch.save(ck, tmp_path / "old.pt")
    old, _ = load_checkpoint(tmp_path / "old.pt")
    assert old.train_range is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        predict_one(tmp_path / "old.pt", rgb, inside, 100.0)


def test_predict_refuses_images_that_are_not_panoramas_and_bad_depth(tmp_path):
    from anavi.models.predict import predict_grid

    s = spec("pano_rgbd", frozen=True, epochs=1, batch_size=16)
    labels, views = make_tables(n_poses=4, per_pose=2)
    ds = AnpDataset(labels, views, s)
    ck = load_checkpoint(train_model(s, ds, ds, tmp_path, device="cpu", progress=False)["checkpoint"])
    rgb, depth = np.zeros((32, 128, 3), np.uint8), np.full((32, 128), 2.0)
    assert 0 <= predict_one(ck, rgb, 10.0, 2.0, depth_m=np.where(depth > 0, np.inf, 0.0)) <= 128  # inf: no hit
    with pytest.raises(ValueError, match=r"predict_one: panorama: 128x128 px is not a panorama"):
        predict_one(ck, np.zeros((128, 128, 3), np.uint8), 10.0, 2.0, depth_m=depth)
    with pytest.raises(ValueError, match=r"predict_one: depth_m: 4096 of 4096 depth values are not > 0 m"):
        predict_one(ck, rgb, 10.0, 2.0, depth_m=np.full((32, 128), -1.0))
    with pytest.raises(ValueError, match=r"predict_grid: depth_m: 32 of 4096 .* \(e\.g\. nan at row 0, column 0\)"):
        predict_grid(ck, rgb, [10.0], [2.0], depth_m=np.where(np.arange(128) == 0, np.nan, depth))
    with pytest.raises(ValueError, match="at least one direction and one distance, got 0 x 1"):
        predict_grid(ck, rgb, [], [2.0], depth_m=depth)
    with pytest.raises(ValueError, match="got 1 x 0"):
        predict_grid(ck, rgb, [10.0], np.zeros(0), depth_m=depth)
