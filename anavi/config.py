"""Typed model of ``params.yaml``: the only reader of params files.

Each pipeline stage has one block of the same name (``scenes``, ``poses``, ...).  Every block is a
pydantic model with ``extra="forbid"``, so an unknown key or a wrong type is an error that names the
key, e.g. ``params.yaml: poses.robot_radius_m: Input should be greater than 0``.

Units are in the field names: ``_m`` metres, ``_m2`` square metres, ``_deg`` degrees, ``_s`` seconds.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

SPLITS: tuple[str, ...] = ("train", "val", "test")

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
PositiveInt = Annotated[int, Field(gt=0)]
NonNegInt = Annotated[int, Field(ge=0)]


class ConfigError(ValueError):
    """A params file that cannot be used; the message names the file and the key."""


class _Block(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def _ordered_range(v: tuple[float, float], name: str) -> tuple[float, float]:
    if v[0] > v[1]:
        raise ValueError(f"{name} must be [low, high] with low <= high, got {list(v)}")
    return v


class TaskRunnerParams(_Block):
    """How a Prefect flow fans out its tasks.

    ``kind``: ``sequential`` (one task at a time, in process), ``threads`` (a thread pool of
    ``workers``), ``dask`` (a local Dask cluster of ``workers`` single-threaded processes, or the
    cluster at ``address`` when given).
    """

    kind: Literal["sequential", "threads", "dask"] = "threads"
    workers: PositiveInt = 2
    address: str | None = None
    retries: NonNegInt = 2
    retry_delay_s: NonNegFloat = 1.0


class SplitCounts(_Block):
    """A number per split (``train``/``val``/``test``)."""

    train: NonNegInt
    val: NonNegInt
    test: NonNegInt

    def of(self, split: str) -> int:
        return int(getattr(self, split))


class ImportSpec(_Block):
    """One real mesh to import as a scene (OBJ, PLY, GLB/GLTF or STL through trimesh).

    ``path`` is relative to the repository root.  ``unit_scale`` multiplies coordinates to get
    metres (``0.001`` for millimetres) unless ``units`` names the unit.  ``up_axis`` is the file's up
    axis (``z``, ``y``, ``-y``, ...).  ``mapping`` is a YAML file mapping the file's material, group or
    node names to Matterport3D categories; unmapped names fall back to ``default_category``
    (``auto`` classifies a face by its normal and height: floor, ceiling or wall).
    """

    path: str
    scene_id: str | None = None
    split: Literal["train", "val", "test"] = "test"
    units: Literal["m", "cm", "mm", "in", "ft"] | None = None
    unit_scale: PositiveFloat | None = None
    up_axis: Literal["x", "y", "z", "-x", "-y", "-z"] = "z"
    mapping: str | None = None
    default_category: str = "auto"

    @model_validator(mode="after")
    def _one_scale(self) -> ImportSpec:
        if self.units is not None and self.unit_scale is not None:
            raise ValueError("give either units or unit_scale, not both")
        return self


class ScenesParams(_Block):
    """The ``scenes`` block: procedural homes and offices, plus imported meshes."""

    seed: NonNegInt = 0
    n_scenes: NonNegInt = 12
    split_ratios: SplitCounts = SplitCounts(train=59, val=11, test=15)
    office_fraction: Annotated[float, Field(ge=0, le=1)] = 0.25
    n_spaces: tuple[PositiveInt, PositiveInt] = (2, 12)
    home_area_m2: tuple[PositiveFloat, PositiveFloat] = (30.0, 200.0)
    office_area_m2: tuple[PositiveFloat, PositiveFloat] = (150.0, 600.0)
    ceiling_height_m: tuple[PositiveFloat, PositiveFloat] = (2.4, 3.5)
    wall_thickness_m: tuple[PositiveFloat, PositiveFloat] = (0.1, 0.25)
    door_width_m: tuple[PositiveFloat, PositiveFloat] = (0.8, 1.0)
    door_height_m: PositiveFloat = 2.1
    closed_door_fraction: Annotated[float, Field(ge=0, le=1)] = 0.2
    window_probability: Annotated[float, Field(ge=0, le=1)] = 0.7
    furniture: bool = True
    imports: list[ImportSpec] = []
    task_runner: TaskRunnerParams = TaskRunnerParams()

    @field_validator(
        "home_area_m2", "office_area_m2", "ceiling_height_m", "wall_thickness_m", "door_width_m", "n_spaces"
    )
    @classmethod
    def _range(cls, v, info):
        return _ordered_range(v, info.field_name)

    @model_validator(mode="after")
    def _limits(self) -> ScenesParams:
        if self.n_spaces[0] < 2 or self.n_spaces[1] > 12:
            raise ValueError(f"n_spaces must lie within [2, 12], got {list(self.n_spaces)}")
        if self.door_height_m >= self.ceiling_height_m[0]:
            raise ValueError("door_height_m must be below the lowest ceiling_height_m")
        return self


class PosesParams(_Block):
    """The ``poses`` block: navigability grid and the paper's robot/listener sampling."""

    seed: NonNegInt = 0
    cell_size_m: PositiveFloat = 0.1
    robot_radius_m: PositiveFloat = 0.25
    robot_height_m: PositiveFloat = 1.0
    floor_clearance_m: NonNegFloat = 0.05
    max_step_m: NonNegFloat = 0.2
    doors_passable: bool = False  # True: closed door panels are no obstacle for navigation and sampling
    n_centres: PositiveInt = 100
    robot_radius_from_centre_m: PositiveFloat = 20.0
    listener_radius_m: PositiveFloat = 10.0
    min_distance_m: NonNegFloat = 0.5
    listeners_per_robot: PositiveInt = 10
    max_height_diff_m: PositiveFloat = 2.0
    source_height_m: NonNegFloat = 0.3
    listener_height_m: PositiveFloat = 1.5
    camera_height_m: PositiveFloat = 1.5
    samples_per_scene: SplitCounts = SplitCounts(train=5000, val=500, test=500)
    preview_pairs: NonNegInt = 12
    task_runner: TaskRunnerParams = TaskRunnerParams()

    @model_validator(mode="after")
    def _limits(self) -> PosesParams:
        if self.min_distance_m >= self.listener_radius_m:
            raise ValueError("min_distance_m must be smaller than listener_radius_m")
        if self.floor_clearance_m >= self.robot_height_m:
            raise ValueError("floor_clearance_m must be smaller than robot_height_m")
        return self


