"""Figures drawn from several threads at once (the thread-pool task runner) must not crash."""

from concurrent.futures import ThreadPoolExecutor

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
