"""Ego crops: an object in direction theta sits at the crop's centre, all around the circle."""

import numpy as np
import pytest

from anavi.config import ViewsParams
from anavi.scenes.geometry import BoxSet
from anavi.semantics.categories import category_id
from anavi.vision.camera import column_azimuth_deg
from anavi.vision.ego import ego_crop, ego_start_column
from anavi.vision.render import Renderer

W = 48
PARAMS = ViewsParams(width_px=W, height_px=32)
CAM = np.array([4.0, 4.0, 1.5])
OBJ = category_id("chair")


def room_with_object(theta_deg: float, dist_m: float = 2.5, half_m: float = 0.3):
    """An 8 x 8 x 3 m slab room with a cube (category chair) centred ``dist_m`` from CAM towards theta."""
    boxes = BoxSet()
    boxes.add((-0.2, -0.2, -0.2), (8.2, 8.2, 0.0), "floor", "wood_floor")
    boxes.add((-0.2, -0.2, 3.0), (8.2, 8.2, 3.2), "ceiling", "plasterboard_ceiling")
    boxes.add((-0.2, -0.2, 0.0), (0.0, 8.2, 3.0), "wall", "gypsum_board")
    boxes.add((8.0, -0.2, 0.0), (8.2, 8.2, 3.0), "wall", "gypsum_board")
    boxes.add((0.0, -0.2, 0.0), (8.0, 0.0, 3.0), "wall", "gypsum_board")
    boxes.add((0.0, 8.0, 0.0), (8.0, 8.2, 3.0), "wall", "gypsum_board")
    th = np.radians(theta_deg)
    c = CAM + dist_m * np.array([np.cos(th), np.sin(th), 0.0])
    boxes.add(c - half_m, c + half_m, "chair", "upholstery")
    return boxes.to_mesh()


THETAS = sorted(set(list(range(0, 360, 15)) + [0.1, 44.9, 45, 45.1, 90, 134.99, 225.01, 314.9, 359, 359.9]))


@pytest.mark.parametrize("theta", THETAS)
def test_object_at_the_crop_centre(theta):
    pano = Renderer(room_with_object(theta), PARAMS).render(CAM)
    crop = ego_crop(pano.category_id, theta, W)
    assert crop.shape == (32, W)
    rows = slice(14, 18)  # the object spans the camera height
    centre = crop[rows, W // 2 - 2:W // 2 + 2]
    assert (centre == OBJ).all(), f"object not at the centre of the crop at {theta} deg"
    # and it is centred: as many object columns left and right of the middle (within one column)
    cols = np.flatnonzero(crop[16] == OBJ)
    assert abs((cols.min() + cols.max()) / 2 - (W - 1) / 2) <= 1.0
    # behind the camera it is absent from the crop
    assert not (ego_crop(pano.category_id, theta + 180, W) == OBJ).any()


def test_crops_of_the_view_directions_are_the_views():
    rng = np.random.default_rng(0)
    pano = rng.integers(0, 255, (8, 4 * W, 3), dtype=np.uint8)
    for k, az in enumerate((0, 270, 180, 90)):
        assert np.array_equal(ego_crop(pano, az, W), pano[:, k * W:(k + 1) * W])
    # 45 deg straddles the seam: the last half view and the first half view
    seam = ego_crop(pano, 45.0, W)
    assert np.array_equal(seam, np.concatenate([pano[:, -W // 2:], pano[:, :W // 2]], axis=1))


def test_crop_centre_looks_at_the_direction():
    for theta in np.linspace(0, 360, 97):
        start = ego_start_column(float(theta), W)
        mid = (start + W // 2 - 1, start + W // 2)
        a0, a1 = column_azimuth_deg(np.array(mid), W)
        centre = a0 - ((a0 - a1) % 360) / 2  # half way between the two middle columns (clockwise)
        err = (centre - theta + 180) % 360 - 180
        assert abs(err) < 360 / (4 * W)  # within about one column


def test_works_for_every_array_kind_and_normalises_directions():
    rng = np.random.default_rng(1)
    depth = rng.random((6, 4 * W)).astype(np.float32)
    ids = rng.integers(-1, 40, (6, 4 * W)).astype(np.int16)
    rgb = rng.integers(0, 255, (6, 4 * W, 3), dtype=np.uint8)
    for arr in (depth, ids, rgb):
        out = ego_crop(arr, 123.4, W)
        assert out.dtype == arr.dtype and out.shape == (6, W) + arr.shape[2:]
        assert np.array_equal(ego_crop(arr, 370.0, W), ego_crop(arr, 10.0, W))
        assert np.array_equal(ego_crop(arr, -90.0, W), ego_crop(arr, 270.0, W))
        assert np.array_equal(ego_crop(arr, 720.0 + 45, W), ego_crop(arr, 45.0, W))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_bad_direction(bad):
    with pytest.raises(ValueError, match="finite"):
        ego_crop(np.zeros((2, 4 * W)), bad, W)


def test_bad_panorama_width():
    with pytest.raises(ValueError, match="not \\(H, 4"):
        ego_crop(np.zeros((2, 3 * W)), 0.0, W)
    with pytest.raises(ValueError, match="width_px"):
        ego_crop(np.zeros((2, 4 * W)), 0.0, 0)
