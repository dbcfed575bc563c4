"""The one table of the pipeline's stages (:data:`STAGES`): for each, its name (the DVC stage, the ``anavi``
subcommand, the params block and the ``data/`` folder share it), the folders it reads (with their default paths,
CLI options and flow parameters), the folder it writes, its Prefect flow and, for the stages whose flow is the
shared fan-out (:func:`flows.runner.run_stage`), its plan / unit / finish functions.

Derived from it: the default paths and folder options of the ``anavi`` subcommands (:mod:`anavi.cli.parser`),
the defaults of the flows' folder parameters (``flows/<stage>.py``), the shared body of the uniform flows, and
the check of ``dvc.yaml``'s data deps and outs (``tests/test_dvc_deps.py``).

Adding a stage touches four places: an entry here (with ``flow="flows.uniform:<stage>"``), its params block
(:mod:`anavi.config`), its module ``anavi/stages/<stage>.py`` with the plain ``plan(cfg, **dirs)``,
``unit(unit, cfg, out_dir, **dirs)`` and ``finish(rows, cfg, out_dir)`` functions (:func:`flows.runner.uniform_flow`)
and its ``dvc.yaml`` stage (cmd ``anavi <stage>``, deps, params, outs).  Its Prefect flow (``flows/uniform.py``),
its ``anavi <stage>`` subcommand with an option per input folder (:func:`anavi.cli.commands.cmd_stage`) and the
check of its DVC deps follow from the entry.  A stage that needs more (a second fan-out, results written as they
arrive, a summary line of its own) writes ``flows/<stage>.py`` on :func:`flows.runner.run_stage` and a
``cmd_<stage>``.

Pure data: importing this module imports no stage's code (functions are named by dotted path).
"""

from __future__ import annotations

from dataclasses import dataclass

#: The folder every stage's output folder lives in.
DATA = "data"


def folder(stage: str) -> str:
    """The default folder of stage ``stage`` (``data/<stage>``)."""
    return f"{DATA}/{stage}"


@dataclass(frozen=True)
class Input:
    """A folder a stage reads: the output of stage ``stage`` (or a part of it: ``path``).

    Attributes
    ----------
    stage
        The stage that writes the folder.
    help
        The CLI option's help text, ``{path}`` standing for the default path.
    path
        The default path (default: the folder of ``stage``).
    option
        The CLI option's name without dashes (default: ``stage``); the flow parameter is ``<option>_dir``.
    dvc
        Whether ``dvc.yaml`` lists the folder as a dep of the stage (False: read when present, or a part of a
        folder that ``dvc.yaml`` names per entry, such as ``data/train/${plan.model}``).
    cli
        Whether the subcommand has an option for it (False: only the flow's parameter, with the default path).
    flow
        Whether the flow has a parameter ``<option>_dir`` for it (False: the glue finds it by the params).
    """

    stage: str
    help: str = ""
    path: str = ""
    option: str = ""
    dvc: bool = True
    cli: bool = True
    flow: bool = True

    def __post_init__(self) -> None:
        if not self.path:
            object.__setattr__(self, "path", folder(self.stage))
        if not self.option:
            object.__setattr__(self, "option", self.stage)

    @property
    def param(self) -> str:
        """The name of the flow's parameter of this folder (``scenes_dir``)."""
        return f"{self.option}_dir"

    @property
    def help_text(self) -> str:
        return self.help.format(path=self.path)


@dataclass(frozen=True)
class Stage:
    """One pipeline stage.

    Attributes
    ----------
    name
        The stage's name: DVC stage, ``anavi`` subcommand, params block, ``data/`` folder, Prefect flow.
    help
        The subcommand's help text, ``{out}`` standing for the output folder.
    inputs
        The folders it reads, in the order of the subcommand's options.
    out
        The folder it writes (default ``data/<name>``).
    flow
        Its Prefect flow, ``module:object``.
    plan, unit, finish
        For a flow of the shared fan-out (:func:`flows.runner.run_stage`): the dotted names of the glue's
        functions that list the units, do one unit (the flow module's task wraps it) and write the tables.
    unit_label
        What one unit is, in the progress bar (``scene``).
    task_runner
        The params field of the stage's task runner (``<block>.task_runner``); None: the stage does not fan out
        or uses a runner of its own.
    dvc
        Whether ``dvc.yaml`` has the stage (False: run by its own command, ``make ablations``).
    """

    name: str
    help: str
    inputs: tuple[Input, ...] = ()
    out: str = ""
    flow: str = ""
    plan: str | None = None
    unit: str | None = None
    finish: str | None = None
    unit_label: str | None = None
    task_runner: str | None = None
    dvc: bool = True

    def __post_init__(self) -> None:
        if not self.out:
            object.__setattr__(self, "out", folder(self.name))
        if not self.flow:
            object.__setattr__(self, "flow", f"flows.{self.name}:{self.name}")

    @property
    def help_text(self) -> str:
        return self.help.format(out=self.out)

    def input(self, option: str) -> Input:
        """The input whose CLI option is ``--<option>``."""
        for inp in self.inputs:
            if inp.option == option:
                return inp
        raise KeyError(f"stage {self.name!r} has no input {option!r}")

    def path(self, option: str) -> str:
        """The default path of input ``option``."""
        return self.input(option).path


SCENES = "the scenes stage's folder (default: {path})"
POSES = "the poses stage's folder (default: {path})"
LABELS = "the labels stage's folder (default: {path})"
VIEWS = "the views stage's folder of panoramas (default: {path})"
MAPS = "the maps stage's folder (default: {path})"
TRAIN = "folder of the trained models, one subfolder per key (default: {path})"
RECORDINGS_PROFILES = "the recordings stage's folder (action profiles; default: {path})"
RECORDINGS = "the recordings stage's folder (default: {path})"

