"""The ``train`` stage and ``anavi predict`` end to end on the tiny pipeline outputs."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest
from PIL import Image

from anavi.config import load_params
from anavi.io import read_dataset, samples_dir
from anavi.io.runs import read_run_record
from anavi.models.train import load_checkpoint, predict_grid, predict_one
from anavi.schemas import VIEWS
from anavi.vision import decode_panorama
from tests.integration.conftest import TINY_MODELS, run_cli


def test_every_model_trains_into_its_folder(trained):
    for key in TINY_MODELS:
        out = trained / "data" / "train" / key
        assert {"best.pt", "metrics.csv", "summary.json", "run.json"} <= {p.name for p in out.iterdir()}, key
        assert not (out / "last.pt").exists(), f"{key}: last.pt is removed once the run finished"
        summary = json.loads((out / "summary.json").read_text())
        assert summary["model"] == key and summary["n_train"] > 0 and summary["n_val"] > 0
        assert np.isfinite(summary["best_val_mae_db"])
        model, spec = load_checkpoint(out / "best.pt", expect_name=key)
        assert spec == load_params(trained / "params.yaml").train.spec(key)
    epochs = (trained / "data" / "train" / "pano" / "metrics.csv").read_text().splitlines()
    assert epochs[0].startswith("epoch,train_loss,val_loss") and len(epochs) == 1 + 3


def test_another_run_in_the_folder_is_cleared_not_resumed(trained, tmp_path):
    out = tmp_path / "dirdismlp"
    shutil.copytree(trained / "data" / "train" / "pano", out)  # a finished run of another model
    (out / "last.pt").write_bytes((out / "best.pt").read_bytes())
    assert run_cli(trained, "train", "dirdismlp", "--out", str(out), "--no-progress") == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"] == "dirdismlp" and not read_run_record(out)["facts"]["resumed"]
    load_checkpoint(out / "best.pt", expect_name="dirdismlp")


def _panorama_file(project, tmp_path):
    views = read_dataset(samples_dir(project / "data" / "views"), VIEWS)
    pano = decode_panorama(views.slice(0, 1).to_pylist()[0])
    path = tmp_path / "pano.png"
    Image.fromarray(pano.rgb).resize((300, 77)).save(path)  # any size: resized to the model's input
    depth = tmp_path / "depth.npy"
    np.save(depth, np.where(np.isfinite(pano.depth_m), pano.depth_m, 10.0))
    return path, depth, np.asarray(Image.open(path).convert("RGB"))


def test_predict_prints_the_checkpoint_prediction(trained, tmp_path, capsys):
    path, _, rgb = _panorama_file(trained, tmp_path)
    capsys.readouterr()
    assert run_cli(trained, "predict", "pano", "--panorama", str(path), "--direction", "370",
                   "--distance", "2.5") == 0
    out = capsys.readouterr().out
    printed = float(out.split()[0])
    ck = load_checkpoint(trained / "data" / "train" / "pano" / "best.pt")
    rgb4 = np.asarray(Image.fromarray(rgb).resize((300, 77)))  # width 300 is a multiple of 4 already
    assert printed == pytest.approx(predict_one(ck, rgb4, 10.0, 2.5), abs=0.01)
    assert "taken as 10" in out


@pytest.mark.parametrize("key", ["ego", "pano_depth", "dirdismlp"])
def test_predict_grid_picture_and_table(trained, tmp_path, capsys, key):
    path, depth, _ = _panorama_file(trained, tmp_path)
    png = tmp_path / f"{key}.png"
    args = ["predict", key, "--grid", str(png), "--grid-directions", "16", "--grid-distances", "11"]
    args += ["--panorama", str(path)] if key == "ego" else []
    args += ["--depth", str(depth)] if key == "pano_depth" else []
    assert run_cli(trained, *args) == 0
    assert Image.open(png).size[0] > 300
    out = capsys.readouterr().out
    assert "16 directions x 11 distances" in out
    ck = load_checkpoint(trained / "data" / "train" / key / "best.pt")
    grid = predict_grid(ck, None if key != "ego" else np.asarray(Image.open(path).convert("RGB")),
                        [0.0, 90.0], [1.0, 2.0],
                        depth_m=np.load(depth) if key == "pano_depth" else None)
    assert grid.shape == (2, 2) and np.all((grid >= 0) & (grid <= 128))


def test_predict_grid_matches_predict_one(trained, tmp_path):
    _, _, rgb = _panorama_file(trained, tmp_path)
    for key in ("pano", "ego", "pano_ce16"):
        ck = load_checkpoint(trained / "data" / "train" / key / "best.pt")
        grid = predict_grid(ck, rgb, [10.0, 200.0], [0.5, 4.0])
        for i, d in enumerate((10.0, 200.0)):
            for j, r in enumerate((0.5, 4.0)):
                assert grid[i, j] == pytest.approx(predict_one(ck, rgb, d, r), abs=1e-3), (key, d, r)


def test_predict_bad_input(trained, tmp_path, capsys):
    path, _, _ = _panorama_file(trained, tmp_path)
    bad_img = tmp_path / "broken.png"
    bad_img.write_bytes(b"\x89PNG\r\n\x1a\n not an image")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"garbage")
    cases = [
        (["predict", "pano", "--checkpoint", str(trained / "data/train/ego/best.pt"), "--panorama", str(path),
          "--direction", "0", "--distance", "1"], "checkpoint of model 'ego', expected 'pano'"),
        (["predict", "pano", "--checkpoint", str(corrupt), "--panorama", str(path), "--direction", "0",
          "--distance", "1"], "not a readable checkpoint"),
        (["predict", "pano", "--panorama", str(bad_img), "--direction", "0", "--distance", "1"],
         "cannot decode the panorama image"),
        (["predict", "pano", "--panorama", str(path), "--direction", "0", "--distance", "-1"],
         "--distance must be >= 0"),
        (["predict", "pano", "--direction", "0", "--distance", "1"], "needs --panorama"),
        (["predict", "nosuchmodel", "--direction", "0", "--distance", "1"], "train.models has no model"),
    ]
    for args, message in cases:
        capsys.readouterr()
        assert run_cli(trained, *args) == 2, args
        err = capsys.readouterr().err.strip()
        assert err.startswith("anavi predict: error:") and message in err, (args, err)
        assert len(err.splitlines()) == 1


def test_train_rejects_shards_of_another_schema_version(trained, tmp_path, capsys):
    labels = tmp_path / "labels"
    shutil.copytree(trained / "data" / "labels", labels)
    part = next(samples_dir(labels).rglob("split=train/**/*.parquet"))
    table = pq.read_table(part)
    meta = dict(table.schema.metadata)
    meta[b"anavi.schema_version"] = b"0"
    pq.write_table(table.replace_schema_metadata(meta), part)
    out = tmp_path / "out"
    capsys.readouterr()
    assert run_cli(trained, "train", "dirdismlp", "--labels", str(labels), "--out", str(out)) == 2
    err = capsys.readouterr().err
    assert "schema version 0" in err and part.name in err
    assert not (out / "best.pt").exists()
