"""The argument parser of ``anavi``: every subcommand with its options, help texts and ``cmd_<command>``
function (:func:`build_parser`).
"""

from __future__ import annotations

import argparse

from anavi.cli.commands import (
    cmd_ablations,
    cmd_actions,
    cmd_evaluate,
    cmd_labels,
    cmd_maps,
    cmd_materials_fit,
    cmd_pipeline,
    cmd_plan,
    cmd_poses,
    cmd_pretrain,
    cmd_recordings,
    cmd_report,
    cmd_rir,
    cmd_run_deployment,
    cmd_scenes,
    cmd_scenes_import,
    cmd_schema,
    cmd_train,
    cmd_views,
    cmd_views_export,
)
from anavi.cli.predict import cmd_predict

SCENES_HELP = "the scenes stage's folder (default: data/scenes)"
POSES_HELP = "the poses stage's folder (default: data/poses)"
LABELS_HELP = "the labels stage's folder (default: data/labels)"
VIEWS_HELP = "the views stage's folder of panoramas (default: data/views)"
MAPS_HELP = "the maps stage's folder (default: data/maps)"
TRAIN_HELP = "folder of the trained models, one subfolder per key (default: data/train)"


DESCRIPTION = """anavi: robot noise awareness from what the robot sees.

One subcommand per pipeline stage (scenes, poses, rir, labels, views, recordings, maps, pretrain,
train, evaluate, plan, report), each writing its folder data/STAGE as a Prefect flow; dvc repro runs them
in order, pipeline runs dvc repro as one Prefect flow, run-deployment starts a Prefect deployment.
Also: predict (a trained model's max dB at a listener), plan --scene (one noise-aware path),
scenes import (real meshes), views export (one stored panorama as files) and schema (the columns
of a data table with their units and meanings).
Errors in the input are one line naming the file, row or field (exit status 2)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="anavi", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--traceback", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("scenes", help="build procedural scenes and imported meshes into data/scenes")
    p.add_argument("--out", default="data/scenes", help="output folder (default: data/scenes)")
    p.set_defaults(func=cmd_scenes)
    ssub = p.add_subparsers(dest="scenes_command")
    imp = ssub.add_parser(
        "import",
        help="check real meshes (OBJ/PLY/GLB/STL), copy them under data/imports and list them in "
        "params.yaml scenes.imports so that dvc repro builds them",
    )
    imp.add_argument("paths", nargs="+", metavar="PATH", help="mesh files (OBJ, PLY, GLB/GLTF, STL)")
    imp.add_argument("--split", default="test", choices=["train", "val", "test"],
                     help="split the scenes join (default: test)")
    imp.add_argument("--units", choices=["m", "cm", "mm", "in", "ft"], default=None,
                     help="the file's length unit (default: metres, or --unit-scale)")
    imp.add_argument("--unit-scale", type=float, default=None, help="factor to metres (instead of --units)")
    imp.add_argument("--up-axis", default="z", choices=["x", "y", "z", "-x", "-y", "-z"], help="the file's up axis")
    imp.add_argument("--mapping", default=None, help="YAML mapping of the file's names (or a semantic PLY's labels) "
                     "to mpcat40 categories and materials (a database name or inline coefficients)")
    imp.add_argument("--default-category", default="auto",
                     help="category of unmapped names; 'auto' classifies floor/ceiling/wall by normals")
    imp.add_argument("--scene-id", default=None, help="scene id of a single PATH (default: from the file name)")
    imp.add_argument("--copy-to", default="data/imports", help="folder the meshes are copied into")
    imp.add_argument("--dry-run", action="store_true", help="check and report only; change nothing")
    imp.set_defaults(func=cmd_scenes_import)

    p = sub.add_parser("materials", help="materials of imported scenes: `anavi materials fit` fits a room to a "
                       "measurement")
    msub = p.add_subparsers(dest="materials_command", required=True)
    fit = msub.add_parser(
        "fit", help="scale an imported scene's absorption per octave so that the simulated T30/T20 matches a "
        "measurement; writes a mapping file with the fitted coefficients inline and a measured-vs-simulated table")
    fit.add_argument("scene", metavar="SCENE_ID", help="a scene of params scenes.imports")
    fit.add_argument("--source", required=True, metavar="X,Y,Z",
                     help="the measurement's source position, m (a negative first number: --source=-1,2,1)")
    fit.add_argument("--receiver", required=True, metavar="X,Y,Z", help="the measurement's microphone position, m")
    fit.add_argument("--measured", required=True, metavar="FILE",
                     help="octave T30/T20 values (YAML `t30: {125: 1.9, ...}` or CSV band_hz,t30_s) or a measured "
                     "RIR (WAV)")
    fit.add_argument("--metric", default=None, choices=["t30", "t20"], help="of a WAV (default t30)")
    fit.add_argument("--out", required=True, metavar="YAML", help="the mapping file to write")
    fit.add_argument("--table", default=None, metavar="CSV", help="the table (default: OUT with .fit.csv)")
    fit.add_argument("--frame", default="scene", choices=["scene", "file"],
                     help="positions in the imported scene's frame (m, floor at z = 0) or the mesh file's")
    fit.add_argument("--calls", type=int, default=4, help="engine calls per check (default 4)")
    fit.add_argument("--rays", type=int, default=None, help="engine rays (default: params rir)")
    fit.add_argument("--max-iter", type=int, default=4, help="engine checks after the Eyring start (default 4)")
    fit.add_argument("--tolerance", type=float, default=0.03, help="relative T30 deviation to stop at (default 0.03)")
    fit.set_defaults(func=cmd_materials_fit)

    p = sub.add_parser("poses", help="navigability grids and robot/listener samples into data/poses")
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--out", default="data/poses", help="output folder (default: data/poses)")
    p.set_defaults(func=cmd_poses)

    p = sub.add_parser("rir", help="room impulse responses of every robot/listener pair into data/rir")
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--out", default="data/rir", help="output folder (default: data/rir)")
    p.set_defaults(func=cmd_rir)

    p = sub.add_parser("labels", help="max-dB labels and acoustic parameters of every IR into data/labels")
    p.add_argument("--rir", default="data/rir", help="the rir stage's folder of IRs (default: data/rir)")
    p.add_argument("--poses", default="data/poses", help="the poses stage's folder: path types and geodesic distances "
                   "(default: data/poses)")
    p.add_argument("--out", default="data/labels", help="output folder (default: data/labels)")
    p.set_defaults(func=cmd_labels)

    p = sub.add_parser("views", help="RGB/depth/id panoramas at every robot position into data/views "
                       "(or views export: one of them as files)")
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--out", default="data/views", help="output folder (default: data/views)")
    p.set_defaults(func=cmd_views)
    vsub = p.add_subparsers(dest="views_command")
    exp = vsub.add_parser("export", help="write one stored panorama as files: RGB PNG, depth .npy (m, inf: no hit), "
                          "material and category ids as .npy and colour PNG, legend.csv, view.json")
    exp.add_argument("scene_id", metavar="SCENE_ID", help="scene of the robot position (e.g. home_0000)")
    exp.add_argument("pose_id", metavar="POSE_ID", help="robot position, a pose_id of the views table "
                     "(e.g. home_0000-p00000)")
    exp.add_argument("--out", required=True, metavar="DIR", help="folder the files go into (other files there are kept)")
    exp.add_argument("--views", default="data/views", help=VIEWS_HELP)
    exp.set_defaults(func=cmd_views_export)

    p = sub.add_parser("recordings", help="trim, calibrate and level the real recordings of a manifest into "
                       "data/recordings (levels, action profiles, comparison with a model)")
    p.add_argument("--manifest", default=None, help="manifest CSV (default: params recordings.manifest)")
    p.add_argument("--out", default="data/recordings", help="output folder (default: data/recordings)")
    p.set_defaults(func=cmd_recordings)

    p = sub.add_parser("maps", help="acoustic maps of test scenes (simulator) with a panorama per cell into data/maps")
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--out", default="data/maps", help="output folder (default: data/maps)")
    p.set_defaults(func=cmd_maps)

    p = sub.add_parser("pretrain", help="pretrain the image encoder on the train split's renders (per-pixel depth "
                       "and category) into data/pretrain, for models with weights: sim")
    p.add_argument("--views", default="data/views", help=VIEWS_HELP)
    p.add_argument("--out", default="data/pretrain", help="output folder (default: data/pretrain)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_pretrain)

    p = sub.add_parser("train", help="train one model of params train.models into data/train/MODEL")
    p.add_argument("model", metavar="MODEL", help="key in params.yaml train.models")
    p.add_argument("--labels", default="data/labels", help=LABELS_HELP)
    p.add_argument("--views", default="data/views", help=VIEWS_HELP)
    p.add_argument("--out", default=None, help="output folder (default: data/train/MODEL)")
    p.add_argument("--device", default=None, choices=["cpu", "cuda"], help="default: CUDA when available")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("predict", help="predicted max dB at a listener from a robot panorama (or a --grid heatmap, "
                       "or a --sample-id of the dataset next to its label)")
    p.add_argument("model", metavar="MODEL", nargs="?", default=None,
                   help="key in params train.models (checkpoint data/train/MODEL/best.pt)")
    p.add_argument("--checkpoint", default=None, help="checkpoint file (default: data/train/MODEL/best.pt)")
    p.add_argument("--panorama", default=None, metavar="IMAGE",
                   help="RGB panorama: four 90-degree views side by side, width 4 x height (any resolution)")
    p.add_argument("--depth", default=None, metavar="FILE",
                   help="depth panorama for depth models: .npy (m, inf: no hit) or 16-bit PNG (mm, 0: no hit)")
    p.add_argument("--direction", type=float, default=None, metavar="DEG",
                   help="listener direction, degrees counter-clockwise from the scene's +x axis "
                   "(taken modulo 360: -90 is 270)")
    p.add_argument("--distance", type=float, default=None, metavar="M",
                   help="robot -> listener floor distance, m (>= 0)")
    p.add_argument("--sample-id", default=None, metavar="ID",
                   help="predict a sample of the dataset (its panorama, direction and distance) and print its label")
    p.add_argument("--labels", default="data/labels", help=LABELS_HELP + "; read by --sample-id")
    p.add_argument("--views", default="data/views", help=VIEWS_HELP + "; read by --sample-id")
    p.add_argument("--grid", default=None, metavar="PNG",
                   help="save the prediction over all directions x distances as a heatmap under the panorama")
    p.add_argument("--grid-directions", type=int, default=128, metavar="N",
                   help="heatmap columns, spread evenly over the panorama's width (default: 128)")
    p.add_argument("--grid-distances", type=int, default=41, metavar="N",
                   help="heatmap rows, evenly from the minimum to the maximum distance (default: 41)")
    p.add_argument("--grid-min-distance", type=float, default=None, metavar="M",
                   help="nearest distance of the heatmap, m (default: the model's training range, else 0)")
    p.add_argument("--grid-max-distance", type=float, default=None, metavar="M",
                   help="farthest distance of the heatmap, m (default: the model's training range, else 10)")
    p.add_argument("--action", action="append", default=[], metavar="NAME",
                   help="also print the listener's LAeq/LAFmax in dB(A) of this recorded action (robot/action/speed, "
                   "see `anavi actions`); repeatable; needs a model with a gain head")
    p.add_argument("--recordings", default="data/recordings",
                   help="the recordings stage's folder (action profiles; default: data/recordings)")
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser("actions", help="the recorded robot actions (data/recordings action profiles) with their "
                       "levels and octave spectra at 1 m")
    p.add_argument("--recordings", default="data/recordings",
                   help="the recordings stage's folder (default: data/recordings)")
    p.set_defaults(func=cmd_actions)

    p = sub.add_parser("plan", help="noise-aware paths: the plan stage into data/plan, or one query with --scene")
    p.add_argument("--scene", default=None, help="plan one query in this scene (else: run the plan stage)")
    p.add_argument("--start", default=None, metavar="X,Y", help="start point, m")
    p.add_argument("--goal", default=None, metavar="X,Y", help="goal point, m")
    p.add_argument("--listener", action="append", default=[], metavar="X,Y[,WEIGHT]",
                   help="a listener and its weight (default 1; inf: their exposure first); repeatable")
    p.add_argument("--lambda", dest="noise_lambda", default=None, help="noise weight lambda >= 0 (s per s at 30 dB)")
    p.add_argument("--preset", default=None, help="video_call, sleeping, headphones or empty_home (lambda + limit)")
    p.add_argument("--limit", default=None, metavar="DB", help="hard limit at every listener, dB (overrides the preset's)")
    p.add_argument("--cost", default="simulator", help="cost source: simulator (maps stage), anp (trained model) or distance")
    p.add_argument("--out", default=None,
                   help="query: the picture (default plan-SCENE.png); stage: the output folder (default data/plan)")
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--maps", default="data/maps", help=MAPS_HELP)
    p.add_argument("--train", default="data/train", help=TRAIN_HELP)
    p.add_argument("--recordings", default="data/recordings",
                   help="the recordings stage's folder (action profiles; default: data/recordings)")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("evaluate", help="metrics, tables, figures and acoustic maps of every trained model on the "
                       "held-out split into data/evaluate")
    p.add_argument("--labels", default="data/labels", help=LABELS_HELP)
    p.add_argument("--views", default="data/views", help=VIEWS_HELP)
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--train", default="data/train", help=TRAIN_HELP)
    p.add_argument("--maps", default="data/maps", help="simulator maps of the maps stage (skipped when absent)")
    p.add_argument("--scenes", default="data/scenes", help="scene meshes (walls of the map pictures)")
    p.add_argument("--rir", default="data/rir", help="IRs of the rir stage (the listener's dB(A); skipped when absent)")
    p.add_argument("--recordings", default="data/recordings",
                   help="action profiles and source takes of the recordings stage (skipped when absent)")
    p.add_argument("--out", default="data/evaluate", help="output folder (default: data/evaluate)")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("ablations", help="train the models of params/ablations.yaml and evaluate them against the "
                       "claims' reference into data/ablations (make ablations; the report shows them)")
    p.add_argument("--overlay", default="params/ablations.yaml", help="the ablations overlay of the params file "
                   "(default: params/ablations.yaml)")
    p.add_argument("--labels", default="data/labels", help=LABELS_HELP)
    p.add_argument("--views", default="data/views", help=VIEWS_HELP)
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--train", default="data/train", help="the default pipeline's trained models (the reference)")
    p.add_argument("--out", default="data/ablations", help="output folder (default: data/ablations)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_ablations)

    p = sub.add_parser("report", help="data/report/report.md and a self-contained report.html from the outputs")
    p.add_argument("--evaluate", default="data/evaluate", help="the evaluate stage's folder (default: data/evaluate)")
    p.add_argument("--train", default="data/train", help=TRAIN_HELP)
    p.add_argument("--recordings", default="data/recordings",
                   help="the recordings stage's folder (default: data/recordings)")
    p.add_argument("--plan", default="data/plan", help="the plan stage's folder (default: data/plan)")
    p.add_argument("--labels", default="data/labels", help="the labels stage's folder: label fidelity, calibration "
                   "and measured noise (default: data/labels)")
    p.add_argument("--pretrain", default="data/pretrain", help="the pretrain stage's folder (default: data/pretrain)")
    p.add_argument("--ablations", default="data/ablations/evaluate", help="the ablations' evaluation "
                   "(make ablations; shown when present; default: data/ablations/evaluate)")
    p.add_argument("--out", default="data/report", help="output folder (default: data/report)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("pipeline", help="the DVC pipeline as one Prefect flow: dvc repro of each stage in turn, "
                       "the stages' runs inside it (watch it in the UI of prefect server start)")
    p.add_argument("stages", nargs="*", metavar="STAGE", help="stages to run (default: all of dvc.yaml)")
    p.add_argument("--force", action="store_true", help="rerun the stages even when DVC finds them up to date")
    p.set_defaults(func=cmd_pipeline)

    p = sub.add_parser("run-deployment", help="start a run of a Prefect deployment (made by prefect deploy --all) "
                       "and wait for it; fails at once when its work pool does not exist")
    p.add_argument("name", metavar="FLOW/DEPLOYMENT", help="e.g. pipeline/anavi or rir/anavi")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a flow parameter (VALUE as JSON, else a string); repeatable")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="stop waiting after S seconds")
    p.set_defaults(func=cmd_run_deployment)

    p = sub.add_parser("schema", help="the columns of an anavi table with their type, unit and meaning (no TABLE: "
                       "list the tables)")
    p.add_argument("table", nargs="?", default=None, metavar="TABLE", help="a table name, e.g. labels (anavi schema "
                   "lists them)")
    p.set_defaults(func=cmd_schema)
    return parser