_STAGES: tuple[Stage, ...] = (
    Stage("scenes", "build procedural scenes and imported meshes into {out}",
          plan="anavi.stages.scenes.plan_scenes", unit="anavi.stages.scenes.build_scene",
          finish="anavi.stages.scenes.finish_scenes", unit_label="scene", task_runner="scenes.task_runner"),
    Stage("poses", "navigability grids and robot/listener samples into {out}",
          inputs=(Input("scenes", SCENES),), flow="flows.uniform:poses",
          plan="anavi.stages.poses.plan_poses", unit="anavi.stages.poses.build_poses",
          finish="anavi.stages.poses.finish_poses", unit_label="scene", task_runner="poses.task_runner"),
    Stage("rir", "room impulse responses of every robot/listener pair into {out}",
          inputs=(Input("poses", POSES), Input("scenes", SCENES)),
          plan="anavi.stages.rir.plan_rir", unit="anavi.stages.rir.simulate_chunk",
          finish="anavi.stages.rir.finish_rir", unit_label="IR", task_runner="rir.task_runner"),
    Stage("labels", "max-dB labels and acoustic parameters of every IR into {out}",
          inputs=(Input("rir", "the rir stage's folder of IRs (default: {path})"),
                  Input("poses", "the poses stage's folder: path types and geodesic distances (default: {path})")),
          plan="anavi.stages.labels.plan_labels", unit="anavi.stages.labels.label_partition",
          finish="anavi.stages.labels.finish_labels", unit_label="scene"),
    Stage("views", "RGB/depth/id panoramas at every robot position into {out} (or views export: one of them as files)",
          inputs=(Input("scenes", SCENES), Input("poses", POSES)),
          plan="anavi.stages.views.plan_views", unit="anavi.stages.views.render_chunk",
          finish="anavi.stages.views.finish_views", unit_label="panorama", task_runner="views.task_runner"),
    Stage("recordings", "trim, calibrate and level the real recordings of a manifest into {out} (levels, action "
          "profiles, comparison with a model)",
          plan="anavi.stages.recordings.plan_recordings", unit="anavi.stages.recordings.process_recording",
          finish="anavi.stages.recordings.finish_recordings", unit_label="recording",
          task_runner="recordings.task_runner"),
    Stage("maps", "acoustic maps of test scenes (simulator) with a panorama per cell into {out}",
          inputs=(Input("scenes", SCENES), Input("poses", POSES)),
          plan="anavi.stages.maps.plan_maps", unit="anavi.stages.maps.run_maps_unit",
          finish="anavi.stages.maps.finish_maps", unit_label="job", task_runner="maps.task_runner"),
    Stage("pretrain", "pretrain the image encoder on the train split's renders (per-pixel depth and category) into "
          "{out}, for models with weights: sim",
          inputs=(Input("views", VIEWS),)),
    Stage("train", "train one model of params train.models into {out}/MODEL",
          inputs=(Input("labels", LABELS), Input("views", VIEWS), Input("pretrain", cli=False, flow=False))),
    Stage("plan", "noise-aware paths: the plan stage into {out}, or one query with --scene",
          inputs=(Input("poses", POSES), Input("maps", MAPS), Input("train", TRAIN, dvc=False),
                  Input("recordings", RECORDINGS_PROFILES), Input("scenes", cli=False)),
          plan="anavi.stages.plan.path_planning_units", unit="anavi.stages.plan.plan_scene",
          finish="anavi.stages.plan.finish_plan", unit_label="scene", task_runner="plan.task_runner"),
    Stage("evaluate", "metrics, tables, figures and acoustic maps of every trained model on the held-out split into "
          "{out}",
          inputs=(Input("labels", LABELS), Input("views", VIEWS), Input("poses", POSES), Input("train", TRAIN),
                  Input("maps", "simulator maps of the maps stage (skipped when absent)"),
                  Input("scenes", "scene meshes (walls of the map pictures)"),
                  Input("rir", "IRs of the rir stage (the listener's dB(A); skipped when absent)"),
                  Input("recordings", "action profiles and source takes of the recordings stage (skipped when "
                        "absent)")),
          plan="anavi.stages.evaluate.plan_evaluate", unit="anavi.stages.evaluate.predict_run",
          finish="anavi.stages.evaluate.finish_evaluate", unit_label="model", task_runner="evaluate.task_runner"),
    Stage("ablations", "train the models of params/ablations.yaml and evaluate them against the claims' reference "
          "into {out} (make ablations; the report shows them)",
          inputs=(Input("labels", LABELS), Input("views", VIEWS), Input("poses", POSES),
                  Input("train", "the default pipeline's trained models (the reference)")), dvc=False),
    Stage("report", "{out}/report.md and a self-contained report.html from the outputs",
          inputs=(Input("evaluate", "the evaluate stage's folder (default: {path})"), Input("train", TRAIN),
                  Input("recordings", RECORDINGS), Input("plan", "the plan stage's folder (default: {path})"),
                  Input("labels", "the labels stage's folder: label fidelity, calibration and measured noise "
                        "(default: {path})"),
                  Input("pretrain", "the pretrain stage's folder (default: {path})"),
                  Input("ablations", "the ablations' evaluation (make ablations; shown when present; default: "
                        "{path})", path=f"{folder('ablations')}/evaluate", dvc=False))),
)

#: name -> stage, in pipeline order.
STAGES: dict[str, Stage] = {s.name: s for s in _STAGES}


def stage(name: str) -> Stage:
    """The registry entry of stage ``name``."""
    return STAGES[name]