class RlrParams(_Block):
    """Settings of the SoundSpaces 2.0 engine (RLRAudioPropagation); defaults as SoundSpaces.

    ``global_volume`` 0.25 is habitat-sim's default (the PyPI ``Config()`` default is 1.0, ~12 dB
    louder).  ``thread_count`` 1 makes IRs bit-reproducible.
    """

    sample_rate: PositiveInt = 44100
    frequency_bands: PositiveInt = 4
    indirect_ray_count: PositiveInt = 5000
    indirect_ray_depth: PositiveInt = 200
    source_ray_count: PositiveInt = 200
    source_ray_depth: PositiveInt = 10
    direct_ray_count: PositiveInt = 500
    max_diffraction_order: NonNegInt = 10
    max_ir_length_s: PositiveFloat = 4.0
    direct: bool = True
    indirect: bool = True
    diffraction: bool = True
    transmission: bool = True
    thread_count: PositiveInt = 1
    unit_scale: PositiveFloat = 1.0
    global_volume: PositiveFloat = 0.25


class PyroomacousticsParams(_Block):
    """Settings of the pyroomacoustics backend (image sources + ray tracing, no transmission)."""

    sample_rate: PositiveInt = 44100
    max_order: NonNegInt = 3
    ray_tracing: bool = True
    n_rays: PositiveInt = 10000
    receiver_radius_m: PositiveFloat = 0.5
    energy_thres: PositiveFloat = 1e-7
    time_thres_s: PositiveFloat = 4.0
    air_absorption: bool = True


class MaterialRandomisation(_Block):
    """Per-scene domain randomisation of materials (as SoundSpaces): off by default."""

    enabled: bool = False
    choose_among_candidates: bool = True
    coefficient_noise_std: NonNegFloat = 0.05
    seed: NonNegInt = 0


