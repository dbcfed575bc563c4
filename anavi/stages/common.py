"""Helpers shared by the stage modules: seeds, sample folders, pictures, the scenes table."""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import re
from pathlib import Path

import pyarrow as pa
from PIL import Image

from anavi.io import SAMPLES, atomic_write_bytes, checks_dir, read_table, samples_dir  # noqa: F401 (re-exported)
from anavi.plotting import png_bytes  # noqa: F401 (re-exported)
from anavi.png import image_png
from anavi.schemas import SCENES
from anavi.seeds import stable_seed  # noqa: F401 (re-exported)
from anavi.semantics.mesh import load_scene_mesh  # noqa: F401 (re-exported)

log = logging.getLogger("anavi")

SCENE_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def result_format(result_type: type | None, schema: pa.Schema) -> str:
    """What a cached unit result looks like, for its cache key: the result's dataclass fields (``None``
    for a bare table) and its table's schema, as a short hash.  A result cached by code whose result
    had other fields or another schema then has another key, so it is never handed to code that would
    misread it (Prefect's result store outlives upgrades).  The schema counts by its columns' names, types and
    nullability, not by their units and meanings (field metadata): the writer takes those from the schema, so
    a reworded meaning does not throw away the cached simulations."""
    fields = [f.name for f in dataclasses.fields(result_type)] if result_type is not None else None
    shape = schema.to_string(show_schema_metadata=False, show_field_metadata=False)
    text = f"{getattr(result_type, '__qualname__', 'Table')}{fields}|{shape}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def read_scenes(scenes_dir: str | Path) -> pa.Table:
    """The ``scenes`` table of a scenes folder."""
    return read_table(Path(scenes_dir) / "scenes.parquet", SCENES)


def contact_sheet_png(images: list[Path], out: Path, thumb: int = 640, cols: int = 3) -> None:
    if not images:
        return
    rows = -(-len(images) // cols)
    sheet = Image.new("RGB", (cols * thumb, rows * thumb), "white")
    for k, path in enumerate(images):
        with Image.open(path) as im:
            im = im.convert("RGB")
            im.thumbnail((thumb, thumb))
            sheet.paste(im, ((k % cols) * thumb, (k // cols) * thumb))
    atomic_write_bytes(out, image_png(sheet))
