"""``scenes`` and ``poses`` write the same bytes on every x86-64 CPU: run here, and again as another CPU would.

"Another CPU" is emulated library by library, at the places where a library picks its code by the CPU:

* numpy's SIMD dispatch: ``NPY_DISABLE_CPU_FEATURES`` turns off its AVX2/FMA (x86-64-v3) and AVX-512
  (x86-64-v4) loops, so the run uses the SSE baseline (on an AVX-512 machine that is two paths away);
* OpenBLAS' kernels: ``OPENBLAS_CORETYPE=Nehalem`` (SSE kernels instead of Haswell's or SkylakeX's);
* glibc's libm and string functions: ``GLIBC_TUNABLES`` hides AVX, AVX2, FMA and AVX-512 from its ifuncs;
* Embree's ray kernels (an ISA per CPU; embreex offers no switch): every hit distance it returns is moved by
  up to 4 float32 ULPs, the size of the differences between its SSE, AVX2 and AVX-512 kernels;
* Pillow's zlib-ng (deflate output that depends on the CPU): no picture may come from it, every PNG of the
  two stages must be exactly :func:`anavi.png.encode_png` of its pixels.
"""

from __future__ import annotations

import hashlib
import io
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from anavi.png import encode_png
from tests.support.params import TINY, merge
from tests.support.projects import ROOT

#: Loaded first by the emulated run (``sitecustomize``): Embree's hits with float32-sized noise.
EMBREE_NOISE = textwrap.dedent('''
    import numpy as np
    from trimesh.ray import ray_pyembree

    _intersects_id = ray_pyembree.RayMeshIntersector.intersects_id
    _rng = np.random.default_rng(12345)

    def _noisy(self, ray_origins, ray_directions, *args, **kwargs):
        out = _intersects_id(self, ray_origins, ray_directions, *args, **kwargs)
        if kwargs.get("return_locations") and len(out) == 3 and len(out[2]):
            tri, ray, loc = out
            o = np.asarray(ray_origins, dtype=np.float64)[ray]
            d = np.asarray(ray_directions, dtype=np.float64)[ray]
            d = d / np.linalg.norm(d, axis=1, keepdims=True)
            t = np.einsum("ij,ij->i", loc - o, d)
            ulps = _rng.integers(-4, 5, size=len(t))
            t = t + ulps * np.spacing(np.abs(t).astype(np.float32)).astype(np.float64)
            return tri, ray, o + d * t[:, None]
        return out

    ray_pyembree.RayMeshIntersector.intersects_id = _noisy
''')

OTHER_CPU = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Nehalem",
    "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX,-AVX2,-FMA,-AVX512F,-AVX512VL,-AVX512BW,-AVX512DQ",
}


def _run(project: Path, env: dict[str, str]) -> dict[str, str]:
    """``anavi scenes`` then ``anavi poses`` in ``project`` with ``env``; sha256 of every output file."""
    for stage in ("scenes", "poses"):
        res = subprocess.run([sys.executable, "-m", "anavi.cli", "--params", "params.yaml", stage],
                             cwd=project, env=env, capture_output=True, text=True, timeout=900)
        assert res.returncode == 0, f"anavi {stage}: {res.stderr[-3000:]}"
    return {str(p.relative_to(project)): hashlib.sha256(p.read_bytes()).hexdigest()
            for folder in ("data/scenes", "data/poses") for p in sorted((project / folder).rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def runs(tmp_path_factory, prefect_server) -> dict:
    params = merge(yaml.safe_load((ROOT / "params.yaml").read_text()), {"scenes": TINY["scenes"], "poses": TINY["poses"]})
    base = {k: v for k, v in os.environ.items() if k not in OTHER_CPU}
    base.update(PREFECT_API_URL=prefect_server, PREFECT_SERVER_ANALYTICS_ENABLED="false",
                PYTHONPATH=os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    out = {}
    for name in ("here", "other"):
        project = tmp_path_factory.mktemp(f"cpu-{name}")
        (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
        (project / "data").mkdir()
        (project / "data" / "imports").symlink_to(ROOT / "data" / "imports")
        env = dict(base)
        if name == "other":
            site = project / "site"
            site.mkdir()
            (site / "sitecustomize.py").write_text(EMBREE_NOISE)
            env.update(OTHER_CPU, PYTHONPATH=os.pathsep.join([str(site), base["PYTHONPATH"]]))
        out[name] = (project, _run(project, env))
    return out


def test_the_emulation_reaches_the_libraries(runs, tmp_path):
    """The switches are live: numpy dispatches no x86-64-v3/v4 loop under them, and the Embree shim moves hits."""
    env = {**os.environ, **OTHER_CPU}
    res = subprocess.run([sys.executable, "-c", "import numpy; from numpy._core._multiarray_umath import "
                          "__cpu_features__ as f; print(f['X86_V3'], f.get('X86_V4'))"], env=env, capture_output=True,
                         text=True, timeout=60, check=True)
    assert res.stdout.split() == ["False", "False"]
    (tmp_path / "sitecustomize.py").write_text(EMBREE_NOISE)
    probe = ("import numpy as np, trimesh; from trimesh.ray.ray_pyembree import RayMeshIntersector as R; "
             "m = trimesh.creation.box((2.0, 2.0, 2.0)); o = np.tile([0.1, 0.2, 5.0], (64, 1)); "
             "d = np.tile([0.0, 0.0, -1.0], (64, 1)); _, _, loc = R(m).intersects_id(o, d, return_locations=True); "
             "print(np.unique(loc[:, 2]).size)")
    res = subprocess.run([sys.executable, "-c", probe], env={**os.environ, "PYTHONPATH": str(tmp_path)},
                         capture_output=True, text=True, timeout=60, check=True)
    assert int(res.stdout) > 1  # 64 equal rays, several different hits


def test_scenes_and_poses_are_the_same_bytes_on_another_cpu(runs):
    here, other = runs["here"][1], runs["other"][1]
    assert here.keys() == other.keys()
    differ = sorted(k for k in here if here[k] != other[k])
    assert not differ, f"files that depend on the CPU: {differ[:10]}"
    assert any(k.endswith(".ply") for k in here) and any(k.endswith(".npz") for k in here)


def test_every_picture_is_the_deterministic_encoding_of_its_pixels(runs):
    """No PNG from Pillow's zlib-ng: each one is :func:`anavi.png.encode_png` of what it decodes to."""
    project = runs["here"][0]
    pngs = sorted(p for folder in ("data/scenes", "data/poses") for p in (project / folder).rglob("*.png"))
    assert len(pngs) >= 8
    for p in pngs:
        payload = p.read_bytes()
        with Image.open(io.BytesIO(payload)) as im:
            assert payload == encode_png(np.asarray(im)), f"{p.name} was not written by anavi.png"