class FidelityParams(_Block):
    """One label fidelity: how hard the engine works per (robot, listener) pair.

    ``rays``: RLR indirect rays (``rir.rlr.indirect_ray_count``; pyroomacoustics: ``n_rays``);
    ``ray_depth``: RLR indirect ray depth (bounces), ``None`` keeps ``rir.rlr.indirect_ray_depth``;
    ``calls``: engine calls averaged per pair (successive calls on one context are distinct draws).
    Cost per pair ~ ``rays x calls`` (and ~ ``ray_depth``); label noise ~ 1 / sqrt(``calls``).
    """

    rays: PositiveInt
    ray_depth: PositiveInt | None = None
    calls: PositiveInt = 1



class RirChecksParams(_Block):
    """Label-quality checks the ``rir`` stage simulates beside the labels (stratified by path type:
    line of sight / same room / other room, all listeners of the chosen robot positions).

    * calibration: ``calibration_pairs`` train pairs simulated at the test split's fidelity too (the
      bias of the cheap labels, per path type), with ``calibration_extra_calls`` more calls at the train
      fidelity (the training labels' noise);
    * noise: ``noise_pairs`` test pairs with ``noise_extra_calls`` more calls at the test fidelity (the
      test labels' noise sd, its confidence interval and the perfect predictor's epsilon-accuracy).
    """

    calibration_pairs: NonNegInt = 36
    calibration_extra_calls: NonNegInt = 2
    noise_pairs: NonNegInt = 30
    noise_extra_calls: NonNegInt = 4
    seed: NonNegInt = 0


def _default_fidelities() -> dict[str, FidelityParams]:
    return {"cheap": FidelityParams(rays=1000), "reference": FidelityParams(rays=5000, calls=2)}


class RirParams(_Block):
    """The ``rir`` block: room impulse responses for every (robot, listener) pair.

    ``split_fidelity`` names, per split, one of ``fidelities``; the test split must use the costliest
    fidelity (its labels are the yardstick of every model).
    """

    backend: Literal["rlr", "pyroomacoustics"] = "rlr"
    rlr: RlrParams = RlrParams()
    pyroomacoustics: PyroomacousticsParams = PyroomacousticsParams()
    fidelities: dict[str, FidelityParams] = Field(default_factory=_default_fidelities)
    split_fidelity: dict[Literal["train", "val", "test"], str] = {"train": "cheap", "val": "cheap",
                                                                   "test": "reference"}
    checks: RirChecksParams = RirChecksParams()
    trim_floor_db: Annotated[float, Field(lt=0, allow_inf_nan=False)] = -90.0
    allow_default_material: bool = True
    materials: MaterialRandomisation = MaterialRandomisation()
    chunk_poses: PositiveInt = 8
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="dask")

    @model_validator(mode="after")
    def _fidelity_names(self) -> RirParams:
        missing = [s for s in SPLITS if s not in self.split_fidelity]
        if missing:
            raise ValueError(f"split_fidelity: no fidelity for split {missing[0]!r}")
        for split, name in self.split_fidelity.items():
            if name not in self.fidelities:
                known = ", ".join(sorted(self.fidelities)) or "none"
                raise ValueError(f"split_fidelity.{split}: unknown fidelity {name!r} (rir.fidelities has {known})")
        test = self.fidelity_cost(self.fidelity("test"))
        for split in ("train", "val"):
            if self.fidelity_cost(self.fidelity(split)) > test:
                raise ValueError(f"split_fidelity.test: {self.split_fidelity['test']!r} is cheaper than the {split} "
                                 f"split's {self.split_fidelity[split]!r}: test labels must be made at the "
                                 "reference setting")
        return self

    def fidelity(self, split: str) -> FidelityParams:
        """The fidelity of ``split``."""
        return self.fidelities[self.split_fidelity[split]]

    def fidelity_cost(self, fid: FidelityParams) -> int:
        """Relative engine work per pair: rays x calls x ray depth (depth ``None``: ``rlr.indirect_ray_depth``)."""
        return fid.rays * fid.calls * (fid.ray_depth or self.rlr.indirect_ray_depth)

    def with_fidelity(self, fid: FidelityParams) -> RirParams:
        """This block with the backend's ray settings of ``fid`` (what a backend is built from)."""
        rlr = {"indirect_ray_count": fid.rays}
        if fid.ray_depth is not None:
            rlr["indirect_ray_depth"] = fid.ray_depth
        return self.model_copy(update={"rlr": self.rlr.model_copy(update=rlr),
                                       "pyroomacoustics": self.pyroomacoustics.model_copy(update={"n_rays": fid.rays})})


