"""The one plotting style (:mod:`anavi.plotting`); figures drawn from several threads at once (the thread-pool task
runner) must not crash."""

import itertools
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib.colors as mcolors
import numpy as np
import pytest
import yaml

from anavi import plotting
from anavi.config import ScenesParams
from anavi.plotting import MPL_LOCK
from anavi.scenes.floor_plan_preview import floor_plan_png
from anavi.scenes.procedural import generate_scene


def test_plan_pictures_from_four_threads():
    mesh, layout = generate_scene(ScenesParams(home_area_m2=(30.0, 40.0)), "home", "home_t", 1)
    with ThreadPoolExecutor(max_workers=4) as pool:
        pngs = list(pool.map(lambda i: floor_plan_png(mesh, layout, title=f"plan {i}"), range(8)))
    assert all(p.startswith(b"\x89PNG") and len(p) > 10_000 for p in pngs)
    assert MPL_LOCK.acquire(blocking=False)  # released again after the figures
    MPL_LOCK.release()


# ------------------------------------------------------------------------------------- the one plotting style


def _lab(colour) -> np.ndarray:
    """CIELAB (D65) of a Matplotlib colour."""
    c = np.array(mcolors.to_rgb(colour))
    c = np.where(c > 0.04045, ((c + 0.055) / 1.055) ** 2.4, c / 12.92)
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = m @ c / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > 0.008856, np.cbrt(xyz), 7.787 * xyz + 16 / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def test_sixteen_series_get_distinct_colours():
    colours = [plotting.series_style(k)["color"] for k in range(16)]
    assert len(set(colours)) == 16
    d = min(np.linalg.norm(_lab(a) - _lab(b)) for a, b in itertools.combinations(colours, 2))
    assert d > 20.0  # CIE76 delta E: clearly different to the eye (tab10's own closest pair is ~28)
    ref = _lab(plotting.REFERENCE_COLOUR)
    assert min(np.linalg.norm(ref - _lab(c)) for c in colours) > 20.0  # the reference series stands apart


def test_series_beyond_the_palette_change_line_style():
    n = len(plotting.PALETTE)
    styles = {(s["color"], s["linestyle"]) for s in map(plotting.series_style, range(3 * n))}
    assert len(styles) == 3 * n
    assert plotting.series_style(n)["linestyle"] != plotting.series_style(0)["linestyle"]


def test_model_colours_are_stable_and_distinct_for_the_projects_models():
    params = yaml.safe_load((Path(__file__).resolve().parents[1] / "params.yaml").read_text())
    names = list(params["train"]["models"]) + list(params["evaluate"].get("baselines", []))
    assert set(names) <= set(plotting.MODEL_ORDER)  # a new model of params.yaml: add it to MODEL_ORDER
    colours = [plotting.model_colour(n) for n in plotting.MODEL_ORDER]
    assert len(set(colours)) == len(colours)
    # the same in every figure: a name's colour does not depend on the other names shown
    assert plotting.model_colour("look_rgbd") == plotting.model_style("look_rgbd")["color"] == colours[
        plotting.MODEL_ORDER.index("look_rgbd")]
    assert plotting.model_slot("my_new_run") == plotting.model_slot("my_new_run") >= len(plotting.MODEL_ORDER)


def test_shared_norm_spans_the_finite_values_of_all_arrays():
    a, b = np.array([80.0, np.nan, 90.5]), np.array([[75.25, 100.0], [np.inf, 88.0]])
    norm = plotting.shared_norm(a, b)
    assert (norm.vmin, norm.vmax) == (75.25, 100.0)
    assert plotting.shared_norm(a, vmin=0.0).vmin == 0.0
    assert plotting.shared_limits(np.array([np.nan])) == (0.0, 1.0)


def test_diverging_norm_is_symmetric_about_zero():
    norm = plotting.diverging_norm(np.array([-2.0, 7.5, np.nan]), np.array([-3.0]))
    assert norm.vmin == -norm.vmax == -7.5
    assert norm(0.0) == pytest.approx(0.5)
    assert plotting.diverging_norm(np.zeros(3)).vmax == pytest.approx(0.1)  # never a zero-width scale


def test_long_titles_are_wrapped_to_the_width():
    text = "a long title " * 20
    out = plotting.fit_title(text.strip(), width_in=3.0, fontsize=10)
    assert len(out.splitlines()) > 1
    assert max(map(len, out.splitlines())) <= int(3.0 * 72 / 5.5)
    assert plotting.fit_title("short", 3.0) == "short"
    fig = plotting.new_figure((3.0, 2.0))
    ax = fig.add_subplot()
    plotting.set_title(ax, text)
    assert "\n" in ax.get_title()


def test_png_bytes_of_a_new_figure_are_deterministic():
    def draw():
        fig = plotting.new_figure((2.0, 1.5))
        fig.add_subplot().plot([0, 1], [1, 0], **plotting.series_style(3))
        return plotting.png_bytes(fig)

    assert draw() == draw()
