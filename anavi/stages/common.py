"""Helpers shared by the stage modules: seeds, sample folders, pictures, the scenes table."""

from __future__ import annotations

import hashlib
import io
import logging
import re
from pathlib import Path
from typing import Any

import pyarrow as pa

from anavi.io import SAMPLES, atomic_write_bytes, checks_dir, read_table, samples_dir  # noqa: F401 (re-exported)
from anavi.plotting import png_bytes  # noqa: F401 (re-exported)
from anavi.schemas import SCENES

log = logging.getLogger("anavi")

SCENE_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def stable_seed(*parts: Any) -> int:
    """A 63-bit seed from any printable parts (independent of Python's hash randomisation)."""
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def load_scene_mesh(mesh_path: str | Path, mesh_sha256: str, scene_id: str):
    """The ``SceneMesh`` of a scene, checked against the hash recorded in ``scenes.parquet``.

    Raises ``MeshError`` naming the file when it is missing, changed since the scenes stage, or corrupt.
    """
    from anavi.scenes.mesh import MeshError, SceneMesh, sha256_file

    mesh_path = Path(mesh_path)
    if not mesh_path.is_file():
        raise MeshError(f"{mesh_path}: mesh of scene {scene_id} not found")
    if sha256_file(mesh_path) != mesh_sha256:
        raise MeshError(f"{mesh_path}: sha256 differs from scenes.parquet (re-run the scenes stage)")
    return SceneMesh.load(mesh_path)


def read_scenes(scenes_dir: str | Path) -> pa.Table:
    """The ``scenes`` table of a scenes folder."""
    return read_table(Path(scenes_dir) / "scenes.parquet", SCENES)


def contact_sheet_png(images: list[Path], out: Path, thumb: int = 640, cols: int = 3) -> None:
    from PIL import Image

    if not images:
        return
    rows = -(-len(images) // cols)
    sheet = Image.new("RGB", (cols * thumb, rows * thumb), "white")
    for k, path in enumerate(images):
        with Image.open(path) as im:
            im = im.convert("RGB")
            im.thumbnail((thumb, thumb))
            sheet.paste(im, ((k % cols) * thumb, (k // cols) * thumb))
    buf = io.BytesIO()
    sheet.save(buf, format="PNG")
    atomic_write_bytes(out, buf.getvalue())