class LabelsParams(_Block):
    """The ``labels`` block: the paper's max-dB label and acoustic parameters of each IR."""

    rho_kg_m3: PositiveFloat = 1.225
    c_m_s: PositiveFloat = 343.0
    intensity_clip: tuple[PositiveFloat, PositiveFloat] = (1e-12, 10**0.8)
    db_offset: float = 120.0
    db_norm: PositiveFloat = 128.0
    audible_band_hz: tuple[PositiveFloat, PositiveFloat] = (20.0, 20000.0)
    octave_bands_hz: list[PositiveFloat] = [125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0]
    c50_ms: PositiveFloat = 50.0
    direct_window_ms: PositiveFloat = 2.5
    reciprocity: bool = True  # every simulated pair also gives the swapped sample (robot <-> listener)
    bias_correction: Literal["auto", "off"] = "auto"  # auto: per path type, when it helps on held-out pairs

    @field_validator("intensity_clip", "audible_band_hz")
    @classmethod
    def _range(cls, v, info):
        return _ordered_range(v, info.field_name)


class ViewRandomisation(_Block):
    """Domain randomisation of renders (aimed at the sim-to-real gap): off by default."""

    enabled: bool = False
    light_intensity_range: tuple[PositiveFloat, PositiveFloat] = (0.6, 1.4)
    light_colour_jitter: Annotated[float, Field(ge=0, le=1)] = 0.1
    camera_height_jitter_m: NonNegFloat = 0.05
    pitch_jitter_deg: NonNegFloat = 3.0
    seed: NonNegInt = 0


class ViewsParams(_Block):
    """The ``views`` block: 4 pinhole views of 90 degrees joined into an RGB panorama, with depth.

    The panorama is ``height_px`` x ``4 * width_px``; the camera stands at the robot position at
    ``poses.camera_height_m`` above its floor.
    """

    width_px: PositiveInt = 256
    height_px: PositiveInt = 256
    ambient: Annotated[float, Field(ge=0, le=1)] = 0.35
    light_intensity: NonNegFloat = 1.0
    textures: bool = True
    png_compress_level: Annotated[int, Field(ge=0, le=9)] = 6
    randomisation: ViewRandomisation = ViewRandomisation()
    preview_scenes: NonNegInt = 6
    chunk_poses: PositiveInt = 16
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="dask")


ModelName = Literal["heuristic", "dislinreg", "dirdismlp", "oracle_geometry", "pano", "ego", "pano_depth", "pano_rgbd",
                    "pano_ce16", "pano_ce64", "pano_ce128", "look_rgb", "look_depth", "look_rgbd"]


