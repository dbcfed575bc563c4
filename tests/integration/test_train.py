"""The ``train`` stage and ``anavi predict`` end to end on the tiny pipeline outputs."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest
from PIL import Image

from anavi.acoustics.labels import PARAMETER_KEYS
from anavi.config import load_params
from anavi.io import read_dataset, samples_dir
from anavi.io.runs import read_run_record
from anavi.models.predict import load_checkpoint, predict_grid, predict_one
from anavi.schemas import VIEWS, labels_schema
from anavi.vision import decode_panorama
from tests.support.params import TINY_MODELS
from tests.support.projects import run_cli

LABELS = labels_schema(PARAMETER_KEYS)


def test_every_model_trains_into_its_folder(trained):
    for key in TINY_MODELS:
        out = trained / "data" / "train" / key
        assert {"best.pt", "metrics.csv", "summary.json", "run.json"} <= {p.name for p in out.iterdir()}, key
        assert not (out / "last.pt").exists(), f"{key}: last.pt is removed once the run finished"
        summary = json.loads((out / "summary.json").read_text())
        assert summary["model"] == key and summary["n_train"] > 0 and summary["n_val"] > 0
        assert np.isfinite(summary["best_val_mae_db"])
        _, spec = load_checkpoint(out / "best.pt", expect_name=key)
        want = load_params(trained / "params.yaml").train.spec(key)
        assert spec == want.for_seed(summary["chosen_seed"]) and sorted(summary["seeds"]) == [str(s) for s in want.seeds]
        if want.n_seeds > 1:
            assert {f"seed-{s}" for s in want.seeds} <= {p.name for p in out.iterdir()}
            best = min(summary["seeds"].items(), key=lambda kv: kv[1]["best_val_loss"])
            assert int(best[0]) == summary["chosen_seed"]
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


@pytest.mark.parametrize("key", ["ego", "pano_depth", "dirdismlp", "look_rgbd"])
def test_predict_grid_picture_and_table(trained, tmp_path, capsys, key):
    path, depth, _ = _panorama_file(trained, tmp_path)
    png = tmp_path / f"{key}.png"
    args = ["predict", key, "--grid", str(png), "--grid-directions", "16", "--grid-distances", "11"]
    args += ["--panorama", str(path)] if key in ("ego", "look_rgbd") else []
    args += ["--depth", str(depth)] if key in ("pano_depth", "look_rgbd") else []
    assert run_cli(trained, *args) == 0
    assert Image.open(png).size[0] > 300
    out = capsys.readouterr().out
    assert "16 directions x 11 distances" in out
    ck = load_checkpoint(trained / "data" / "train" / key / "best.pt")
    grid = predict_grid(ck, None if key not in ("ego", "look_rgbd") else np.asarray(Image.open(path).convert("RGB")),
                        [0.0, 90.0], [1.0, 2.0],
                        depth_m=np.load(depth) if key in ("pano_depth", "look_rgbd") else None)
    assert grid.shape == (2, 2) and np.all((grid >= 0) & (grid <= 128))


def test_predict_grid_matches_predict_one(trained, tmp_path):
    _, depth_file, rgb = _panorama_file(trained, tmp_path)
    depth = np.load(depth_file)
    depth = np.asarray(Image.fromarray(depth.astype(np.float32)).resize(rgb.shape[1::-1]))  # as the panorama
    for key in ("pano", "ego", "pano_ce16", "look_rgb", "look_rgbd"):
        ck = load_checkpoint(trained / "data" / "train" / key / "best.pt")
        dep = depth if key == "look_rgbd" else None
        grid = predict_grid(ck, rgb, [10.0, 200.0, 359.95, 0.05, 0.15], [0.5, 4.0], depth_m=dep)
        for i, d in enumerate((10.0, 200.0)):
            for j, r in enumerate((0.5, 4.0)):
                assert grid[i, j] == pytest.approx(predict_one(ck, rgb, d, r, depth_m=dep), abs=1e-3), (key, d, r)
        if key.startswith("look"):  # the bearing is an angle: the 0.1-degree step across 0/360 degrees is
            # no bigger than the next 0.1-degree step (a seam would be a jump of many of them)
            seam, step = np.abs(grid[2] - grid[3]), np.abs(grid[3] - grid[4])
            assert (seam <= 3 * step + 1e-3).all(), (key, seam, step)


def test_weights_sim_needs_a_fitting_pretrain_output(trained, tmp_path, capsys):
    import yaml

    params = yaml.safe_load((trained / "params.yaml").read_text())
    params["train"]["models"]["look_rgb"]["weights_path"] = str(tmp_path / "nowhere" / "encoder.pt")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    (tmp_path / "data").symlink_to(trained / "data")
    capsys.readouterr()
    assert run_cli(tmp_path, "train", "look_rgb", "--out", str(tmp_path / "out"), "--no-progress") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nowhere/encoder.pt: no pretrained encoder" in err[0]
    assert not (tmp_path / "out").exists()
    import torch

    ck = torch.load(trained / "data" / "pretrain" / "encoder.pt", weights_only=True)
    ck["inputs"] = ["rgb"]
    torch.save(ck, tmp_path / "rgb_only.pt")
    params["train"]["models"]["look_rgb"]["name"] = "look_depth"
    params["train"]["models"]["look_rgb"]["weights_path"] = str(tmp_path / "rgb_only.pt")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    assert run_cli(tmp_path, "train", "look_rgb", "--out", str(tmp_path / "out"), "--no-progress") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pretrained for inputs ['rgb'], not 'depth'" in err[0]


def test_predict_refuses_a_nan_bearing(trained, tmp_path, capsys):
    path, _, _ = _panorama_file(trained, tmp_path)
    capsys.readouterr()
    assert run_cli(trained, "predict", "look_rgb", "--panorama", str(path), "--direction", "nan",
                   "--distance", "2") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "direction" in err[0] and "finite" in err[0]


def test_predict_bad_input(trained, tmp_path, capsys):
    path, depth, _ = _panorama_file(trained, tmp_path)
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
        (["predict", "pano", "--panorama", str(path), "--depth", str(depth), "--direction", "0", "--distance", "1"],
         f"--depth {depth}: model pano does not read depth (models that do: pano_depth,"),
        (["predict", "dirdismlp", "--panorama", str(path), "--direction", "0", "--distance", "1"],
         f"--panorama {path}: model dirdismlp does not read an RGB panorama"),
        (["predict", "nosuchmodel", "--direction", "0", "--distance", "1"],
         "anavi predict: error: train.models has no model 'nosuchmodel' (known: heuristic,"),  # no stray quotes
    ]
    square = tmp_path / "square.png"
    Image.new("RGB", (256, 256)).save(square)
    minus = tmp_path / "minus.npy"
    np.save(minus, np.full((64, 256), -1.0))
    nan = tmp_path / "nan.npy"
    np.save(nan, np.where(np.arange(256) == 5, np.nan, 2.0) * np.ones((64, 1)))
    grid = ["--panorama", str(path), "--grid", str(tmp_path / "g.png")]
    cases += [
        (["predict", "pano", "--panorama", str(square), "--direction", "0", "--distance", "1"],
         f"{square}: 256x256 px is not a panorama of four 90-degree views side by side, which is 4 x as wide"),
        (["predict", "pano_depth", "--depth", str(minus), "--direction", "0", "--distance", "1"],
         f"{minus}: 16384 of 16384 depth values are not > 0 m (e.g. -1 at row 0, column 0)"),
        (["predict", "pano_depth", "--depth", str(nan), "--direction", "0", "--distance", "1"],
         f"{nan}: 64 of 16384 depth values are not > 0 m (e.g. nan at row 0, column 5)"),
        (["predict", "pano", *grid, "--grid-directions", "0"], "--grid-directions must be at least 1, got 0"),
        (["predict", "pano", *grid, "--grid-directions", "-5"], "--grid-directions must be at least 1, got -5"),
        (["predict", "pano", *grid, "--grid-distances", "0"], "--grid-distances must be at least 1, got 0"),
        (["predict", "pano", *grid, "--grid-min-distance", "5", "--grid-max-distance", "2"],
         "--grid-max-distance (2 m) must exceed --grid-min-distance (5 m) for 41 distances"),
        (["predict", "pano", "--sample-id", "nosuch-p00000-l00"], "no sample with sample_id 'nosuch-p00000-l00'"),
        (["predict", "pano", "--sample-id", "x", "--distance", "2"],
         "--sample-id takes the panorama, direction and distance from the dataset: drop --distance"),
    ]
    for args, message in cases:
        capsys.readouterr()
        assert run_cli(trained, *args) == 2, args
        err = capsys.readouterr().err.strip()
        assert err.startswith("anavi predict: error:") and message in err, (args, err)
        assert len(err.splitlines()) == 1
    assert not (tmp_path / "g.png").exists()  # nothing written by a refused grid


def test_predict_warns_outside_the_training_range(trained, tmp_path, capsys):
    path, _, _ = _panorama_file(trained, tmp_path)
    summary = json.loads((trained / "data" / "train" / "pano" / "summary.json").read_text())
    lo, hi = summary["train_range"]["distance_m"]
    for far in ("100", "1e6"):
        capsys.readouterr()
        assert run_cli(trained, "predict", "pano", "--panorama", str(path), "--direction", "45", "--distance", far) == 0
        out, err = capsys.readouterr()
        assert out.split()[1] == "dB"  # the prediction is printed ...
        warning = next(line for line in err.splitlines() if line.startswith("anavi predict: warning:"))
        assert f"distance {float(far):g} m lies outside the training range" in warning  # ... with the range named
        assert f"trained on distances {lo:.2f}-{hi:.2f} m" in warning
    capsys.readouterr()
    inside = f"{(lo + hi) / 2:.3f}"
    direction = summary["train_range"]["direction_deg"][0]
    assert run_cli(trained, "predict", "pano", "--panorama", str(path), "--direction", f"{direction}",
                   "--distance", inside) == 0
    assert "warning" not in capsys.readouterr().err


def test_predict_grid_of_one_distance(trained, tmp_path, capsys, recwarn):
    path, _, _ = _panorama_file(trained, tmp_path)
    png = tmp_path / "one.png"
    capsys.readouterr()
    assert run_cli(trained, "predict", "dirdismlp", "--panorama", str(path), "--grid", str(png), "--grid-distances",
                   "1", "--grid-min-distance", "3", "--grid-directions", "16") == 0
    out = capsys.readouterr().out
    assert "16 directions x 1 distances (3 m)" in out and png.is_file()
    assert not [w for w in recwarn if "matplotlib" in str(w.filename)], [str(w.message) for w in recwarn]


def test_predict_sample_id_prints_the_label(trained, capsys):
    labels = read_dataset(samples_dir(trained / "data" / "labels"), LABELS)
    row = labels.slice(3, 1).to_pylist()[0]
    for key in ("pano", "dirdismlp", "pano_depth"):
        capsys.readouterr()
        assert run_cli(trained, "predict", key, "--sample-id", row["sample_id"]) == 0
        out = capsys.readouterr().out
        ck = load_checkpoint(trained / "data" / "train" / key / "best.pt")
        views = read_dataset(samples_dir(trained / "data" / "views"), VIEWS)
        view = next(v for v in views.to_pylist() if v["pose_id"] == row["pose_id"])
        pano = decode_panorama(view)
        want = predict_one(ck, pano.rgb if key == "pano" else None, row["direction_deg"], row["distance_m"],
                           depth_m=pano.depth_m if key == "pano_depth" else None)
        assert out.startswith(f"{want:.2f} dB predicted, label {row['max_db']:.2f} dB"), out
        assert f"sample {row['sample_id']} (split {row['split']}, scene {row['scene_id']}" in out


def test_views_export_writes_the_stored_panorama(trained, tmp_path, capsys):
    views = read_dataset(samples_dir(trained / "data" / "views"), VIEWS)
    row = views.slice(1, 1).to_pylist()[0]
    pano = decode_panorama(row)
    out = tmp_path / "export"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert run_cli(trained, "views", "export", row["scene_id"], row["pose_id"], "--out", str(out)) == 0
    p = row["pose_id"]
    assert (out / "keep.txt").read_text() == "mine"
    np.testing.assert_array_equal(np.asarray(Image.open(out / f"{p}.rgb.png")), pano.rgb)
    np.testing.assert_array_equal(np.load(out / f"{p}.depth.npy"), pano.depth_m)
    np.testing.assert_array_equal(np.load(out / f"{p}.category_ids.npy"), pano.category_id)
    np.testing.assert_array_equal(np.load(out / f"{p}.material_ids.npy"), pano.material_id)
    legend = (out / f"{p}.legend.csv").read_text().splitlines()
    assert legend[0] == "kind,id,name,r,g,b,pixels"
    counts = {(r.split(",")[0], int(r.split(",")[1])): int(r.split(",")[-1]) for r in legend[1:]}
    assert sum(v for (k, _), v in counts.items() if k == "category") == pano.category_id.size
    ids = Image.open(out / f"{p}.category_ids.png")
    assert ids.size == (pano.rgb.shape[1], pano.rgb.shape[0])
    meta = json.loads((out / f"{p}.view.json").read_text())
    assert meta["scene_id"] == row["scene_id"] and meta["camera_xyz_m"] == [row["camera_x"], row["camera_y"],
                                                                            row["camera_z"]]
    # the exported depth is what predict reads
    capsys.readouterr()
    assert run_cli(trained, "predict", "pano_depth", "--depth", str(out / f"{p}.depth.npy"), "--direction", "10",
                   "--distance", "2") == 0
    for args, message in [((row["scene_id"], "nope"), f"scene {row['scene_id']!r} has no pose_id 'nope'"),
                          (("nosuchscene", p), "no panoramas of scene 'nosuchscene'")]:
        capsys.readouterr()
        assert run_cli(trained, "views", "export", *args, "--out", str(tmp_path / "bad")) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("anavi views: error:") and message in err and len(err.splitlines()) == 1
        assert not (tmp_path / "bad").exists()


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


def _profiles(folder):
    """A calibrated action profile with an octave spectrum in ``folder/action_profiles.parquet``."""
    import pandas as pd

    from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_tag

    band = np.linspace(40.0, 60.0, len(GAIN_BANDS_HZ))
    laeq = float(10 * np.log10(np.sum(10 ** (band / 10))))
    row = {"robot": "vacuum", "action": "clean", "speed": "normal", "level_unit": "dB SPL", "n": 1,
           "laeq_1m_db": laeq, "lafmax_1m_db": laeq + 1.5,
           **{f"band_laeq_1m_db_{band_tag(fc)}": v for fc, v in zip(GAIN_BANDS_HZ, band)}}
    folder.mkdir(parents=True, exist_ok=True)
    pd.DataFrame([row]).to_parquet(folder / "action_profiles.parquet")
    return band, laeq


def test_predict_an_actions_level_at_the_listener(trained, tmp_path, capsys):
    """``--action``: the listener's LAeq/LAFmax in dB(A) from the model's gain head, each line saying what it is;
    ``anavi actions`` lists the profiles; an unknown action is one line naming the known ones."""
    from anavi.acoustics.transfer import shortcut_level_db
    from anavi.models.predict import predict_one_gains

    path, _, _ = _panorama_file(trained, tmp_path)
    band, laeq = _profiles(tmp_path / "rec")
    capsys.readouterr()
    assert run_cli(trained, "predict", "look_rgb", "--panorama", str(path), "--direction", "30", "--distance", "2.5",
                   "--action", "vacuum/clean/normal", "--recordings", str(tmp_path / "rec")) == 0
    out = capsys.readouterr().out.splitlines()
    assert "max dB (the paper's label" in out[0] and "not a level at the listener" in out[0]
    ck = load_checkpoint(trained / "data" / "train" / "look_rgb" / "best.pt")
    want = float(shortcut_level_db(band, predict_one_gains(ck, np.asarray(Image.open(path).convert("RGB")), 30.0, 2.5)))
    assert out[1].startswith(f"{want:.1f} dB(A) LAeq, {want + 1.5:.1f} dB(A) LAFmax at the listener: vacuum/clean/normal")
    assert "steady-state octave-band estimate" in out[1]
    assert run_cli(trained, "predict", "look_rgb", "--panorama", str(path), "--direction", "30", "--distance", "2.5",
                   "--action", "vacuum/brush/fast", "--recordings", str(tmp_path / "rec")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown action 'vacuum/brush/fast' (known: vacuum/clean/normal" in err[0]
    assert run_cli(trained, "predict", "pano", "--panorama", str(path), "--direction", "30", "--distance", "2.5",
                   "--action", "vacuum/clean/normal", "--recordings", str(tmp_path / "rec")) == 2
    assert "has no gain head" in capsys.readouterr().err
    assert run_cli(trained, "actions", "--recordings", str(tmp_path / "rec")) == 0
    listed = capsys.readouterr().out
    assert "vacuum/clean/normal" in listed and f"{laeq:.1f}" in listed and "dB(A)" in listed
    assert run_cli(trained, "actions", "--recordings", str(tmp_path / "none")) == 2
    assert "no action profiles" in capsys.readouterr().err
