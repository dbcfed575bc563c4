"""Checks of user inputs to a trained model, and the training range stored with it."""

import warnings

import numpy as np
import pytest

from anavi.models.inputs import OutOfRangeWarning, TrainRange, check_depth, check_panorama, warn_outside


def rgb(h, w):
    return np.zeros((h, w, 3), np.uint8)


@pytest.mark.parametrize("h, w", [(256, 1024), (64, 256), (77, 300), (48, 200)])
def test_panoramas_about_four_times_as_wide_as_high_pass(h, w):
    check_panorama(rgb(h, w))


@pytest.mark.parametrize("h, w", [(256, 256), (100, 300), (64, 512), (2, 3)])
def test_images_that_are_not_panoramas_are_refused(h, w):
    with pytest.raises(ValueError, match=r"room\.png: .*px") as err:
        check_panorama(rgb(h, w), what="room.png")
    assert len(str(err.value).splitlines()) == 1


def test_the_models_aspect_decides():
    check_panorama(rgb(64, 512), aspect=8.0)
    with pytest.raises(ValueError, match="8 x as wide as high"):
        check_panorama(rgb(64, 256), aspect=8.0)


def test_panorama_must_be_rgb_uint8():
    with pytest.raises(ValueError, match="uint8 RGB"):
        check_panorama(np.zeros((64, 256, 3), np.float32))
    with pytest.raises(ValueError, match="uint8 RGB"):
        check_panorama(np.zeros((64, 256), np.uint8))


def test_depth_inf_is_no_hit_and_passes():
    d = np.full((64, 256), 3.0)
    d[:5] = np.inf
    check_depth(d)


@pytest.mark.parametrize("value, shown", [(-1.0, "-1"), (0.0, "0"), (np.nan, "nan"), (-np.inf, "-inf")])
def test_depth_not_finite_positive_is_refused(value, shown):
    d = np.full((64, 256), 2.0)
    d[3, 7] = value
    with pytest.raises(ValueError, match=rf"d\.npy: 1 of 16384 depth values are not > 0 m \(e\.g\. {shown} at row 3, "
                                         r"column 7\)"):
        check_depth(d, what="d.npy")


def test_depth_all_negative_names_the_count():
    with pytest.raises(ValueError, match="16384 of 16384"):
        check_depth(np.full((64, 256), -1.0))


def test_depth_shape():
    with pytest.raises(ValueError, match=r"one channel \(H, W\)"):
        check_depth(np.ones((64, 256, 3)))
    with pytest.raises(ValueError, match="not a panorama"):
        check_depth(np.ones((64, 64)))


def test_train_range_of_samples():
    dirs = np.array([5.0, 15.0, 365.0 + 20.0, 95.0])  # 385 is 25
    r = TrainRange.of(dirs, np.array([0.5, 2.0, 9.5, 4.0]))
    assert r.distance_m == (0.5, 9.5) and r.direction_deg == (5.0, 95.0) and r.n_samples == 4
    assert [k for k, n in enumerate(r.direction_sectors) if n] == [0, 1, 2, 9]
    assert TrainRange.from_dict(r.to_dict()) == r
    assert TrainRange.from_dict(None) is None


def test_outside_names_the_training_range():
    r = TrainRange.of(np.linspace(0, 359, 360), np.linspace(0.5, 10.0, 360))
    assert r.outside([45.0], [3.0]) == []
    msg = r.outside([45.0], [100.0])
    assert len(msg) == 1 and "distance 100 m" in msg[0] and "0.50-10.00 m" in msg[0]
    msg = r.outside(np.zeros(3), [0.0, 5.0, 1e6])
    assert msg == [("2 of 3 distances (0-1e+06 m) lie outside the training range: the model was trained on "
                    "distances 0.50-10.00 m")]


def test_outside_directions_by_empty_sector():
    r = TrainRange.of(np.array([0.0, 10.0, 20.0, 30.0]), np.ones(4))  # sectors 0-3 only
    assert r.outside([35.0, 5.0 + 360.0], [1.0]) == []
    msg = r.outside([123.0], [1.0])
    assert len(msg) == 1 and "direction 123 deg" in msg[0] and "120-130 deg" in msg[0] and "4 of 36" in msg[0]
    msg = r.outside(np.arange(0, 360, 10.0), [1.0])
    assert msg[0].startswith("32 of 36 directions lie in sectors without training samples")


def test_warn_outside_warns_once_per_sentence_and_not_without_a_range():
    r = TrainRange.of(np.array([0.0, 10.0]), np.array([1.0, 2.0]))
    with pytest.warns(OutOfRangeWarning) as rec:
        warn_outside(r.to_dict(), [200.0], [5.0], "pano")
    texts = [str(w.message) for w in rec]  # distance and direction
    assert len(texts) == 2 and texts[0].startswith("pano: distance 5 m") and texts[1].startswith("pano: direction 200")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warn_outside(None, [200.0], [5.0], "pano")  # a checkpoint without a range: no warning
        warn_outside(r, [5.0], [1.5], "pano")
