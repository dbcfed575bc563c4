"""The ``plan`` stage and the ``anavi plan`` query end to end on a synthetic project.

The project holds the two-route scene's grid (``poses/grids``), a ``maps`` folder with two
fixed-listener simulator maps written through ``anavi.maps`` (``maps.json`` + ``levels/*.npz``), each with
an independent realisation (``judge_db``: the map plus a seeded 1.5 dB random error, as other engine calls
would draw), and a non-visual model checkpoint (``dirdismlp``, seeded) standing in for the trained ANP of
``plan.model``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from anavi.config import PlanParams
from anavi.maps import LevelMap
from anavi.planning.graph import PlanningError
from anavi.stages.plan import finish_plan, load_actions, path_planning_units, plan_scene
from tests.support.planning import two_route_scene

SCENE = "tworoute_0000"


def _project(root: Path) -> Path:
    grid, max_db, lxy, _, _ = two_route_scene()
    (root / "poses" / "grids").mkdir(parents=True)
    grid.save_npz(root / "poses" / "grids" / f"{SCENE}.npz")
    # coarse cells every 5th navigable cell; listeners in room 1 and in the south-west
    rows, cols = np.nonzero(grid.navigable)
    keep = (rows % 5 == 0) & (cols % 5 == 0)
    ij = np.column_stack([rows[keep], cols[keep]])
    x, y = grid.cell_to_world(ij[:, 0], ij[:, 1])
    xyz = np.column_stack([x, y, np.full(len(x), 0.3)])
    index = {"maps": [], "scenes": []}
    rng = np.random.default_rng(7)
    for k, anchor in enumerate([lxy, (1.0, 1.0)]):
        if k == 0:
            vals = max_db[ij[:, 0], ij[:, 1]]
        else:  # a listener in the open hall: free-field-ish fall-off
            vals = 100.0 - 20 * np.log10(np.maximum(np.hypot(x - anchor[0], y - anchor[1]), 0.5))
        ar, ac = (int(v) for v in grid.world_to_cell(*anchor))
        lm = LevelMap(SCENE, "fixed_listener", np.array([anchor[0], anchor[1], 1.5]), ij, xyz, vals, "simulator",
                      "test", f"{SCENE}-fixed_listener-{k}", (ar, ac), judge_db=vals + rng.normal(0, 1.5, len(vals)))
        rel = f"levels/{lm.map_id}.npz"
        lm.save_npz(root / "maps" / rel, grid)
        index["maps"].append({"map_id": lm.map_id, "scene_id": SCENE, "kind": lm.kind, "file": rel})
    (root / "maps" / "maps.json").write_text(json.dumps(index))
    from anavi.config import ModelSpec
    from anavi.models.checkpoint import build_model

    torch.manual_seed(0)
    spec = ModelSpec(name="dirdismlp")
    model = build_model(spec, load_weights=False)
    (root / "train" / "mlp").mkdir(parents=True)
    torch.save({"spec": spec.model_dump(), "state_dict": model.state_dict(), "epoch": 0, "val_loss": 0.0},
               root / "train" / "mlp" / "best.pt")
    params = {"plan": {"action": None, "model": "mlp", "n_triples": 8, "min_start_goal_m": 4.0, "example_pictures": 2,
                       "lambda_grid": [0.1, 1.0, 10.0]}}
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    return root


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    return _project(tmp_path_factory.mktemp("planproject"))


def test_stage_functions_end_to_end(project, tmp_path):
    # the paper's arithmetic (no plan.action spectrum: these synthetic maps have no octave gains)
    cfg = PlanParams(model="mlp", n_triples=8, min_start_goal_m=4.0, example_pictures=2, lambda_grid=[0.1, 1.0, 10.0],
                     action=None)
    actions, origin = load_actions(cfg, project / "recordings")  # absent: params levels
    with pytest.raises(PlanningError, match="plan.action 'stretch/move_forward/fast': no action profiles in"):
        load_actions(PlanParams(), project / "recordings")
    assert set(origin.values()) == {"params"}
    units = path_planning_units(cfg, project / "maps")
    assert [u["scene_id"] for u in units] == [SCENE] and units[0]["n_triples"] == 8
    out = tmp_path / "plan"
    res = plan_scene(units[0], cfg, 0.2, project / "poses", project / "maps", project / "train", actions, out)
    finish_plan([res], cfg, actions, origin, out)
    for f in ("results.csv", "pareto.csv", "pareto.png", "summary.json", *res["pictures"]):
        assert (out / f).is_file(), f
    assert len(res["pictures"]) == 2
    df = pd.read_csv(out / "results.csv")
    assert df["triple"].nunique() == 8
    assert set(df["source"]) == {"shortest", "simulator", "anp", "distance"}
    main = df[df["main"]]
    assert len(main) == 8 * 3 and main["feasible"].all()
    # in sample the oracle (judged on the very map it planned on) never hears more than the shortest path: its
    # cost (time + lambda exposure) is never worse than the shortest path's
    sim = main[main["source"] == "simulator"]
    assert (sim["time_s"] >= sim["shortest_time_s"] - 1e-6).all()
    assert (sim["insample_d_exposure_db"] <= 1e-6).all()
    # out of sample it is judged on the independent realisation: another number for the same path
    assert (sim["d_exposure_db"] - sim["insample_d_exposure_db"]).abs().max() > 1e-3
    s = json.loads((out / "summary.json").read_text())
    assert s["n_triples"] == 8 and s["judge_independent"] and s["judge"] == "simulator, independent realisation"
    assert set(s["sources"]) == {"simulator", "anp", "distance"}
    sim_s = s["sources"]["simulator"]
    assert sim_s["d_exposure_db_mean"] == pytest.approx(sim["d_exposure_db"].mean(), abs=1e-3)
    assert sim_s["insample_d_exposure_db_mean"] == pytest.approx(sim["insample_d_exposure_db"].mean(), abs=1e-3)
    assert sim_s["insample_gap_db_mean"] == pytest.approx(
        (sim["insample_d_exposure_db"] - sim["d_exposure_db"]).mean(), abs=1e-3)
    assert "plan_ms" not in df.columns  # a timing: in the run record, not in the results
    assert "anp_vs_distance" in s["comparisons"] and "simulator_vs_anp" in s["comparisons"]
    # every "beats" claim has its interval: per pair at the stage's lambda and at every time budget, from results.csv
    c = s["comparisons"]["anp_vs_distance"]
    paired = (main[main["source"] == "anp"].set_index("triple")["exposure_db"]
              - main[main["source"] == "distance"].set_index("triple")["exposure_db"])
    assert c["d_exposure_db_mean"] == pytest.approx(paired.mean(), abs=1e-3)
    lo, hi = c["d_exposure_ci95_db"]
    assert paired.min() - 1e-6 <= lo <= hi <= paired.max() + 1e-6
    assert c["verdict"] == ("anp_quieter" if hi < 0 else "distance_quieter" if lo > 0 else "not_significant")
    budget = s["budget_comparisons"]["anp_vs_distance"]
    assert set(budget) == set(s["at_time_budget"]["anp"])
    for level, b in budget.items():
        assert b["d_exposure_db"] == pytest.approx(
            s["at_time_budget"]["anp"][level] - s["at_time_budget"]["distance"][level], abs=1e-9)
        assert b["n_triples"] == 8 and len(b["ci95_db"]) == 2
    assert {p["noise_lambda"] for p in s["pareto"]} == {0.1, 1.0, 10.0}
    assert set(s["presets"]) == {"video_call", "sleeping", "headphones", "empty_home"}


def _cli(project: Path, *args: str) -> int:
    from anavi.cli import main

    old = Path.cwd()
    os.chdir(project)
    try:
        return main(["plan", "--poses", "poses", "--maps", "maps", "--train", "train", "--recordings", "recordings",
                     *args])
    finally:
        os.chdir(old)


@pytest.mark.parametrize("cost", ["simulator", "anp", "distance"])
def test_cli_query(project, tmp_path, capsys, cost):
    pic = tmp_path / f"q-{cost}.png"
    rc = _cli(project, "--scene", SCENE, "--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "5.0,6.5,2",
              "--preset", "video_call", "--cost", cost, "--out", str(pic))
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "shortest" in out and "quiet" in out and "exposure" in out and "peak" in out
    assert pic.is_file() and pic.stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    (["--start", "5.0,3.5", "--goal", "9.5,6.5", "--listener", "5,6.5"], "start (5.00, 3.50) is not navigable"),
    (["--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "50,6.5"], "listener 0 (L0) at (50.00, 6.50) lies outside the map"),
    (["--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "5,6.5", "--lambda", "-1"], "lambda must be finite and >= 0"),
    (["--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "5,6.5,-2"], "weight must be >= 0"),
    (["--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "5,6.5", "--preset", "nap"], "unknown preset 'nap'"),
    (["--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "5,6.5", "--cost", "oracle"], "unknown cost source"),
    (["--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "5,6.5", "--limit", "1"], "no feasible path"),
    (["--start", "0.5,6.5", "--goal", "9.5,6.5", "--listener", "3,3,1"], "no simulator map of scene"),
    (["--start", "0.5", "--goal", "9.5,6.5", "--listener", "5,6.5"], "--start must be x,y"),
])
def test_cli_bad_input_is_one_line_exit_2(project, capsys, args, message):
    rc = _cli(project, "--scene", SCENE, *args, "--out", os.devnull)
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("anavi plan: error:")
    assert message in err, err


def test_cli_unknown_scene(project, capsys):
    rc = _cli(project, "--scene", "nowhere", "--start", "1,1", "--goal", "2,2", "--listener", "1,2")
    err = capsys.readouterr().err
    assert rc == 2 and "has no navigability grid (known: tworoute_0000)" in err


def test_maps_without_a_realisation_are_judged_in_sample(two_routes):
    from anavi.planning.cost import Listener, field_from_rasters
    from anavi.planning.evaluate import Triple, evaluate_triple
    from anavi.planning.graph import build_graph
    from tests.support.planning import ACTIONS

    grid, max_db, lxy, start, goal = two_routes
    graph = build_graph(grid, 0.2, 0.2)
    li = [Listener(lxy, 1.0, None, "L")]
    field = field_from_rasters(graph, li, [max_db.astype(np.float32)], "simulator")
    s, g = graph.endpoints(start, goal)
    rows, _ = evaluate_triple(Triple(0, SCENE, 0, s, g), graph, {"simulator": field}, "simulator", ACTIONS, [1.0],
                              1.0)
    for r in rows:  # without an independent judge the judged and the in-sample numbers are one
        assert r["insample_exposure_db"] == r["exposure_db"]
        assert r["insample_d_exposure_db"] == r["d_exposure_db"]


def test_memoised_encoder_gives_the_same_predictions():
    from anavi.config import ModelSpec
    from anavi.models.checkpoint import build_model
    from anavi.models.memo import memoise_encoder

    torch.manual_seed(0)
    model = build_model(ModelSpec(name="pano", image_height=32, image_width=128), load_weights=False).eval()
    images, dirdis = torch.randn(4, 3, 32, 128), torch.rand(4, 2)
    with torch.no_grad():
        plain = model(dirdis, images)
        memoise_encoder(model)
        memo = model(dirdis, images)
        other = model(dirdis.flip(0), images)  # same images, other listeners: features from the memo
        memoise_encoder(model)  # idempotent
    assert torch.allclose(plain, memo)
    assert len(model.encoder.memo) == 4 and other.shape == plain.shape


def test_query_with_an_infinite_weight_listener(project):
    from anavi.planning import Listener
    from anavi.stages.plan import plan_query

    q = plan_query(SCENE, (0.5, 6.5), (9.5, 6.5), [Listener((5.0, 6.5), float("inf"))], PlanParams(action=None),
                   max_step_m=0.2, listener_height_m=1.5, cost="simulator", noise_lambda=0.0,
                   poses_dir=project / "poses", maps_dir=project / "maps", recordings_dir=None)
    rooms = q["graph"].room_of
    assert 1 in set(rooms(q["shortest"].nodes)) and 1 not in set(rooms(q["quiet"].nodes))
    assert q["noise"]["quiet"].exposure_db[0] < q["noise"]["shortest"].exposure_db[0] - 10
