"""The ``anavi predict --grid`` picture: heatmap columns under the panorama's, round bearings, fitted colours."""

import io
import warnings

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from anavi.models.pictures import (
    colour_limits,
    grid_directions,
    grid_edges,
    prediction_grid_figure,
    prediction_grid_png,
)
from anavi.vision.camera import column_azimuth_deg


def test_one_cell_per_column_is_the_column_convention():
    w = 16
    np.testing.assert_allclose(grid_directions(w, 4 * w), column_azimuth_deg(np.arange(4 * w), w), atol=1e-9)


def test_cells_follow_the_panorama_clockwise_from_45():
    d = grid_directions(256, 8)  # cell k covers the columns 128 k .. 128 (k + 1): half a view each
    off = np.degrees(np.arctan(0.5))  # pinhole: a quarter of a view's width from its centre
    expect = [(-90 * (k // 2) + (off if k % 2 == 0 else -off)) % 360 for k in range(8)]
    np.testing.assert_allclose(d, expect, atol=1e-9)
    assert np.all(np.diff(np.unwrap(np.radians(d))) < 0)  # clockwise, left to right
    assert grid_edges(256, 8)[[0, -1]].tolist() == [0.0, 1024.0]
    with pytest.raises(ValueError, match="at least one direction"):
        grid_edges(256, 0)


def figure(image, d=32, r=5, lo=63.0, hi=94.0, width=64):
    dists = np.linspace(0.5, 10.0, r)
    db = np.linspace(lo, hi, d * r).reshape(d, r)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no Matplotlib warnings leak (one distance, constant data, ...)
        return prediction_grid_figure(image, width, dists, db, "t"), db


def test_heatmap_spans_exactly_the_panoramas_columns():
    pano = np.zeros((40, 300, 3), np.uint8)  # another width than 4 x 64: the axes are in the image's pixels
    fig, _ = figure(pano)
    heat, top, bar = fig.axes
    fig.canvas.draw()
    a, b = heat.get_position(), top.get_position()
    assert a.x0 == pytest.approx(b.x0) and a.x1 == pytest.approx(b.x1)
    assert heat.get_xlim() == (0.0, 300.0) and top.get_xlim() == (0.0, 300.0)
    assert bar.get_position().x0 > a.x1  # the colour bar is outside both
    plt.close(fig)


def test_ticks_at_round_bearings():
    fig, _ = figure(np.zeros((64, 256, 3), np.uint8))
    heat = fig.axes[0]
    assert [t.get_text() for t in heat.get_xticklabels()] == ["45°", "0°", "315°", "270°", "225°", "180°", "135°",
                                                               "90°", "45°"]
    np.testing.assert_allclose(heat.get_xticks(), np.arange(9) * 32.0)  # view edges and centres
    plt.close(fig)


def test_colour_scale_fitted_to_the_data():
    fig, db = figure(None, lo=63.2, hi=93.7)
    mesh = fig.axes[0].collections[0]
    assert mesh.get_clim() == (63.0, 94.0) == colour_limits(db)
    assert colour_limits(np.full((3, 3), 80.0)) == (79.75, 80.25)
    assert colour_limits(np.array([87.73, 88.38])) == (87.7, 88.4)  # a narrow range keeps its contrast
    plt.close(fig)


def test_one_distance_no_warning_and_a_depth_panorama():
    depth = np.full((16, 64), 3.0)
    depth[:4] = np.inf
    fig, _ = figure(depth, d=8, r=1, width=16)
    heat = fig.axes[0]
    assert heat.get_yticks().tolist() == [0.5]
    plt.close(fig)


def test_png_is_an_image():
    png = prediction_grid_png(np.zeros((16, 64, 3), np.uint8), 16, np.array([1.0, 2.0]), np.full((8, 2), 97.0), "t")
    assert Image.open(io.BytesIO(png)).size[0] > 300
