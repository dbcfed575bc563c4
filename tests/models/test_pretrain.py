"""Encoder pretraining on renders: targets, training, and loading the weights into any image model."""

from __future__ import annotations

import pytest
import torch

from anavi.config import ModelSpec, PretrainParams
from anavi.models.checkpoint import build_model
from anavi.models.nets import ImageEncoder, WeightsError
from anavi.models.pretrain import (
    FORMAT,
    N_CATEGORIES,
    PretrainNet,
    load_sim_weights,
    pretrain,
    pretrain_targets,
)


def test_targets_average_depth_and_take_the_most_frequent_category():
    depth = torch.zeros(1, 1, 16, 16)
    depth[..., :8, :] = 0.2
    depth[..., 8:, :] = 0.6
    cat = torch.full((1, 16, 16), 5, dtype=torch.int16)
    cat[0, :8, :3] = -1  # no hit -> void (0), a minority of the block
    cat[0, 8:, :] = 17
    d, c = pretrain_targets(depth, cat)
    assert d.shape == (1, 1, 2, 2) and c.shape == (1, 2, 2)
    torch.testing.assert_close(d[0, 0, :, 0], torch.tensor([0.2, 0.6]))
    assert c[0].tolist() == [[5, 5], [17, 17]]
    cat[0, :8, :8] = -1
    assert pretrain_targets(depth, cat)[1][0, 0, 0] == 0


def _save_checkpoint(path, net: PretrainNet, size=(32, 128), inputs=("rgb", "depth", "rgbd"), encoder="resnet18"):
    torch.save({"format": FORMAT, "encoder": encoder, "inputs": list(inputs), "in_channels": 4,
                "image_size": list(size), "state_dict": net.encoder.net.state_dict(), "decoder": {}, "config": {},
                "metrics": {}}, path)


def test_sliced_conv1_is_the_rgbd_encoder_with_the_other_channels_at_zero(tmp_path):
    torch.manual_seed(0)
    net = PretrainNet().eval()
    _save_checkpoint(tmp_path / "encoder.pt", net)
    x = torch.randn(2, 4, 32, 128)
    with torch.no_grad():
        full = net.encoder
        for kind, chans, keep in (("rgb", 3, [0, 1, 2]), ("depth", 1, [3])):
            enc = load_sim_weights(ImageEncoder(chans), tmp_path / "encoder.pt", kind, (32, 128)).eval()
            zeroed = torch.zeros_like(x)
            zeroed[:, keep] = x[:, keep]
            torch.testing.assert_close(enc(x[:, keep]), full(zeroed), atol=1e-5, rtol=1e-4)
        enc = load_sim_weights(ImageEncoder(4), tmp_path / "encoder.pt", "rgbd", (32, 128)).eval()
        torch.testing.assert_close(enc(x), full(x))


def test_bad_pretrain_checkpoints_are_one_line_errors(tmp_path):
    net = PretrainNet()
    with pytest.raises(WeightsError, match=r"no pretrained encoder \(weights: sim needs the pretrain stage"):
        load_sim_weights(ImageEncoder(3), tmp_path / "missing.pt", "rgb")
    _save_checkpoint(tmp_path / "rgb_only.pt", net, inputs=("rgb",))
    with pytest.raises(WeightsError, match=r"pretrained for inputs \['rgb'\], not 'depth'"):
        load_sim_weights(ImageEncoder(1), tmp_path / "rgb_only.pt", "depth")
    _save_checkpoint(tmp_path / "other.pt", net, encoder="vit_b16")
    with pytest.raises(WeightsError, match="a pretrained 'vit_b16' encoder, the models use resnet18"):
        load_sim_weights(ImageEncoder(3), tmp_path / "other.pt", "rgb")
    _save_checkpoint(tmp_path / "small.pt", net, size=(32, 128))
    with pytest.raises(WeightsError, match=r"pretrained at \[32, 128\] px, the model reads \[64, 256\] px"):
        load_sim_weights(ImageEncoder(3), tmp_path / "small.pt", "rgb", (64, 256))
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(WeightsError, match="not a readable torch checkpoint"):
        load_sim_weights(ImageEncoder(3), tmp_path / "junk.pt", "rgb")
    with pytest.raises(WeightsError, match="missing.pt: no pretrained encoder"):
        build_model(ModelSpec(name="look_rgb", weights="sim", weights_path=str(tmp_path / "missing.pt"), frozen=True))


def _scenes(n: int, seed: int):
    """Panoramas whose depth and category follow from their colour: a learnable, free target."""
    g = torch.Generator().manual_seed(seed)
    shade = torch.rand(n, 1, 1, 1, generator=g)
    rows = torch.linspace(0, 1, 32).view(1, 1, 32, 1)
    depth = (0.2 + 0.6 * shade * rows).expand(n, 1, 32, 128).clone()
    rgb = torch.cat([depth * 3 - 1, 1 - depth * 3, depth], dim=1)  # colour encodes depth
    cat = torch.where(depth[:, 0] > 0.5, 17, 2).to(torch.int16)
    return torch.cat([rgb, depth], 1), depth, cat


def test_pretraining_learns_depth_from_colour_and_is_deterministic():
    cfg = PretrainParams(image_height=32, image_width=128, epochs=6, batch_size=8, lr=0.003, max_panoramas=32,
                         val_panoramas=8, threads=1)
    torch.set_num_threads(1)
    train, val = _scenes(32, 0), _scenes(8, 1)
    ck, rows = pretrain(train, val, cfg, progress=False)
    assert ck["format"] == FORMAT and ck["inputs"] == ["rgb", "depth", "rgbd"] and ck["image_size"] == [32, 128]
    assert rows[-1]["train_depth_l1"] < rows[0]["train_depth_l1"]
    assert rows[-1]["val_depth_mae_m"] < rows[-1]["val_depth_mae_m_trivial"]  # better than the mean depth, from RGB
    again, _ = pretrain(train, val, cfg, progress=False)
    for k, v in ck["state_dict"].items():
        torch.testing.assert_close(v, again["state_dict"][k], rtol=0, atol=0)
    assert N_CATEGORIES == 42
