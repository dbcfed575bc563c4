"""Networks, baselines and bins: shapes, closed-form values, weight loading."""

import numpy as np
import pytest
import torch
from torchvision.models import resnet18

from anavi.config import ModelSpec
from anavi.models.baselines import DirDisMlp, DisLinReg, Heuristic, heuristic_db
from anavi.models.bins import bin_centroid, db_to_bin
from anavi.models.checkpoint import build_model
from anavi.models.nets import (
    MODEL_NAMES,
    AnpNet,
    ImageEncoder,
    WeightsError,
    encode_images,
    image_channels,
    load_imagenet_weights,
    n_bins,
)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_forward_shapes(name):
    torch.manual_seed(0)
    spec = ModelSpec(name=name)
    model = build_model(spec).eval()
    dirdis = torch.rand(4, 2)
    c = image_channels(name)
    # look models read the encoder's map at the spec's size; the others pool, any size works
    h, w = (spec.image_height, spec.image_width) if name.startswith("look") else (32, 128)
    geo = torch.tensor([[1.0, 1.0, 0.0], [0.0, 1.0, 0.1], [0.0, 0.0, 0.5], [1.0, 0.0, 0.0]])
    with torch.no_grad():
        if name == "oracle_geometry":
            out = model(dirdis, geo)
        else:
            out = model(dirdis, torch.randn(4, c, h, w)) if c else model(dirdis)
    assert out.shape == (4, n_bins(name) or 1)
    assert torch.isfinite(out).all()


def test_oracle_geometry_refuses_to_run_without_the_map_geometry():
    model = build_model(ModelSpec(name="oracle_geometry")).eval()
    with pytest.raises(ValueError, match="line of sight"):
        model(torch.rand(2, 2))


def test_head_on_features_matches_forward():
    torch.manual_seed(0)
    model = AnpNet("pano", frozen=True).eval()
    img, dirdis = torch.randn(3, 3, 32, 128), torch.rand(3, 2)
    feats = encode_images(model, img)
    assert feats.shape == (3, 512)
    np.testing.assert_allclose(feats.norm(dim=1).numpy(), 1.0, rtol=1e-5)
    with torch.no_grad():
        torch.testing.assert_close(model.head(feats, dirdis), model(dirdis, img))


def test_frozen_encoder_has_no_grad_and_stays_eval():
    model = AnpNet("pano_rgbd", frozen=True)
    model.train()
    assert not model.encoder.training and model.predictor.training
    assert not any(p.requires_grad for p in model.encoder.parameters())
    assert all(p.requires_grad for p in model.predictor.parameters())


def test_heuristic_values():
    np.testing.assert_allclose(heuristic_db([1.0, 2.0, 4.0]), [120.0, 113.9794, 107.9588], atol=1e-4)
    assert heuristic_db(0.0) == pytest.approx(140.0)  # r clipped to 0.1 m
    y = Heuristic()(torch.tensor([[0.3, 0.2]]))
    assert float(y) * 128 == pytest.approx(113.9794, abs=1e-3)
    with pytest.raises(ValueError):
        heuristic_db(-1.0)


def test_dislinreg_closed_form():
    x = torch.rand(50, 2)
    y = 0.9 - 0.3 * x[:, 1]
    m = DisLinReg().fit(x, y)
    torch.testing.assert_close(m.coef, torch.tensor([0.9, -0.3]), atol=1e-5, rtol=0)
    torch.testing.assert_close(m(x)[:, 0], y, atol=1e-5, rtol=0)


def test_dirdismlp_layers():
    kinds = [type(layer).__name__ for layer in DirDisMlp().net]
    assert kinds == ["Linear", "BatchNorm1d", "ReLU", "Linear", "BatchNorm1d", "ReLU", "Linear"]


@pytest.mark.parametrize("m", [16, 64, 128])
def test_bins_round_trip(m):
    x = np.linspace(0, 128, 1001)
    b = db_to_bin(x, m)
    assert b.min() == 0 and b.max() == m - 1
    assert np.all(np.abs(bin_centroid(b, m) - x) <= 64.0 / m + 1e-9)
    np.testing.assert_array_equal(db_to_bin(bin_centroid(np.arange(m), m), m), np.arange(m))


def test_bins_bad_input():
    with pytest.raises(ValueError):
        db_to_bin(float("nan"), 16)
    with pytest.raises(ValueError):
        bin_centroid(16, 16)


@pytest.mark.parametrize("channels", [1, 3, 4])
def test_load_imagenet_weights_from_local_state_dict(tmp_path, channels):
    torch.manual_seed(1)
    ref = resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(ref.state_dict(), path)
    enc = load_imagenet_weights(ImageEncoder(channels), path)
    w = ref.conv1.weight.detach()
    got = enc.net.conv1.weight.detach()
    if channels == 3:
        torch.testing.assert_close(got, w)
    elif channels == 1:
        torch.testing.assert_close(got, w.mean(dim=1, keepdim=True))
    else:
        torch.testing.assert_close(got[:, :3], w)
        torch.testing.assert_close(got[:, 3:], w.mean(dim=1, keepdim=True))
    torch.testing.assert_close(enc.net.layer4[1].conv2.weight, ref.layer4[1].conv2.weight)


def test_imagenet_weights_loaded_by_build_model_and_pretrained_conv1_is_trainable(tmp_path):
    ref = resnet18(weights=None)
    path = tmp_path / "r.pth"
    torch.save(ref.state_dict(), path)
    model = build_model(ModelSpec(name="pano_depth", weights="imagenet", weights_path=str(path)))
    torch.testing.assert_close(model.encoder.net.conv1.weight, ref.conv1.weight.mean(dim=1, keepdim=True))
    assert model.encoder.net.conv1.weight.requires_grad


def test_imagenet_weights_missing_names_expected_path(tmp_path, monkeypatch):
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path / "hub"))
    with pytest.raises(FileNotFoundError, match=r"hub/checkpoints/resnet18-f37072fd\.pth"):
        build_model(ModelSpec(name="pano", weights="imagenet"))
    with pytest.raises(FileNotFoundError, match="nowhere.pth"):
        build_model(ModelSpec(name="pano", weights="imagenet", weights_path=str(tmp_path / "nowhere.pth")))


def test_load_imagenet_weights_bad_file(tmp_path):
    bad = tmp_path / "bad.pth"
    bad.write_bytes(b"not a torch file")
    with pytest.raises(WeightsError, match="bad.pth"):
        load_imagenet_weights(ImageEncoder(3), bad)


def test_spec_rejects_unknown_fields_and_names():
    with pytest.raises(ValueError):
        ModelSpec(name="pano", colour=True)
    with pytest.raises(ValueError):
        ModelSpec(name="resnet")
