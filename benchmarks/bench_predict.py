"""How long one ``anavi predict`` takes, and where the time goes (imports vs work).

Runs ``anavi predict MODEL --panorama/--depth ... --direction 45 --distance 3`` in fresh processes on a
built project (``data/train/<model>/best.pt`` and ``data/views`` of any size, e.g. a tiny-params run),
alternating between this checkout and, optionally, a baseline checkout, and reports the median wall
time per model with the import time of torch, torchvision, anavi's renderer (trimesh/Embree) and pyarrow
(``python -X importtime``).  Writes the ``predict`` section of ``benchmarks/RESULTS.md``.

    python benchmarks/bench_predict.py --project /tmp/tiny [--baseline /tmp/anavi-old] [--runs 5]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import machine, update_section

ROOT = Path(__file__).resolve().parents[1]
MODELS = ("dirdismlp", "pano", "pano_depth")
GROUPS = {"torch": "torch", "torchvision": "torchvision", "anavi.vision.render (trimesh, Embree)": "anavi.vision.render",
          "pyarrow.dataset": "pyarrow.dataset"}


def _inputs(project: Path, folder: Path) -> tuple[Path, Path]:
    """A panorama PNG and a depth .npy of the project's first stored view."""
    import numpy as np
    from PIL import Image

    from anavi.io import read_dataset, samples_dir
    from anavi.schemas import VIEWS
    from anavi.vision import decode_panorama

    pano = decode_panorama(read_dataset(samples_dir(project / "data" / "views"), VIEWS).slice(0, 1).to_pylist()[0])
    Image.fromarray(pano.rgb).save(folder / "pano.png")
    np.save(folder / "depth.npy", pano.depth_m)
    return folder / "pano.png", folder / "depth.npy"


def _run(code: Path, project: Path, model: str, rgb: Path, depth: Path) -> tuple[float, dict[str, float]]:
    """(wall seconds of one predict process, import seconds per group) with ``code`` first on the path."""
    img = ["--depth", str(depth)] if model == "pano_depth" else ["--panorama", str(rgb)]
    env = {**os.environ, "PYTHONPATH": str(code)}  # -P: the project folder (cwd) never shadows it
    cmd = [sys.executable, "-P", "-X", "importtime", "-c", "import sys; from anavi.cli import main; sys.exit(main())",
           "predict", model, *img, "--direction", "45", "--distance", "3"]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=project, env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    cum = {}
    for line in out.stderr.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \|\s*(\S+)$", line)
        if m:
            cum[m.group(2)] = int(m.group(1)) / 1e6
    return wall, {k: cum.get(mod, 0.0) for k, mod in GROUPS.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--project", type=Path, required=True, help="a built project folder (data/train, data/views)")
    ap.add_argument("--baseline", type=Path, default=None, help="another checkout's root to compare with")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    project = args.project.resolve()
    codes = {"this checkout": ROOT} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    with tempfile.TemporaryDirectory() as tmp:
        rgb, depth = _inputs(project, Path(tmp))
        res: dict[tuple[str, str], list[tuple[float, dict]]] = {}
        for _ in range(args.runs):
            for model in MODELS:
                for name, code in codes.items():  # alternate, so that machine load hits both alike
                    res.setdefault((name, model), []).append(_run(code, project, model, rgb, depth))
    head = "| code | model | wall s (median) | " + " | ".join(f"import {g} s" for g in GROUPS) + " |"
    lines = [head, "|" + "---|" * (3 + len(GROUPS))]
    for (name, model), runs in res.items():
        walls = [w for w, _ in runs]
        imp = [statistics.median(r[g] for _, r in runs) for g in GROUPS]
        lines.append(f"| {name} | {model} | {statistics.median(walls):.2f} ({min(walls):.2f}-{max(walls):.2f}) | "
                     + " | ".join(f"{v:.2f}" for v in imp) + " |")
    body = (f"`python benchmarks/bench_predict.py --project {project.name} "
            f"{'--baseline ... ' if args.baseline else ''}--runs {args.runs}` on {machine()}; load average at the "
            f"end {os.getloadavg()[0]:.1f}.  One `anavi predict MODEL --direction 45 --distance 3` process per run "
            "(interpreter start, imports, params, checkpoint, one prediction); the import columns are cumulative "
            "`-X importtime` (0: not imported).  torch and torchvision are needed by the image models (torchvision "
            "pulls in `torch._dynamo` through `torchvision.ops`); the renderer and pyarrow are not needed by "
            "`predict` and are imported lazily since issue 18.\n\n" + "\n".join(lines))
    update_section("predict", "`anavi predict` latency", body)
    print(body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