class ModelSpec(_Block):
    """One model: which network, its weights, input size and training settings (paper defaults).

    ``image_height`` x ``image_width`` is the panorama size the images are resized to, px (the ego view
    is ``image_height`` x ``image_width // 4``).  ``weights: imagenet`` loads torchvision's ResNet-18 file
    from ``weights_path`` (default: the torch hub cache) and never downloads; ``weights: sim`` loads the
    encoder the ``pretrain`` stage trained on our own renders (``weights_path``, default
    ``data/pretrain/encoder.pt``); ``none`` is a seeded random initialisation.

    ``seed`` and ``n_seeds``: the model is trained ``n_seeds`` times with seeds ``seed``, ``seed + 1``, ...;
    the run with the lowest validation loss is the model (``best.pt``), the others give the spread.
    ``aux_weight`` > 0 (direction-aware ``look_*`` models): line of sight, same room and log geodesic
    distance of the pair are extra training targets with that loss weight (inputs at test time stay
    panorama + bearing + distance).  ``train_fraction`` < 1 trains on that share of the train scenes
    (the data-size ablation; scenes chosen by ``seed``).
    """

    name: ModelName
    weights: Literal["imagenet", "none", "sim"] = "none"
    weights_path: str | None = None
    frozen: bool = False
    image_height: PositiveInt = 64
    image_width: PositiveInt = 256
    epochs: PositiveInt = 50
    batch_size: PositiveInt = 64
    lr: PositiveFloat = 0.01
    weight_decay: NonNegFloat = 0.01
    huber_delta: PositiveFloat = 0.1
    lr_step_epochs: PositiveInt = 10
    lr_gamma: float = Field(0.95, gt=0, le=1)
    patience: PositiveInt = 10  # epochs without validation improvement before stopping
    seed: int = 42
    n_seeds: PositiveInt = 1
    aux_weight: NonNegFloat = 0.0
    train_fraction: float = Field(1.0, gt=0, le=1)

    @model_validator(mode="after")
    def _aux_models(self) -> ModelSpec:
        if self.aux_weight > 0 and not self.name.startswith("look_"):
            raise ValueError(f"aux_weight: auxiliary geometry targets need a direction-aware look_* model, "
                             f"not {self.name!r}")
        if self.name.startswith("look_") and self.image_height % 16:
            raise ValueError(f"image_height: look_* models read a stride-16 feature map, {self.image_height} is "
                             "not a multiple of 16")
        return self

    @property
    def seeds(self) -> list[int]:
        """The training seeds: ``seed``, ``seed + 1``, ... (``n_seeds`` of them)."""
        return [self.seed + k for k in range(self.n_seeds)]

    def for_seed(self, seed: int) -> ModelSpec:
        """The spec of one training run (``n_seeds`` 1), as its checkpoint records it."""
        return self.model_copy(update={"seed": int(seed), "n_seeds": 1})


class PretrainParams(_Block):
    """The ``pretrain`` block: the image encoder trained on the train split's renders to predict per-pixel
    depth and category (anavi/models/pretrain.py), for models with ``weights: sim``.

    ``max_panoramas`` of the train split are used (evenly spaced by pose id), at ``image_height`` x
    ``image_width`` px (the models' input size); each shown as RGB only, depth only or RGB-D with
    ``modality_dropout`` probabilities.  ``threads``: torch CPU threads (fixed, for reproducible sums).
    """

    image_height: PositiveInt = 64
    image_width: PositiveInt = 256
    epochs: PositiveInt = 3
    batch_size: PositiveInt = 32
    lr: PositiveFloat = 0.002
    weight_decay: NonNegFloat = 1e-4
    max_panoramas: PositiveInt = 1200
    val_panoramas: PositiveInt = 64
    modality_dropout: dict[Literal["rgbd", "rgb", "depth"], NonNegFloat] = {"rgbd": 0.2, "rgb": 0.5, "depth": 0.3}
    category_weight: NonNegFloat = 0.5
    seed: NonNegInt = 0
    threads: PositiveInt = 2

    @model_validator(mode="after")
    def _sizes(self) -> PretrainParams:
        if self.image_height % 32 or self.image_width % 32:
            raise ValueError(f"image_height and image_width must be multiples of 32 (the encoder's stride), got "
                             f"{self.image_height} x {self.image_width}")
        if set(self.modality_dropout) != {"rgbd", "rgb", "depth"} or sum(self.modality_dropout.values()) <= 0:
            raise ValueError("modality_dropout needs rgbd, rgb and depth probabilities with a positive sum")
        return self


