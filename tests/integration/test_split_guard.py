"""The split guard: no test-split scene or pose reaches pretrain, train, the label calibration or any fit.

The tiny pipeline's test split is poisoned in a copy of the project (test labels 40 dB louder, test
panoramas' colours inverted and depths halved, test IRs 20 dB louder) and the stages that fit something
run again on the copy: the label calibration (``labels``), the pretrained encoder (``pretrain``) and every
kind of model (``train``: closed-form fits, the MLP, a panorama model, a direction-aware model).  Whatever
they fitted must be bit-identical to the untouched run's: had one test sample been read, it would differ.
"""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import torch
from PIL import Image

from tests.support.params import TINY_MODELS
from tests.support.projects import run_cli

#: one model of each kind of fit (the closed forms, the MLP, the paper's image model, a direction-aware one)
GUARDED = ("dislinreg", "distance_law", "oracle_geometry", "dirdismlp", "pano", "look_rgb")


def _invert_png(data: bytes) -> bytes:
    with Image.open(io.BytesIO(data)) as im:
        arr = 255 - np.asarray(im.convert("RGB"))
    buf = io.BytesIO()
    Image.fromarray(arr).save(buf, format="PNG")
    return buf.getvalue()


def _poison(folder: Path, columns: dict) -> int:
    """Rewrite every Parquet file of the test split under ``folder`` with ``columns`` (name -> function of the
    column's Python values) applied; returns the number of files changed."""
    files = sorted(p for p in folder.rglob("*.parquet") if "split=test" in p.as_posix())
    for path in files:
        table = pq.read_table(path)
        for name, fn in columns.items():
            i = table.schema.get_field_index(name)
            field = table.schema.field(i)
            table = table.set_column(i, field, pa.array(fn(table.column(name).to_pylist()), type=field.type))
        pq.write_table(table, path)
    return len(files)


def _half_depth(blobs: list[bytes]) -> list[bytes]:
    return [(np.frombuffer(b, dtype="<f2") * np.float16(0.5)).astype("<f2").tobytes() for b in blobs]


def _state(path: Path) -> dict[str, torch.Tensor]:
    ck = torch.load(path, map_location="cpu", weights_only=False)
    sd = ck.get("state_dict", ck.get("encoder", ck))
    return {k: v for k, v in sd.items() if isinstance(v, torch.Tensor)}


def _same(a: Path, b: Path) -> None:
    sa, sb = _state(a), _state(b)
    assert sa.keys() == sb.keys() and sa, a
    for k in sa:
        assert torch.equal(sa[k], sb[k]), f"{a.parent.name}: {k} differs once the test split is changed"


def test_no_test_data_reaches_any_fit(trained, tmp_path):
    assert set(GUARDED) <= set(TINY_MODELS)
    copy = tmp_path / "poisoned"
    shutil.copytree(trained, copy, ignore=shutil.ignore_patterns("train", "evaluate", "report", "plan", "maps"))
    assert _poison(copy / "data" / "rir", {"ir_scale": lambda v: [x * 10.0 for x in v]}) > 0
    assert run_cli(copy, "labels") == 0
    assert _poison(copy / "data" / "labels", {"max_db": lambda v: [x + 40.0 for x in v]}) > 0
    assert _poison(copy / "data" / "views", {"rgb_png": lambda v: [_invert_png(b) for b in v],
                                             "depth_f16": _half_depth}) > 0

    # the poison took: the copy's test labels differ from the original's
    test_db = [pc.sum(pq.read_table(p).column("max_db")).as_py()
               for root in (trained, copy) for p in sorted((root / "data" / "labels").rglob("split=test/**/*.parquet"))[:1]]
    assert test_db[1] != test_db[0]

    # the label calibration (train pairs only) and the train / val labels are unchanged
    orig, pois = (json.loads((r / "data" / "labels" / "summary.json").read_text()) for r in (trained, copy))
    assert orig["calibration"] is not None and pois["calibration"] == orig["calibration"]
    for split in ("train", "val"):
        for p in sorted((trained / "data" / "labels").rglob(f"split={split}/**/*.parquet")):
            q = copy / p.relative_to(trained)
            assert pq.read_table(q).to_pandas().equals(pq.read_table(p).to_pandas()), q  # NaN == NaN here

    assert run_cli(copy, "pretrain", "--no-progress") == 0
    _same(trained / "data" / "pretrain" / "encoder.pt", copy / "data" / "pretrain" / "encoder.pt")
    for key in GUARDED:
        assert run_cli(copy, "train", key, "--no-progress") == 0, key
        _same(trained / "data" / "train" / key / "best.pt", copy / "data" / "train" / key / "best.pt")
