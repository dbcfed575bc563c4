"""Direction-aware models: the bearing-to-feature geometry, the periodic bearing, auxiliary heads, the oracle."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from anavi.config import ModelSpec
from anavi.models.baselines import OracleGeometry
from anavi.models.batches import batch_loss as _loss
from anavi.models.bearing import bearing_fraction, depth_profile, profile_at, read_columns
from anavi.models.checkpoint import build_model
from anavi.models.nets import AnpNet, LookNet
from anavi.vision.camera import azimuth_to_column, column_azimuth_deg


def test_bearing_fraction_is_the_camera_geometry():
    d = np.linspace(-400, 400, 801)
    for w in (16, 64):
        want = (azimuth_to_column(d, w) + 0.5) / (4 * w)
        got = bearing_fraction(torch.tensor(d, dtype=torch.float64)).numpy()
        np.testing.assert_allclose(((got - want) + 0.5) % 1 - 0.5, 0, atol=1e-12)


@pytest.mark.parametrize("azimuth", [0.0, 30.0, 135.0, 271.0, 359.0])
def test_an_object_at_a_known_azimuth_lands_in_the_selected_features(azimuth):
    """A near surface in the columns looking at ``azimuth`` of a depth panorama: the profile along that
    bearing sees it, the one 90 degrees away does not; a feature map hot in that column is read there."""
    h, w4 = 32, 128
    depth = np.full((h, w4), 9.0, np.float32)
    cols = np.flatnonzero(np.abs(((column_azimuth_deg(np.arange(w4), w4 // 4) - azimuth) + 180) % 360 - 180) < 4)
    depth[:, cols] = 1.5  # an object 1.5 m away, 8 degrees wide, at the azimuth
    prof = depth_profile(torch.from_numpy(depth / 10.0)[None, None])  # (1, 8, 128)
    here = profile_at(prof, torch.tensor([azimuth]))[0] * 10
    away = profile_at(prof, torch.tensor([azimuth + 90.0]))[0] * 10
    assert torch.allclose(here, torch.tensor(1.5)) and torch.allclose(away, torch.tensor(9.0))
    fmap = torch.zeros(1, 2, 1, 16)  # a 16-column map over 360 degrees; hot where the object is
    col = int(np.floor(float(bearing_fraction(torch.tensor([azimuth]))[0]) * 16))
    fmap[0, 0, 0, col] = 1.0
    read = read_columns(fmap, torch.tensor([azimuth]), offsets=(0,))
    assert read[0, 0] > 0.49  # interpolated between the hot column and a neighbour: at least half
    assert read_columns(fmap, torch.tensor([azimuth + 180.0]), offsets=(0,))[0, 0] == 0.0


def test_read_columns_wraps_around_the_seam():
    fmap = torch.arange(8.0).view(1, 1, 1, 8)
    a = read_columns(fmap, torch.tensor([44.99]), offsets=(0,))  # just right of the left edge (column 0)
    b = read_columns(fmap, torch.tensor([45.01]), offsets=(0,))  # just left of it: the last column
    # both sides of the seam interpolate between column 7 and column 0
    assert 0.0 <= float(a) <= 7.0 and 0.0 <= float(b) <= 7.0 and abs(float(a) - float(b)) < 0.05


def _look(name="look_rgbd", aux=True):
    torch.manual_seed(0)
    return LookNet(name, image_height=32, frozen=True, aux=aux).eval()


def test_look_outputs_and_cached_head_agree():
    net = _look()
    img = torch.randn(3, 4, 32, 128)
    dirdis = torch.tensor([[0.1, 0.3], [0.5, 0.9], [0.99, 0.05]])
    with torch.no_grad():
        out = net(dirdis, img)
        feats = net.encode(img)
        again = net.head(feats, dirdis)
    assert out.shape == (3, 4) and torch.allclose(out, again)
    assert feats["map"].shape == (3, 256, 2, 8) and feats["profile"].shape == (3, 8, 128)


def test_an_untrained_look_model_is_the_fitted_distance_law():
    """``fit_base`` recovers a distance law exactly; the correction starts at zero, so before training the
    model predicts that law whatever it sees (and training moves it from there)."""
    torch.manual_seed(0)
    r = torch.rand(200) * 9.5 + 0.5
    y = (110.0 - 0.8 * r - 15.0 * torch.log10(r)) / 128
    dirdis = torch.stack([torch.rand(200), r / 10], dim=1)
    net = _look().eval()
    net.fit_base(dirdis, y)
    np.testing.assert_allclose(net.base.numpy(), [110 / 128, -8 / 128, -15 / 128], atol=1e-5)
    with torch.no_grad():
        out = net(dirdis[:5], torch.randn(5, 4, 32, 128))
    np.testing.assert_allclose(out[:, 0].numpy(), y[:5].numpy(), atol=1e-5)
    with pytest.raises(ValueError, match="at least 3"):
        net.fit_base(dirdis[:2], y[:2])


def test_bearing_is_an_angle_no_seam_for_look_models_but_for_the_paper_encoding():
    """Both heads get non-zero weights (an untrained LookNet's correction is identically 0, which would pass
    any seam test): the look model's prediction depends on the bearing (it differs between 90 and 270
    degrees) and is continuous across 0/360; the paper's ``direction / 360`` input jumps there."""
    img = torch.randn(4, 4, 32, 128)
    r = torch.full((4,), 0.3)
    look = _look()
    paper = AnpNet("pano_rgbd", frozen=True).eval()
    torch.manual_seed(1)
    for net in (look, paper):
        for name, m in net.named_modules():  # a trained-like head: the bearing and the images matter
            if isinstance(m, (torch.nn.Linear, torch.nn.Conv1d, torch.nn.Conv2d)) and not name.startswith("encoder"):
                torch.nn.init.normal_(m.weight, std=0.5 if net is paper else 0.05)

    def at(net, deg):
        with torch.no_grad():
            return net(torch.stack([torch.full((4,), deg / 360), r], 1), img)[:, 0]

    swing = (at(look, 90.0) - at(look, 270.0)).abs()
    assert swing.min() > 1e-3  # the bearing matters (an untrained LookNet gives exactly 0) ...
    # ... and has no seam: 0.02 degrees apart across 0/360 move the output by < 1 % of a half-turn's swing
    assert ((at(look, 359.99) - at(look, 0.01)).abs() / swing).max() < 1e-2
    assert (at(paper, 359.99) - at(paper, 0.01)).abs().max() > 1e-2


