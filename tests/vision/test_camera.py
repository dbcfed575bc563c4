"""Panorama geometry: column <-> azimuth, seamless tiling of the 4 views, pixel rays."""

import numpy as np
import pytest

from anavi.vision.camera import (
    azimuth_to_column,
    column_azimuth_deg,
    panorama_rays,
    view_rays,
    view_yaw_deg,
)


def _circ_diff(a, b, period):
    """Signed a - b on a circle of the given period, in [-period/2, period/2)."""
    return (np.asarray(a) - np.asarray(b) + period / 2) % period - period / 2


@pytest.mark.parametrize("w", [1, 2, 5, 8, 33, 256])
def test_column_and_azimuth_are_inverse(w):
    u = np.arange(4 * w)
    az = column_azimuth_deg(u, w)
    assert az.min() >= 0 and az.max() < 360
    back = azimuth_to_column(az, w)
    assert np.abs(_circ_diff(back, u, 4 * w)).max() < 1e-9
    # and the other way round: any azimuth -> continuous column -> nearest column looks within half a step
    rng = np.random.default_rng(0)
    az_any = rng.uniform(-720, 720, 500)
    col = azimuth_to_column(az_any, w)
    assert ((col >= 0) & (col < 4 * w)).all()
    nearest = np.floor(col + 0.5).astype(int) % (4 * w)
    step = 360.0 / (4 * w) * 1.5  # pinhole steps are at most ~1.5x the mean step (at the view centre)
    assert np.abs(_circ_diff(column_azimuth_deg(nearest, w), az_any, 360)).max() <= step / 2 + 1e-9


def test_left_edge_and_view_centres():
    w = 256
    # the panorama's left edge looks at +45 deg: column 0's centre is just clockwise of it
    assert 44.5 < column_azimuth_deg(0, w) < 45
    assert azimuth_to_column(45.0, w) == pytest.approx(4 * w - 0.5)
    for k in range(4):
        centre = (k * w + w / 2 - 1, k * w + w / 2)  # the two middle columns of view k
        mean = column_azimuth_deg(centre[0], w) + _circ_diff(column_azimuth_deg(centre[1], w),
                                                             column_azimuth_deg(centre[0], w), 360) / 2
        assert _circ_diff(mean, -90 * k, 360) == pytest.approx(0, abs=1e-9)
        assert azimuth_to_column(-90.0 * k, w) == pytest.approx(k * w + w / 2 - 0.5)
    assert list(view_yaw_deg(np.arange(4))) == [0, 270, 180, 90]
    # odd width: the middle column looks exactly at the view's yaw
    assert column_azimuth_deg(np.array([16, 33 + 16, 66 + 16, 99 + 16]), 33) == pytest.approx([0, 270, 180, 90])


@pytest.mark.parametrize("w", [4, 64, 256])
def test_views_tile_without_seams(w):
    u = np.arange(4 * w)
    az = column_azimuth_deg(u, w)
    assert len(np.unique(np.round(az, 9))) == 4 * w  # no duplicated columns
    # clockwise steps between neighbours, including view boundaries and the 4W -> 0 wrap
    step = np.mod(az - np.roll(az, -1), 360.0)
    assert (step > 0).all() and step.max() < 2 * 360 / (4 * w)  # strictly decreasing azimuth, small steps
    assert step.sum() == pytest.approx(360.0)  # exactly one turn: no gap, no overlap
    # pinhole steps within a view
    half = w / 2
    x = np.arange(w - 1)
    inner = np.degrees(np.arctan((x + 1.5 - half) / half) - np.arctan((x + 0.5 - half) / half))
    for k in range(4):
        assert step[k * w:(k + 1) * w - 1] == pytest.approx(inner, abs=1e-9)
    # across each boundary (and the wrap) the step is that of the two half pixels at the view edges,
    # consistent with the pinhole steps next to it
    edge = 2 * (45.0 - np.degrees(np.arctan((half - 0.5) / half)))
    boundary = step[w - 1::w]
    assert boundary == pytest.approx(np.full(4, edge), abs=1e-9)
    if w >= 64:
        assert 0.9 < edge / inner[-1] < 1.1


def test_rays_look_where_columns_say():
    w, h = 16, 12
    rays = panorama_rays(w, h)
    assert rays.shape == (h, 4 * w, 3)
    assert np.linalg.norm(rays, axis=-1) == pytest.approx(np.ones((h, 4 * w)))
    az = np.degrees(np.arctan2(rays[..., 1], rays[..., 0]))
    expected = column_azimuth_deg(np.arange(4 * w), w)
    assert np.abs(_circ_diff(az, expected[None, :], 360)).max() < 1e-9
    # rows: elevation atan((H/2 - (y + 0.5)) / f) measured in each view's own vertical plane
    f = w / 2
    for k in range(4):
        view = rays[:, k * w:(k + 1) * w]
        yaw = np.radians(-90 * k)
        fwd = view[..., 0] * np.cos(yaw) + view[..., 1] * np.sin(yaw)
        elev = np.degrees(np.arctan2(view[..., 2], fwd))
        y = np.arange(h)
        assert elev == pytest.approx(np.broadcast_to(np.degrees(np.arctan((h / 2 - (y + 0.5)) / f))[:, None],
                                                     (h, w)), abs=1e-9)
    # view 0 looks along +x, view 1 along -y, view 2 along -x, view 3 along +y
    odd = panorama_rays(33, 33)
    for k, axis in enumerate([(1, 0, 0), (0, -1, 0), (-1, 0, 0), (0, 1, 0)]):
        assert odd[16, k * 33 + 16] == pytest.approx(axis, abs=1e-12)


def test_pitch_tilts_the_optical_axis():
    r = view_rays(33, 33, yaw_deg=90.0, pitch_deg=10.0)
    centre = r[16, 16]
    assert np.degrees(np.arcsin(centre[2])) == pytest.approx(10.0)
    assert np.degrees(np.arctan2(centre[1], centre[0])) == pytest.approx(90.0)
    # the image's horizontal centre line stays at the view's yaw
    assert np.abs(np.degrees(np.arctan2(r[:, 16, 1], r[:, 16, 0])) - 90).max() < 1e-9


def test_bad_arguments():
    with pytest.raises(ValueError, match="width_px"):
        column_azimuth_deg(0, 0)
    with pytest.raises(ValueError, match="height_px"):
        view_rays(8, -1, 0.0)
    with pytest.raises(ValueError, match="finite"):
        azimuth_to_column(np.nan, 8)
    with pytest.raises(ValueError, match="finite"):
        azimuth_to_column(np.inf, 8)
