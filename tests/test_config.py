"""params.yaml validation: defaults, unknown keys, wrong types, bad ranges name the key."""

import pytest

from anavi.config import ConfigError, Params, block_hash, load_params, parse_params


def test_repository_params_validate():
    params = load_params("params.yaml")
    assert params.scenes.n_scenes > 0
    assert params.poses.cell_size_m == pytest.approx(0.1)


def test_defaults_follow_the_paper():
    p = Params()
    assert p.poses.n_centres == 100
    assert p.poses.listener_radius_m == 10.0
    assert p.poses.robot_radius_from_centre_m == 20.0
    assert p.poses.samples_per_scene.model_dump() == {"train": 5000, "val": 500, "test": 500}
    assert p.scenes.n_scenes == 85 and p.scenes.split_ratios.model_dump() == {"train": 59, "val": 11, "test": 15}
    assert p.poses.source_height_m < 0.05  # the paper's sources sat on the floor
    assert p.rir.rlr.global_volume == 0.25 and p.rir.rlr.thread_count == 1
    assert p.labels.rho_kg_m3 == 1.225 and p.labels.c_m_s == 343.0


@pytest.mark.parametrize(
    "data, key",
    [
        ({"poses": {"robot_radius": 0.3}}, "poses.robot_radius: unknown key"),
        ({"bogus": {}}, "bogus: unknown key"),
        ({"scenes": {"n_scenes": "many"}}, "scenes.n_scenes:"),
        ({"poses": {"robot_radius_m": -0.25}}, "poses.robot_radius_m:"),
        ({"poses": {"listeners_per_robot": 0}}, "poses.listeners_per_robot:"),
        ({"poses": {"samples_per_scene": {"train": -1, "val": 1, "test": 1}}}, "poses.samples_per_scene.train:"),
        ({"scenes": {"ceiling_height_m": [3.5, 2.4]}}, "scenes.ceiling_height_m:"),
        ({"scenes": {"imports": [{"path": "x.obj", "up_axis": "w"}]}}, "scenes.imports.0.up_axis:"),
        ({"scenes": {"imports": [{"path": "x.obj", "units": "mm", "unit_scale": 0.001}]}}, "scenes.imports.0:"),
        ({"poses": {"cell_size_m": float("nan")}}, "poses.cell_size_m:"),
        ({"rir": {"split_fidelity": {"train": "fast", "val": "cheap", "test": "reference"}}},
         "rir: Value error, split_fidelity.train: unknown fidelity 'fast' (rir.fidelities has cheap, reference)"),
        ({"rir": {"fidelities": {"cheap": {"rays": 0}, "reference": {"rays": 5000}}}}, "rir.fidelities.cheap.rays:"),
        ({"rir": {"fidelities": {"cheap": {"rays": 100, "calls": 0}, "reference": {"rays": 5000}}}},
         "rir.fidelities.cheap.calls:"),
        ({"rir": {"split_fidelity": {"train": "cheap", "val": "cheap", "test": "cheap"},
                  "fidelities": {"cheap": {"rays": 1000}, "reference": {"rays": 5000, "calls": 2}}}}, None),
        ({"rir": {"split_fidelity": {"train": "reference", "val": "cheap", "test": "cheap"}}},
         "split_fidelity.test: 'cheap' is cheaper than the train split's 'reference'"),
        ({"rir": {"split_fidelity": {"train": "cheap", "val": "cheap"}}}, "split_fidelity: no fidelity for split 'test'"),
        ({"rir": {"checks": {"noise_pairs": -1}}}, "rir.checks.noise_pairs:"),
        ({"labels": {"bias_correction": "always"}}, "labels.bias_correction:"),
    ],
)
def test_bad_params_name_the_key(data, key):
    if key is None:  # the same fidelity for every split is allowed (the paper's setting)
        assert parse_params(data, "params.yaml").rir.fidelity("test").rays == 1000
        return
    with pytest.raises(ConfigError) as err:
        parse_params(data, "params.yaml")
    msg = str(err.value)
    assert msg.startswith("params.yaml: ")
    assert key in msg
    assert "\n" not in msg


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_params(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenes: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_params(bad)
    top = tmp_path / "list.yaml"
    top.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_params(top)
    with pytest.raises(ConfigError, match="^params file: the path is empty"):  # --params ''
        load_params("")
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing\n")
    for path in (empty, "/dev/null"):
        with pytest.raises(ConfigError, match=f"^{path}: params file is empty"):
            load_params(path)


def test_json_options_of_flow_scripts_say_what_json_wants():
    import argparse

    from flows.api import json_argument

    assert json_argument('{"bootstrap": 100}') == {"bootstrap": 100}
    with pytest.raises(argparse.ArgumentTypeError, match=r"not JSON \(.* of ''\); give e.g."):
        json_argument("")


def test_block_hash_changes_with_values_only():
    a, b = Params().poses, Params().poses.model_copy(update={"cell_size_m": 0.2})
    assert block_hash(a) == block_hash(Params().poses)
    assert block_hash(a) != block_hash(b)


def test_paper_scale_params_validate():
    paper = load_params("params-paper.yaml")
    assert paper.scenes.n_scenes == 85
    assert paper.poses.samples_per_scene.model_dump() == {"train": 5000, "val": 500, "test": 500}
    assert paper.labels.reciprocity and paper.rir.rlr.indirect_ray_count == 5000
    assert {s: paper.rir.fidelity(s).rays for s in ("train", "val", "test")} == {"train": 5000, "val": 5000, "test": 5000}
    assert paper.views.width_px == 256 and paper.views.height_px == 256


def test_overrides_merge_into_their_block_and_name_bad_keys(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("rir:\n  chunk_poses: 4\n  rlr: {indirect_ray_count: 5000, max_ir_length_s: 2.0}\n")
    p = load_params(path, "rir", {"rlr.indirect_ray_count": 1000, "task_runner": {"workers": 1}})
    assert p.rir.rlr.indirect_ray_count == 1000 and p.rir.rlr.max_ir_length_s == 2.0  # merged, not replaced
    assert p.rir.chunk_poses == 4 and p.rir.task_runner.workers == 1
    assert load_params(path, "rir", {}) == load_params(path)
    for overrides, key in [({"bogus": 1}, "rir.bogus: unknown key"), ({"rlr.rays": 1}, "rir.rlr.rays: unknown key"),
                           ({"chunk_poses": 0}, "rir.chunk_poses:")]:
        with pytest.raises(ConfigError) as err:
            load_params(path, "rir", overrides)
        # the overrides are to blame, not the file they change
        assert str(err.value).startswith(f"overrides (on {path}): ") and key in str(err.value)
        assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="no such params block"):
        load_params(path, "rirr", {"chunk_poses": 2})
    path.write_text("rir:\n  chunk_poses: 0\n")  # the file's own error names the file, overrides or not
    with pytest.raises(ConfigError, match=f"^{path}: rir.chunk_poses:"):
        load_params(path, "rir", {"rlr.indirect_ray_count": 1000})