def test_auxiliary_heads_add_their_loss_and_learn():
    torch.manual_seed(0)
    n = 64
    feats = {"map": torch.randn(n, 256, 2, 8), "global": torch.randn(n, 512),
             "profile": torch.rand(n, 8, 128)}
    dirdis = torch.rand(n, 2)
    los = (feats["global"][:, 0] > 0).float()  # learnable from the features
    batch = {"y": torch.rand(n), "geo": torch.stack([los, 1 - los, torch.rand(n)], 1), "dirdis": dirdis}
    net = LookNet("look_rgbd", image_height=32, aux=True)
    plain = LookNet("look_rgbd", image_height=32, aux=False)
    with torch.no_grad():
        out = net.head(feats, dirdis)
    assert _loss(out, batch, 0, 0.1, "cpu", aux_weight=0.5) > _loss(out, batch, 0, 0.1, "cpu", aux_weight=0.0)
    assert plain.out.out_features == 1
    opt = torch.optim.AdamW(net.parameters(), lr=3e-3)
    first = None
    for _ in range(60):
        out = net.head(feats, dirdis)
        bce = torch.nn.functional.binary_cross_entropy_with_logits(out[:, 1], los)
        first = float(bce.detach()) if first is None else first
        loss = _loss(out, batch, 0, 0.1, "cpu", aux_weight=1.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(bce) < 0.5 * first  # the line-of-sight head learned its target


def test_oracle_geometry_fits_a_path_dependent_law_exactly():
    rng = np.random.default_rng(0)
    n = 200
    r = rng.uniform(0.5, 10, n)
    los = rng.random(n) < 0.5
    same = ~los & (rng.random(n) < 0.5)
    geo_m = r * np.where(los, 1.0, rng.uniform(1.0, 2.0, n))
    y = (90 - 6 * np.log10(r) + 8 * los + 3 * same - 10 * np.log10(geo_m / r)) / 128
    dirdis = torch.tensor(np.stack([rng.random(n), r / 10], 1), dtype=torch.float32)
    geo = torch.tensor(np.stack([los, same | los, np.log10(geo_m)], 1), dtype=torch.float32)
    model = OracleGeometry().fit(dirdis, geo, torch.tensor(y, dtype=torch.float32))
    np.testing.assert_allclose(model(dirdis, geo)[:, 0].numpy() * 128, y * 128, atol=1e-3)
    with pytest.raises(ValueError, match="needs the pair's map geometry"):
        model(dirdis)


def test_look_specs_are_validated():
    assert isinstance(build_model(ModelSpec(name="look_depth", image_height=32, frozen=True)), LookNet)
    with pytest.raises(ValueError, match="aux_weight: auxiliary geometry targets need a direction-aware"):
        ModelSpec(name="pano", aux_weight=0.3)
    with pytest.raises(ValueError, match="image_height: look_\\* models read a stride-16 feature map"):
        ModelSpec(name="look_rgb", image_height=40)
