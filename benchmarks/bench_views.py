"""Views: panorama rendering speed against Embree's raw ray rate, and storage per panorama.

Run: ``.venv/bin/python benchmarks/bench_views.py [--repeats N] [--no-write]``.

Measures on the procedural scene ``home_0001`` (seed 1), cameras at the room centres 1.5 m up:

* the raw ray rate of trimesh's Embree intersector, ``RayMeshIntersector.intersects_first`` (the public
  call, which copies and re-normalises the rays) and the Embree scene's own ``run`` underneath it, on the
  panorama's rays;
* full panoramas per second: ``Renderer.render`` (ray cast, ids, depth, textures, lighting) plus
  ``encode_panorama`` (PNG at the params' compress level, float16 depth, int16 ids), and the two
  ratios to the raw rates;
* the same with 2 worker processes (wall clock; embreex holds the GIL, so 2 cores mean 2 processes);
* storage per panorama: the encoded byte lengths and the size of a Parquet file (zstd) of the rows.

Single-process timings are the median CPU time over repeats (the machine may be shared with other
jobs).  Writes the ``views`` section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import io
import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import machine, update_section

from anavi.config import ScenesParams, ViewsParams
from anavi.scenes.procedural import generate_scene
from anavi.vision.camera import panorama_rays
from anavi.vision.lights import ceiling_lights
from anavi.vision.panorama import encode_panorama
from anavi.vision.render import Renderer


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def _worker(n: int) -> int:
    params = ViewsParams()
    mesh, layout = generate_scene(ScenesParams(), "home", "home_0001", 1)
    renderer = Renderer(mesh, params, ceiling_lights(mesh, layout))
    rooms = layout.rooms
    for i in range(n):
        r = rooms[i % len(rooms)]
        encode_panorama(renderer.render([(r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, 1.5]), params.png_compress_level)
    return n


def _two_processes(n_each: int) -> float:
    """Panoramas per second (wall clock) of 2 worker processes rendering + encoding ``n_each`` each."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(2) as pool:
        pool.map(_worker, [1, 1])  # start-up and imports
        t0 = time.perf_counter()
        done = sum(pool.map(_worker, [n_each, n_each]))
        return done / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--two-proc-n", type=int, default=20, help="panoramas per process in the 2-process run")
    ap.add_argument("--no-write", action="store_true", help="print only, do not update RESULTS.md")
    args = ap.parse_args()

    params = ViewsParams()
    mesh, layout = generate_scene(ScenesParams(), "home", "home_0001", 1)
    cams = np.array([[(r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, r.floor_z + 1.5] for r in layout.rooms])
    renderer = Renderer(mesh, params, ceiling_lights(mesh, layout))
    isect = renderer._intersector
    dirs = panorama_rays(params.width_px, params.height_px).reshape(-1, 3).astype(np.float32)
    n_rays = len(dirs)
    origins = np.repeat(cams[:1].astype(np.float32), n_rays, axis=0)
    emb = renderer._embree
    scaled = ((origins.astype(np.float64) - emb.origin) * emb.scale).astype(np.float32)

    isect.intersects_first(origins, dirs)  # warm up
    t_first = _median_time(lambda: isect.intersects_first(origins, dirs), args.repeats)
    t_run = _median_time(lambda: emb.scene.run(scaled, dirs), args.repeats)

    k = [0]

    def one_render():
        cam = cams[k[0] % len(cams)]
        k[0] += 1
        return renderer.render(cam)

    def one_full():
        return encode_panorama(one_render(), params.png_compress_level)

    one_full()
    t_render = _median_time(one_render, args.repeats * 2)
    t_full = _median_time(one_full, args.repeats * 2)
    pano = renderer.render(cams[0])
    t_encode = _median_time(lambda: encode_panorama(pano, params.png_compress_level), args.repeats)

    shadowed = Renderer(mesh, params, ceiling_lights(mesh, layout), shadows=True)
    shadowed.render(cams[0])
    t_shadow = _median_time(lambda: shadowed.render(cams[1]), args.repeats)
    pps_2proc = _two_processes(args.two_proc_n)
    t_many = _median_time(lambda: renderer.render_many(cams), max(2, args.repeats // 2)) / len(cams)

    rows = [encode_panorama(p, params.png_compress_level) for p in renderer.render_many(cams)]
    sizes = {key: statistics.mean(len(r[key]) for r in rows)
             for key in ("rgb_png", "depth_f16", "material_ids_i16", "category_ids_i16")}
    table = pa.table({key: pa.array([r[key] for r in rows], pa.binary()) for key in sizes})
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    parquet_per = buf.tell() / len(rows)
    per_col = {}
    for key in sizes:
        b = io.BytesIO()
        pq.write_table(table.select([key]), b, compression="zstd")
        per_col[key] = b.tell() / len(rows)

    rate_first, rate_run = n_rays / t_first, n_rays / t_run
    pps_full = 1.0 / t_full
    H, W4 = params.height_px, 4 * params.width_px
    row = "| {} | {} |".format
    lines = [
        (f"Machine: {machine()}. Scene `home_0001` (procedural, seed 1, {len(mesh.faces)} faces, "
         f"{len(renderer.lights_xyz)} lights), {H}x{W4} panorama = {n_rays} rays, cameras at the "
         f"{len(cams)} room centres 1.5 m up. Times are the median CPU time of one process over "
         f"{args.repeats}+ runs (CPU time, not wall time: the machine is shared)."),
        "",
        "| quantity | value |",
        "|---|---|",
        row("raw `RayMeshIntersector.intersects_first`",
            f"{rate_first / 1e6:.2f} M rays/s ({rate_first / n_rays:.1f} panoramas/s)"),
        row("raw Embree `scene.run` (under it)", f"{rate_run / 1e6:.2f} M rays/s ({rate_run / n_rays:.1f} panoramas/s)"),
        row("`Renderer.render` (rgb + depth + ids)", f"{t_render * 1e3:.1f} ms ({1 / t_render:.1f} panoramas/s)"),
        row("`Renderer.render` with `shadows=True`", f"{t_shadow * 1e3:.1f} ms"),
        row(f"`render_many` of {len(cams)} (per panorama)", f"{t_many * 1e3:.1f} ms"),
        row(f"`encode_panorama` (PNG level {params.png_compress_level})", f"{t_encode * 1e3:.1f} ms"),
        row("full (render + encode), 1 process", f"{t_full * 1e3:.1f} ms = **{pps_full:.1f} panoramas/s**"),
        row("full, 2 processes (wall clock, whole machine)", f"{pps_2proc:.1f} panoramas/s"),
        row("raw `intersects_first` rate / full rate", f"{rate_first / n_rays / pps_full:.2f}x"),
        row("raw `scene.run` rate / full rate", f"{rate_run / n_rays / pps_full:.2f}x"),
        row("RGB PNG", f"{sizes['rgb_png'] / 1024:.1f} KiB (Parquet zstd {per_col['rgb_png'] / 1024:.1f} KiB)"),
        row("depth float16", f"{sizes['depth_f16'] / 1024:.1f} KiB (Parquet zstd {per_col['depth_f16'] / 1024:.1f} KiB)"),
        row("material ids int16",
            f"{sizes['material_ids_i16'] / 1024:.1f} KiB (Parquet zstd {per_col['material_ids_i16'] / 1024:.1f} KiB)"),
        row("category ids int16",
            f"{sizes['category_ids_i16'] / 1024:.1f} KiB (Parquet zstd {per_col['category_ids_i16'] / 1024:.1f} KiB)"),
        row("**storage per panorama** (the four columns, Parquet zstd)", f"**{parquet_per / 1024:.1f} KiB**"),
    ]
    body = "\n".join(lines)
    print(body)
    if not args.no_write:
        update_section("views", "Views: rendering speed and storage", body)


if __name__ == "__main__":
    main()