class TrainParams(_Block):
    """The ``train`` block: one entry per trained model, keyed by a run name (``data/train/<key>``).

    Each entry holds :class:`ModelSpec` fields; ``name`` (the network) defaults to the key, so
    ``pano: {frozen: true}`` and ``pano_e2e: {name: pano, frozen: false}`` are both valid.
    """

    models: dict[str, ModelSpec] = Field(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _name_from_key(cls, data: Any) -> Any:
        if isinstance(data, dict) and isinstance(data.get("models"), dict):
            models = {}
            for key, entry in data["models"].items():
                if entry is None:
                    entry = {}
                if isinstance(entry, dict) and "name" not in entry:
                    entry = {"name": key, **entry}
                models[key] = entry
            data = {**data, "models": models}
        return data

    @field_validator("models")
    @classmethod
    def _keys(cls, v: dict[str, ModelSpec]) -> dict[str, ModelSpec]:
        import re

        for key in v:
            if not re.fullmatch(r"[a-z][a-z0-9_]*", key):
                raise ValueError(f"model key {key!r} must be lower-case letters, digits and _ (it names a folder)")
        return v

    def spec(self, key: str) -> ModelSpec:
        """The spec of run ``key``; KeyError naming the known keys when absent."""
        if key not in self.models:
            raise KeyError(f"train.models has no model {key!r} (known: {', '.join(self.models) or 'none'})")
        return self.models[key]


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
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="threads")


