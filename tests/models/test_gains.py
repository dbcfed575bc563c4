"""Gain heads (anavi.models.gains): every model's octave gains re free field at 1 m, fitted on the labels."""

import numpy as np
import pyarrow as pa
import pytest

from anavi.acoustics.transfer import GAIN_BANDS_HZ, gain_keys
from anavi.config import ModelSpec
from anavi.models.data import AnpDataset
from anavi.models.predict import load_checkpoint, predict_gains_of, predict_one_gains
from anavi.models.train import train_model
from anavi.vision import decode_panorama
from tests.support.tables import make_tables

KEYS = gain_keys(GAIN_BANDS_HZ)
SLOPES = np.linspace(-22.0, -16.0, len(KEYS))  # dB per decade of distance, per band
LEVELS = np.linspace(3.0, -4.0, len(KEYS))  # dB at 1 m, per band


def with_gains(labels: pa.Table, pose_weight: float = 0.0) -> pa.Table:
    """Labels whose gains are a per-band distance law plus (``pose_weight`` x) the label's per-pose offset."""
    r = labels.column("distance_m").to_numpy()
    offset = labels.column("max_db").to_numpy() - np.clip(110 - 20 * np.log10(r), 0, 128)
    for b, k in enumerate(KEYS):
        g = LEVELS[b] + SLOPES[b] * np.log10(r) + pose_weight * offset * (0.5 + b / len(KEYS))
        labels = labels.set_column(labels.schema.get_field_index(k), k, pa.array(g))
    return labels


def fit(name, tmp_path, labels, views=None, **kw):
    s = ModelSpec(name=name, image_height=32, image_width=128, weight_decay=0.0, **kw)
    ds = AnpDataset(labels, views, s)
    train_model(s, ds, ds, tmp_path, device="cpu", progress=False)
    return load_checkpoint(tmp_path / "best.pt"), ds


def test_the_distance_law_head_recovers_a_per_band_distance_law(tmp_path):
    labels, _ = make_tables(n_poses=12, per_pose=4, offset_db=0.0)
    (model, _), ds = fit("distance_law", tmp_path, with_gains(labels))
    head = model.gain_head
    assert head.kind == "distance_law" and head.keys == KEYS
    pred = predict_gains_of(model, ds)
    assert pred.shape == (len(ds), len(KEYS))
    np.testing.assert_allclose(pred, ds.gains.numpy(), atol=0.02)
    assert np.all(head.val_mae_db < 0.02)


def test_the_heuristic_head_is_the_free_field_law(tmp_path):
    labels, _ = make_tables(n_poses=4, per_pose=4)
    (model, _), ds = fit("heuristic", tmp_path, with_gains(labels))
    pred = predict_gains_of(model, ds)
    r = np.maximum(ds.distance_m, 0.1)
    np.testing.assert_allclose(pred, np.repeat(-20 * np.log10(r)[:, None], len(KEYS), 1), atol=1e-5)  # float32 dirdis


def test_a_look_models_head_learns_what_the_view_adds(tmp_path):
    """Gains that carry the per-panorama offset of the labels: the look model (which learns that offset for
    max dB) predicts them better than the distance law can, and one query equals the batch prediction."""
    labels, views = make_tables(n_poses=16, per_pose=4, offset_db=8.0)
    labels = with_gains(labels, pose_weight=1.0)
    (look, spec), ds = fit("look_rgb", tmp_path / "look", labels, views, frozen=True, epochs=25, batch_size=16,
                           lr=0.003, patience=1000)
    (dist, _), _ = fit("distance_law", tmp_path / "dist", labels)
    assert look.gain_head.kind == "look"
    assert np.nanmean(look.gain_head.val_mae_db) < 0.5 * np.nanmean(dist.gain_head.val_mae_db)
    pred = predict_gains_of(look, ds)
    row = views.slice(0, 1).to_pylist()[0]
    pano = decode_panorama(row)
    i = ds.sample_ids.index(labels.column("sample_id")[0].as_py())
    one = predict_one_gains((look, spec), pano.rgb, ds.direction_deg[i], ds.distance_m[i])
    np.testing.assert_allclose(one, pred[i], atol=1e-3)


def test_models_without_a_head_say_so(tmp_path):
    labels, views = make_tables(n_poses=4, per_pose=2)
    (model, spec), ds = fit("pano", tmp_path, with_gains(labels), views, frozen=True, epochs=1, batch_size=8)
    assert model.gain_head is None and predict_gains_of(model, ds) is None
    pano = decode_panorama(views.slice(0, 1).to_pylist()[0])
    with pytest.raises(ValueError, match="no gain head"):
        predict_one_gains((model, spec), pano.rgb, 10.0, 2.0)
