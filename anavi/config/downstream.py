"""Params blocks of the stages downstream of the dataset: ``recordings`` (real recordings: trimming and the
model comparison), ``maps`` (acoustic maps of test scenes), ``plan`` (noise-aware planning) and ``report``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from anavi.config.base import (
    NonNegFloat,
    NonNegInt,
    PositiveFloat,
    PositiveInt,
    TaskRunnerParams,
    _Block,
    _ordered_range,
)


class RecordingsTrimParams(_Block):
    """How the ``recordings`` stage finds the robot sound in a recording (``anavi.recordings.trim``).

    Frames of ``frame_s`` every ``hop_s``; a frame is active from ``on_db`` above the noise floor (the
    ``noise_percentile`` of the frame levels) until it falls below ``off_db`` above it (hysteresis).
    Active stretches closer than ``merge_gap_s`` are joined.  A spoken marker ("Action", "Cut") is a
    stretch of ``marker_min_s`` .. ``marker_max_s`` with at least ``marker_band_fraction`` of its energy
    in ``marker_band_hz``; the robot sound must last ``min_sound_s`` (the energy method joins gaps up to
    ``energy_merge_gap_s``).
    """

    frame_s: PositiveFloat = 0.02
    hop_s: PositiveFloat = 0.005
    noise_percentile: Annotated[float, Field(ge=0, le=50)] = 10.0
    on_db: PositiveFloat = 12.0
    off_db: PositiveFloat = 6.0
    merge_gap_s: NonNegFloat = 0.1
    marker_band_hz: tuple[PositiveFloat, PositiveFloat] = (300.0, 3400.0)
    marker_min_s: PositiveFloat = 0.08
    marker_max_s: PositiveFloat = 1.2
    marker_band_fraction: Annotated[float, Field(gt=0, le=1)] = 0.55
    min_sound_s: PositiveFloat = 0.5
    energy_merge_gap_s: NonNegFloat = 0.3

    @field_validator("marker_band_hz")
    @classmethod
    def _range(cls, v, info):
        return _ordered_range(v, info.field_name)

    @model_validator(mode="after")
    def _limits(self) -> RecordingsTrimParams:
        if self.off_db > self.on_db:
            raise ValueError("off_db must not exceed on_db (hysteresis)")
        if self.hop_s > self.frame_s:
            raise ValueError("hop_s must not exceed frame_s")
        if self.marker_min_s >= self.marker_max_s:
            raise ValueError("marker_min_s must be smaller than marker_max_s")
        return self


class RecordingsCompareParams(_Block):
    """Which model predicts the listener level of the recordings that have a panorama.

    ``model``: ``none`` (no comparison table), ``heuristic`` (``120 - 20 log10 r``, no checkpoint) or
    ``checkpoint`` (a trained model's ``checkpoint``, e.g. ``data/train/pano/best.pt``).  ``level`` is the
    measured level compared (a column of ``recordings.parquet``).
    """

    model: Literal["none", "heuristic", "checkpoint"] = "heuristic"
    checkpoint: str | None = None
    level: Literal["lafmax_db", "lzfmax_db", "laeq_db", "lzeq_db"] = "lafmax_db"

    @model_validator(mode="after")
    def _checkpoint(self) -> RecordingsCompareParams:
        if self.model == "checkpoint" and not self.checkpoint:
            raise ValueError("model: checkpoint needs a checkpoint path")
        return self


class RecordingsParams(_Block):
    """The ``recordings`` block: real recordings listed in a manifest CSV -> trimmed, calibrated levels.

    ``manifest`` is relative to the repository root; the audio, calibration and panorama files it names
    are relative to the manifest's folder and must lie inside it.  ``channel`` picks the channel of
    multichannel files (``mean`` or an index) unless the manifest row names one.  A recording is
    ``silent`` when its peak is below ``silence_dbfs``; clipped (flagged) when ``clip_min_run``
    consecutive samples reach ``clip_level`` of full scale.  A calibration tone must peak within
    ``tone_tolerance`` (relative) of its nominal frequency with ``tone_purity`` of its power there.
    """

    manifest: str = "data/recordings_demo/manifest.csv"
    channel: Literal["mean"] | NonNegInt = "mean"
    silence_dbfs: Annotated[float, Field(lt=0, allow_inf_nan=False)] = -80.0
    clip_level: Annotated[float, Field(gt=0, le=1)] = 0.999
    clip_min_run: PositiveInt = 3
    tone_tolerance: Annotated[float, Field(gt=0, lt=1)] = 0.05
    tone_purity: Annotated[float, Field(gt=0, le=1)] = 0.9
    trimmed_subtype: Literal["PCM_16", "PCM_24"] = "PCM_24"
    pictures: bool = True
    trim: RecordingsTrimParams = RecordingsTrimParams()
    compare: RecordingsCompareParams = RecordingsCompareParams()
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="threads", retries=1)


class ReportParams(_Block):
    """The ``report`` block: ``data/report/report.md`` and a self-contained ``report.html`` (figures embedded)."""

    title: str = "anavi: robot noise awareness from what the robot sees"


class MapAnchor(_Block):
    """One anchor of the ``maps`` stage given by hand: a listener (``fixed_listener`` map) or a robot
    (``fixed_robot`` map) at ``(x, y)`` m in a test scene (snapped to its navigability cell)."""

    scene_id: str
    kind: Literal["fixed_listener", "fixed_robot"]
    x: float = Field(allow_inf_nan=False)
    y: float = Field(allow_inf_nan=False)


class MapsParams(_Block):
    """The ``maps`` block: acoustic maps of test scenes (simulator ground truth) with a panorama per cell.

    ``scenes`` lists test scene ids (empty: the first ``n_scenes`` test scenes by id).  Coarse cells lie
    on a lattice of ``spacing_m`` over the largest navigable component; the spacing grows until at most
    ``max_cells_per_scene`` cells remain.  Per scene ``listeners_per_scene`` fixed-listener and
    ``robots_per_scene`` fixed-robot anchors are drawn (farthest-point, seeded by ``seed``) unless
    ``anchors`` names some for that scene and kind.  The simulator is the ``rir`` block's (backend,
    materials, ``trim_floor_db``) with ``indirect_ray_count`` rays for ``rlr``, ``calls`` engine calls
    per cell; ``reciprocity_checks`` cells per scene are also simulated in the forward direction.
    Pictures outline cells at or above ``mark_db``.
    """

    scenes: list[str] = []
    n_scenes: NonNegInt = 3
    spacing_m: PositiveFloat = 0.5
    max_cells_per_scene: PositiveInt = 40
    listeners_per_scene: NonNegInt = 3
    robots_per_scene: NonNegInt = 1
    anchors: list[MapAnchor] = []
    seed: NonNegInt = 0
    indirect_ray_count: PositiveInt = 1000
    calls: PositiveInt = 1
    reciprocity_checks: NonNegInt = 3
    mark_db: float = Field(96.0, allow_inf_nan=False)
    chunk_cells: PositiveInt = 20      # panoramas per render task
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="dask")


class PlanActionParams(_Block):
    """One robot action of the planner: a speed and the level of its sound (LAeq at 1 m, dB(A), with
    ``plan.action``'s spectrum; the paper's level at the robot, dB SPL, without)."""

    name: str = Field(min_length=1)
    speed_m_s: PositiveFloat
    source_db: float = Field(ge=0, le=200, allow_inf_nan=False)


class PlanParams(_Block):
    """The ``plan`` block: noise-aware planning evaluated on the listeners of the ``maps`` stage.

    The planning graph merges ``lattice_m`` x ``lattice_m`` blocks of the navigability grid (a whole
    multiple of ``poses.cell_size_m``).  ``actions`` give the speeds and their source levels; a level is
    replaced by the ``recordings`` stage's action profile of ``robot`` when that file has one.  Cost =
    time + ``noise_lambda`` x exposure re ``exposure_ref_db`` (see ``anavi.planning.cost``); ``preset``
    (``video_call``, ``sleeping``, ``headphones``, ``empty_home``) replaces ``noise_lambda`` and adds its
    hard limit.  ``n_triples`` random start/goal/listener triples (start and goal at least
    ``min_start_goal_m`` apart) are planned with every source of ``cost_sources`` (``anp`` uses the
    trained ``model``, ``data/train/<model>/best.pt``) at ``noise_lambda`` and over ``lambda_grid``, and
    judged by the simulator's maps.  ``action`` (``robot/action/speed`` of the ``recordings`` stage's action
    profiles) gives the robot's sound its recorded octave spectrum: every level, cost and Pareto curve is then the
    listener's dB(A) (``anavi.planning.actions.with_spectra``; ``source_db`` of an action without a profile of its
    own is its LAeq at 1 m); None keeps the paper's linear arithmetic ``source_db + max_db - 120``.
    """

    seed: NonNegInt = 0
    lattice_m: PositiveFloat = 0.2
    actions: list[PlanActionParams] = [  # LAeq at 1 m, dB(A): the paper's 62/70/76 dB at the robot, -12 dB to 1 m
        PlanActionParams(name="slow", speed_m_s=0.25, source_db=50.0),
        PlanActionParams(name="normal", speed_m_s=0.5, source_db=58.0),
        PlanActionParams(name="fast", speed_m_s=1.0, source_db=64.0),
    ]
    robot: str = "stretch"
    action: str | None = "stretch/move_forward/fast"  # a recorded action profile: its octave spectrum, dB(A) levels
    exposure_ref_db: float = Field(30.0, allow_inf_nan=False)
    noise_lambda: NonNegFloat = 1.0
    preset: Literal["video_call", "sleeping", "headphones", "empty_home"] | None = None
    lambda_grid: list[NonNegFloat] = [0.0001, 0.0003, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0]
    cost_sources: list[Literal["simulator", "anp", "distance"]] = ["simulator", "anp", "distance"]
    model: str = "pano"
    n_triples: PositiveInt = 60
    min_start_goal_m: NonNegFloat = 3.0
    example_pictures: NonNegInt = 3
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="sequential", workers=1, retries=0)

    @model_validator(mode="after")
    def _lists(self) -> PlanParams:
        names = [a.name for a in self.actions]
        if not names or len(set(names)) != len(names):
            raise ValueError("actions must be a non-empty list with unique names")
        if not self.lambda_grid:
            raise ValueError("lambda_grid must not be empty")
        if not self.cost_sources or len(set(self.cost_sources)) != len(self.cost_sources):
            raise ValueError("cost_sources must be a non-empty list without repeats")
        if "simulator" not in self.cost_sources:
            raise ValueError("cost_sources must include simulator (the judge)")
        return self