class EvaluateParams(_Block):
    """The ``evaluate`` block: metrics, plots and acoustic maps of the trained models on held-out scenes.

    ``models`` are run names under ``data/train`` (keys of ``train.models``); empty: every key of
    ``train.models`` (or, without that block, every run folder holding a ``best.pt``).  ``eps_grid`` is
    in normalised units (1/128 = 1 dB): the paper's grid plus 1, 3 and 5 dB.  ``distance_bins_m`` are
    ascending edges, m; the last bin is open.  The labels' noise (the ceiling of every model) is not a
    parameter: the rir stage measures it (``rir.checks``, ``labels/summary.json``).  ``baselines`` are the
    distance baselines every model is compared
    with (``bootstrap`` paired resamples for the 95 % interval).  ``map_models`` are the runs whose
    acoustic maps are drawn next to the simulator's, with cells at or above ``mark_db`` marked.
    """

    split: Literal["train", "val", "test"] = "test"
    models: list[str] = []
    baselines: list[str] = ["heuristic", "dislinreg"]
    eps_grid: list[Annotated[float, Field(gt=0, le=1)]] = [
        0.001, 0.007, 1 / 128, 0.009, 0.01, 0.02, 3 / 128, 0.025, 0.03, 5 / 128, 0.07, 0.1, 0.3, 0.5, 1.0]
    distance_bins_m: list[NonNegFloat] = [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    bootstrap: NonNegInt = 1000
    seed: NonNegInt = 0
    device: Literal["cpu", "cuda", "auto"] = "cpu"
    batch_size: PositiveInt = 256
    map_models: list[str] = ["pano", "heuristic"]
    mark_db: float = Field(96.0, ge=0, le=128)
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="threads", workers=2)

    @field_validator("distance_bins_m")
    @classmethod
    def _ascending(cls, v: list[float]) -> list[float]:
        if not v or any(b <= a for a, b in itertools.pairwise(v)):
            raise ValueError(f"distance_bins_m must be strictly ascending edges, got {v}")
        return v

    @field_validator("eps_grid")
    @classmethod
    def _nonempty(cls, v: list[float]) -> list[float]:
        if not v:
            raise ValueError("eps_grid must list at least one epsilon")
        return v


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
    """One robot action of the planner: a speed and the level of its sound at the robot (dB SPL)."""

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
    judged by the simulator's maps.
    """

    seed: NonNegInt = 0
    lattice_m: PositiveFloat = 0.2
    actions: list[PlanActionParams] = [
        PlanActionParams(name="slow", speed_m_s=0.25, source_db=62.0),
        PlanActionParams(name="normal", speed_m_s=0.5, source_db=70.0),
        PlanActionParams(name="fast", speed_m_s=1.0, source_db=76.0),
    ]
    robot: str = "stretch"
    exposure_ref_db: float = Field(30.0, allow_inf_nan=False)
    noise_lambda: NonNegFloat = 1.0
    preset: Literal["video_call", "sleeping", "headphones", "empty_home"] | None = None
    lambda_grid: list[NonNegFloat] = [0.0001, 0.0003, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0]
    cost_sources: list[Literal["simulator", "anp", "distance"]] = ["simulator", "anp", "distance"]
    model: str = "pano"
    n_triples: PositiveInt = 60
    min_start_goal_m: NonNegFloat = 3.0
    example_pictures: NonNegInt = 3
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="sequential")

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


class Params(_Block):
    """The whole ``params.yaml``: one block per stage."""

    scenes: ScenesParams = ScenesParams()
    poses: PosesParams = PosesParams()
    rir: RirParams = RirParams()
    labels: LabelsParams = LabelsParams()
    views: ViewsParams = ViewsParams()
    maps: MapsParams = MapsParams()
    pretrain: PretrainParams = PretrainParams()
    train: TrainParams = TrainParams()
    recordings: RecordingsParams = RecordingsParams()
    evaluate: EvaluateParams = EvaluateParams()
    report: ReportParams = ReportParams()
    plan: PlanParams = PlanParams()


def _format_error(source: str, err: ValidationError, prefix: str = "") -> str:
    first = err.errors()[0]
    loc = ".".join(str(p) for p in (prefix, *first["loc"]) if p != "")
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    more = len(err.errors()) - 1
    tail = f" (and {more} more error{'s' if more > 1 else ''})" if more else ""
    return f"{source}: {loc or '<top>'}: {msg}{tail}"


def parse_params(data: Any, source: str = "params") -> Params:
    """Validate a parsed params mapping.

    Raises
    ------
    ConfigError
        One line naming ``source`` and the dotted key, e.g. ``params.yaml: scenes.n_scenes: ...``.
    """
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the top level must be a mapping of stage blocks")
    try:
        return Params.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(source, err)) from None


def apply_overrides(data: dict[str, Any], block: str, overrides: dict[str, Any] | None,
                    source: str = "params") -> dict[str, Any]:
    """``data`` (a parsed params mapping) with ``overrides`` merged into its block ``block``.

    ``overrides`` maps keys of the block to new values; a key may be dotted (``"task_runner.workers"``)
    or a nested mapping (``{"task_runner": {"workers": 1}}``), which is merged into the block's mapping
    of that name instead of replacing it.  The result is validated like the file itself, so an unknown
    key fails naming it (``params.yaml: rir.foo: unknown key``).  ``data`` is not changed.

    Raises
    ------
    ConfigError
        When ``block`` is no stage block or ``overrides`` is not a mapping with string keys.
    """
    if not overrides:
        return data
    if block not in Params.model_fields:
        raise ConfigError(f"{source}: {block}: no such params block (blocks: {', '.join(Params.model_fields)})")
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: {block}: overrides must be a mapping of keys to values")

    def merge(base: Any, extra: dict[str, Any], where: str) -> dict[str, Any]:
        out = dict(base) if isinstance(base, dict) else {}
        for key, value in extra.items():
            if not isinstance(key, str) or not key:
                raise ConfigError(f"{source}: {where}: override keys must be non-empty strings, got {key!r}")
            head, _, rest = key.partition(".")
            if rest:
                value = {rest: value}
            if isinstance(value, dict) and isinstance(out.get(head, {}), dict):
                out[head] = merge(out.get(head, {}), value, f"{where}.{head}")
            else:
                out[head] = value
        return out

    data = dict(data or {})
    data[block] = merge(data.get(block) or {}, overrides, block)
    return data


def load_params(path: str | Path = "params.yaml", block: str | None = None,
                overrides: dict[str, Any] | None = None) -> Params:
    """Read and validate a params file, optionally with ``overrides`` of its block ``block``
    (see :func:`apply_overrides`).

    Raises
    ------
    ConfigError
        When the file is missing, is not YAML, or holds a bad key or value (the message names it),
        also when an override names an unknown key or gives a bad value.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read params file ({err.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    if overrides:
        if block is None:
            raise ConfigError(f"{path}: overrides need the name of the block they change")
        if data is not None and not isinstance(data, dict):
            raise ConfigError(f"{path}: the top level must be a mapping of stage blocks")
        data = apply_overrides(data, block, overrides, str(path))
    return parse_params(data, str(path))


def block_dict(block: BaseModel) -> dict[str, Any]:
    """A params block as plain JSON-able data (what goes into Parquet metadata)."""
    return json.loads(block.model_dump_json())


def block_hash(block: BaseModel) -> str:
    """SHA-256 (hex, 16 chars) of a block's canonical JSON: a cache key for its settings."""
    canon = json.dumps(block_dict(block), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]
