"""The frozen-feature cache: the paper's model and the direction-aware model on the same encoder and images
share one computation, and what either reads from the cache equals a fresh computation bit for bit."""

from __future__ import annotations

import logging

import pytest
import torch

from anavi.config import ModelSpec
from anavi.models.checkpoint import build_model
from anavi.models.data import AnpDataset
from anavi.models.features import CACHE_ENV, dataset_features
from tests.support.tables import make_tables


def _pair(name_anp: str, name_look: str):
    """(AnpNet, LookNet, their datasets): frozen, random weights, the same encoder weights."""
    labels, views = make_tables(n_poses=6, per_pose=2, h=32, w4=128)
    out = []
    for name in (name_anp, name_look):
        s = ModelSpec(name=name, weights="none", frozen=True, image_height=32, image_width=128)
        out.append((build_model(s).eval(), AnpDataset(labels, views, s)))
    (anp, ds_a), (look, ds_l) = out
    anp.encoder.load_state_dict(look.encoder.state_dict())
    return anp, ds_a, look, ds_l


def _fresh(model, ds):
    return dataset_features(model, ds, torch.device("cpu"), use_cache=False)


@pytest.mark.parametrize(("anp_name", "look_name"), [("pano", "look_rgb"), ("pano_rgbd", "look_rgbd")])
@pytest.mark.parametrize("first", ["anp", "look"])
def test_paper_and_look_models_share_one_feature_computation(tmp_path, monkeypatch, caplog, anp_name,
                                                             look_name, first):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    anp, ds_a, look, ds_l = _pair(anp_name, look_name)
    order = [(anp, ds_a), (look, ds_l)] if first == "anp" else [(look, ds_l), (anp, ds_a)]
    with caplog.at_level(logging.INFO, logger="anavi"):
        got = [dataset_features(m, ds, torch.device("cpu")) for m, ds in order]
    hits = [r.message for r in caplog.records if "from the cache" in r.message]
    assert len(hits) == 1, hits  # the second model read what the first computed
    assert len(list((tmp_path / "features").glob("*.pt"))) == 2  # one entry per kind of features
    for (m, ds), value in zip(order, got):
        fresh = _fresh(m, ds)
        if isinstance(fresh, dict):
            assert set(value) == set(fresh) and all(torch.equal(value[k], fresh[k]) for k in fresh)
        else:
            assert value.shape == (ds.n_images, 512) and torch.equal(value, fresh)


def test_other_encoder_weights_do_not_share(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    anp, ds_a, look, ds_l = _pair("pano", "look_rgb")
    with torch.no_grad():
        anp.encoder.net.conv1.weight.mul_(2.0)
    dataset_features(look, ds_l, torch.device("cpu"))
    value = dataset_features(anp, ds_a, torch.device("cpu"))
    assert torch.equal(value, _fresh(anp, ds_a))
    assert len(list((tmp_path / "features").glob("*.pt"))) == 4


@pytest.mark.parametrize("name", ["pano", "look_rgbd"])
def test_an_images_features_do_not_depend_on_its_batch(name):
    """Row i of encode_batches is image i's, bit for bit, whatever the other images and their number: the
    features cached by training equal those a map or a single prediction computes."""
    from anavi.models.features import ENCODE_BATCH, encode_batches

    torch.manual_seed(0)
    s = ModelSpec(name=name, weights="none", frozen=True, image_height=32, image_width=128)
    model = build_model(s).eval()
    c = 4 if name == "look_rgbd" else 3
    imgs = torch.randn(ENCODE_BATCH + 5, c, 32, 128)
    many = encode_batches(model, lambda idx: imgs[idx], len(imgs), torch.device("cpu"))
    for start, n in ((ENCODE_BATCH + 3, 1), (2, 3), (0, ENCODE_BATCH + 5)):
        few = encode_batches(model, lambda idx, s=start: imgs[s + idx], n, torch.device("cpu"))
        if isinstance(many, dict):
            for k in many:
                assert torch.equal(few[k], many[k][start:start + n]), (k, start, n)
        else:
            assert torch.equal(few, many[start:start + n]), (start, n)
