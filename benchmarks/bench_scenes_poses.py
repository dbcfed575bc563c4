"""Scenes per second and poses per second on this machine (single process, one core).

Generates procedural homes and offices with the default ``scenes`` params, then computes the
navigability grid and samples poses for each; writes the ``scenes-poses`` section of RESULTS.md.

Usage: ``python benchmarks/bench_scenes_poses.py [--scenes 12] [--samples 5000]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _results import machine, update_section

from anavi import stages
from anavi.config import PosesParams, ScenesParams
from anavi.scenes.navigability import compute_navigability
from anavi.scenes.procedural import generate_scene
from anavi.scenes.sampling import sample_poses


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=12)
    ap.add_argument("--samples", type=int, default=5000, help="samples per scene (paper: 5000 train)")
    args = ap.parse_args()
    cfg, pcfg = ScenesParams(), PosesParams()
    rows = []
    for i in range(args.scenes):
        kind = "office" if i % 4 == 3 else "home"
        t0 = time.perf_counter()
        mesh, layout = generate_scene(cfg, kind, f"{kind}_{i:04d}", stages.stable_seed("bench", i))
        t_gen = time.perf_counter() - t0
        t0 = time.perf_counter()
        grid = compute_navigability(mesh, layout, pcfg, where=f"bench scene {i}")
        t_nav = time.perf_counter() - t0
        t0 = time.perf_counter()
        poses = sample_poses(grid, mesh, pcfg, args.samples, np.random.default_rng(i), f"s{i}", "train")
        t_pose = time.perf_counter() - t0
        area = float(np.isfinite(grid.floor_z).sum() * grid.cell_size_m**2)
        rows.append((kind, area, len(mesh.faces), len(layout.rooms), t_gen, t_nav, t_pose, poses.num_rows))
        print(f"{kind:6s} {area:6.0f} m2 {len(mesh.faces):6d} faces {len(layout.rooms):2d} rooms  "
              f"generate {t_gen:.2f} s  navigability {t_nav:.2f} s  {poses.num_rows} poses {t_pose:.2f} s")
    r = np.array([row[1:] for row in rows], dtype=float)
    gen, nav, pose, n = r[:, 3].sum(), r[:, 4].sum(), r[:, 5].sum(), r[:, 6].sum()
    body = [
        f"Machine: {machine()}. One process; default `scenes` and `poses` params; {args.scenes} scenes "
        f"({sum(1 for x in rows if x[0] == 'home')} homes, {sum(1 for x in rows if x[0] == 'office')} offices), "
        f"{args.samples} samples per scene.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| scenes per second (generation + meshing) | {args.scenes / gen:.2f} |",
        f"| navigability grids per second | {args.scenes / nav:.2f} |",
        f"| poses (robot/listener samples) per second | {n / pose:,.0f} |",
        f"| floor area per scene, m² (min / median / max) | {r[:, 0].min():.0f} / {np.median(r[:, 0]):.0f} / {r[:, 0].max():.0f} |",
        f"| triangles per scene (min / median / max) | {r[:, 1].min():.0f} / {np.median(r[:, 1]):.0f} / {r[:, 1].max():.0f} |",
        "",
        "| kind | floor m² | triangles | rooms | generate s | navigability s | sampling s |",
        "|---|---|---|---|---|---|---|",
    ]
    body += [f"| {k} | {a:.0f} | {f} | {nr} | {g:.2f} | {nv:.2f} | {p:.2f} |" for k, a, f, nr, g, nv, p, _ in rows]
    update_section("scenes-poses", "Scenes and poses throughput", "\n".join(body))


if __name__ == "__main__":
    main()
