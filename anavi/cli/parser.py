"""The argument parser of ``anavi``: every subcommand with its options, help texts and ``cmd_<command>``
function (:func:`build_parser`).
"""

from __future__ import annotations

import argparse

from anavi.cli import commands
from anavi.cli.commands import (
    cmd_ablations,
    cmd_actions,
    cmd_evaluate,
    cmd_labels,
    cmd_maps,
    cmd_materials_fit,
    cmd_pipeline,
    cmd_plan,
    cmd_pretrain,
    cmd_recordings,
    cmd_report,
    cmd_rir,
    cmd_run_deployment,
    cmd_scenes,
    cmd_scenes_import,
    cmd_schema,
    cmd_stage,
    cmd_train,
    cmd_views,
    cmd_views_export,
)
from anavi.cli.predict import cmd_predict
from anavi.stages import registry
from anavi.stages.registry import DATA, STAGES, folder

LABELS_HELP = registry.LABELS.format(path=folder("labels"))
VIEWS_HELP = registry.VIEWS.format(path=folder("views"))


DESCRIPTION = f"""anavi: robot noise awareness from what the robot sees.

One subcommand per pipeline stage (scenes, poses, rir, labels, views, recordings, maps, pretrain,
train, evaluate, plan, report), each writing its folder {DATA}/STAGE as a Prefect flow; dvc repro runs them
in order, pipeline runs dvc repro as one Prefect flow, run-deployment starts a Prefect deployment.
Also: predict (a trained model's max dB at a listener), plan --scene (one noise-aware path),
scenes import (real meshes), views export (one stored panorama as files) and schema (the columns
of a data table with their units and meanings).
Errors in the input are one line naming the file, row or field (exit status 2)."""


def stage_parser(sub, name: str, out: bool = True) -> argparse.ArgumentParser:
    """The subcommand of stage ``name`` (:data:`anavi.stages.registry.STAGES`): its help, an option per folder it
    reads and, with ``out``, ``--out`` (the folder it writes), with their default paths."""
    st = STAGES[name]
    p = sub.add_parser(name, help=st.help_text)
    add_inputs(p, name)
    if out:
        p.add_argument("--out", default=st.out, help=f"output folder (default: {st.out})")
    return p


def add_inputs(p: argparse.ArgumentParser, name: str) -> None:
    """An option per folder stage ``name`` reads (``--scenes``, default: the scenes stage's folder)."""
    for inp in STAGES[name].inputs:
        if inp.cli:
            p.add_argument(f"--{inp.option}", default=inp.path, help=inp.help_text)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="anavi", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--traceback", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = stage_parser(sub, "scenes")
    p.set_defaults(func=cmd_scenes)
    ssub = p.add_subparsers(dest="scenes_command")
    imp = ssub.add_parser(
        "import",
        help=f"check real meshes (OBJ/PLY/GLB/STL), copy them under {DATA}/imports and list them in "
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
    imp.add_argument("--copy-to", default=f"{DATA}/imports", help="folder the meshes are copied into")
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

    for st in STAGES.values():  # the stages whose command only runs their flow (no cmd_<stage> of their own)
        if not hasattr(commands, f"cmd_{st.name}"):
            stage_parser(sub, st.name).set_defaults(func=cmd_stage)

    p = stage_parser(sub, "rir")
    p.set_defaults(func=cmd_rir)

    p = stage_parser(sub, "labels")
    p.set_defaults(func=cmd_labels)

    p = stage_parser(sub, "views")
    p.set_defaults(func=cmd_views)
    vsub = p.add_subparsers(dest="views_command")
    exp = vsub.add_parser("export", help="write one stored panorama as files: RGB PNG, depth .npy (m, inf: no hit), "
                          "material and category ids as .npy and colour PNG, legend.csv, view.json")
    exp.add_argument("scene_id", metavar="SCENE_ID", help="scene of the robot position (e.g. home_0000)")
    exp.add_argument("pose_id", metavar="POSE_ID", help="robot position, a pose_id of the views table "
                     "(e.g. home_0000-p00000)")
    exp.add_argument("--out", required=True, metavar="DIR", help="folder the files go into (other files there are kept)")
    exp.add_argument("--views", default=folder("views"), help=VIEWS_HELP)
    exp.set_defaults(func=cmd_views_export)

    p = stage_parser(sub, "recordings", out=False)
    p.add_argument("--manifest", default=None, help="manifest CSV (default: params recordings.manifest)")
    p.add_argument("--out", default=STAGES["recordings"].out, help=f"output folder (default: {STAGES['recordings'].out})")
    p.set_defaults(func=cmd_recordings)

    p = stage_parser(sub, "maps")
    p.set_defaults(func=cmd_maps)

    p = stage_parser(sub, "pretrain")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_pretrain)

    p = sub.add_parser("train", help=STAGES["train"].help_text)
    p.add_argument("model", metavar="MODEL", help="key in params.yaml train.models")
    add_inputs(p, "train")
    p.add_argument("--out", default=None, help=f"output folder (default: {STAGES['train'].out}/MODEL)")
    p.add_argument("--device", default=None, choices=["cpu", "cuda"], help="default: CUDA when available")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("predict", help="predicted max dB at a listener from a robot panorama (or a --grid heatmap, "
                       "or a --sample-id of the dataset next to its label)")
    p.add_argument("model", metavar="MODEL", nargs="?", default=None,
                   help=f"key in params train.models (checkpoint {STAGES['train'].out}/MODEL/best.pt)")
    p.add_argument("--checkpoint", default=None, help=f"checkpoint file (default: {STAGES['train'].out}/MODEL/best.pt)")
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
    p.add_argument("--labels", default=folder("labels"), help=LABELS_HELP + "; read by --sample-id")
    p.add_argument("--views", default=folder("views"), help=VIEWS_HELP + "; read by --sample-id")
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
    p.add_argument("--recordings", default=folder("recordings"),
                   help=registry.RECORDINGS_PROFILES.format(path=folder("recordings")))
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser("actions", help=f"the recorded robot actions ({folder('recordings')} action profiles) with their "
                       "levels and octave spectra at 1 m")
    p.add_argument("--recordings", default=folder("recordings"),
                   help=registry.RECORDINGS.format(path=folder("recordings")))
    p.set_defaults(func=cmd_actions)

    p = sub.add_parser("plan", help=STAGES["plan"].help_text)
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
                   help=f"query: the picture (default plan-SCENE.png); stage: the output folder (default {STAGES['plan'].out})")
    add_inputs(p, "plan")
    p.set_defaults(func=cmd_plan)

    p = stage_parser(sub, "evaluate")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("ablations", help=STAGES["ablations"].help_text)
    p.add_argument("--overlay", default="params/ablations.yaml", help="the ablations overlay of the params file "
                   "(default: params/ablations.yaml)")
    add_inputs(p, "ablations")
    p.add_argument("--out", default=STAGES["ablations"].out, help=f"output folder (default: {STAGES['ablations'].out})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_ablations)

    p = stage_parser(sub, "report")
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
