"""How long one ``anavi predict`` takes, and where the time goes (imports vs work).

Runs ``anavi predict MODEL --panorama/--depth ... --direction 45 --distance 3`` in fresh processes on a
built project (``data/train/<model>/best.pt`` and ``data/views`` of any size, e.g. a tiny-params run),
alternating between this checkout and, optionally, a baseline checkout, and reports per model the
median wall and CPU time of the whole process, the import time of torch, torchvision, anavi's renderer
(trimesh/Embree) and pyarrow (``python -X importtime``), and the time of the command itself once
everything it imports is imported (a second process that imports first, then runs ``main``).  CPU
time is the steadier figure on a shared machine.  Writes the ``predict`` section of ``benchmarks/RESULTS.md``.

    python benchmarks/bench_predict.py --project /tmp/tiny [--baseline /tmp/anavi-old] [--runs 5]
"""

from __future__ import annotations

import argparse
import os
import re
import resource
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


WARM = ("import sys, time; import torchvision, PIL.Image, anavi.cli, anavi.models.train, anavi.models.pictures; "
        "t = time.perf_counter(); rc = anavi.cli.main(); print(f'after-imports {time.perf_counter() - t:.4f}', "
        "file=sys.stderr); sys.exit(rc)")


def _run(code: Path, project: Path, model: str, rgb: Path, depth: Path) -> dict[str, float]:
    """Wall and CPU seconds of one predict process, import seconds per group, and the command's own seconds
    after its imports, with ``code`` first on the path."""
    img = ["--depth", str(depth)] if model == "pano_depth" else ["--panorama", str(rgb)]
    argv = ["predict", model, *img, "--direction", "45", "--distance", "3"]
    env = {**os.environ, "PYTHONPATH": str(code)}  # -P: the project folder (cwd) never shadows it
    cmd = [sys.executable, "-P", "-X", "importtime", "-c", "import sys; from anavi.cli import main; sys.exit(main())",
           *argv]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=project, env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    res = {"wall": wall, "cpu": after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime}
    cum = {}
    for line in out.stderr.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+(\d+) \|\s*(\S+)$", line)
        if m:
            cum[m.group(2)] = int(m.group(1)) / 1e6
    res |= {k: cum.get(mod, 0.0) for k, mod in GROUPS.items()}
    warm = subprocess.run([sys.executable, "-P", "-c", WARM, *argv], cwd=project, env=env, capture_output=True,
                          text=True, check=True)
    res["after imports"] = float(re.search(r"after-imports (\S+)", warm.stderr).group(1))
    return res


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
        res: dict[tuple[str, str], list[dict[str, float]]] = {}
        for _ in range(args.runs):
            for model in MODELS:
                for name, code in codes.items():  # alternate, so that machine load hits both alike
                    res.setdefault((name, model), []).append(_run(code, project, model, rgb, depth))
    cols = ["cpu", *GROUPS, "after imports"]
    head = "| code | model | wall s, median (min-max) | CPU s | " + " | ".join(f"import {g} s" for g in GROUPS) \
        + " | after imports s |"
    lines = [head, "|" + "---|" * (4 + len(GROUPS) + 1)]
    for (name, model), runs in sorted(res.items(), key=lambda kv: (kv[0][1], kv[0][0] != "this checkout")):
        walls = [r["wall"] for r in runs]
        lines.append(f"| {name} | {model} | {statistics.median(walls):.2f} ({min(walls):.2f}-{max(walls):.2f}) | "
                     + " | ".join(f"{statistics.median(r[c] for r in runs):.2f}" for c in cols) + " |")
    body = (f"`python benchmarks/bench_predict.py --project {project.name} "
            f"{'--baseline ... ' if args.baseline else ''}--runs {args.runs}` on {machine()}; load average at the "
            f"end {os.getloadavg()[0]:.1f}.  One `anavi predict MODEL --direction 45 --distance 3` process per run "
            "(interpreter start, imports, params, checkpoint, one prediction); the import columns are cumulative "
            "`-X importtime` (0: not imported); *after imports* is the command alone in a process that imported "
            "torchvision, Pillow and anavi's CLI, models and pictures first.  torch and torchvision are needed by the image models (torchvision "
            "pulls in `torch._dynamo` through `torchvision.ops`); the renderer and pyarrow are not needed by "
            "`predict` and are imported lazily since issue 18.\n\n" + "\n".join(lines))
    update_section("predict", "`anavi predict` latency", body)
    print(body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
