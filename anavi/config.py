"""Typed model of ``params.yaml``: the only reader of params files.

Each pipeline stage has one block of the same name (``scenes``, ``poses``, ...).  Every block is a
pydantic model with ``extra="forbid"``, so an unknown key or a wrong type is an error that names the
key, e.g. ``params.yaml: poses.robot_radius_m: Input should be greater than 0``.

Units are in the field names: ``_m`` metres, ``_m2`` square metres, ``_deg`` degrees, ``_s`` seconds.
"""

from __future__ import annotations

import hashlib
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


class RirParams(_Block):
    """The ``rir`` block: room impulse responses for every (robot, listener) pair."""

    backend: Literal["rlr", "pyroomacoustics"] = "rlr"
    rlr: RlrParams = RlrParams()
    pyroomacoustics: PyroomacousticsParams = PyroomacousticsParams()
    calls_per_sample: PositiveInt = 1
    reciprocity: bool = False
    trim_floor_db: Annotated[float, Field(lt=0, allow_inf_nan=False)] = -90.0
    allow_default_material: bool = True
    materials: MaterialRandomisation = MaterialRandomisation()
    chunk_poses: PositiveInt = 8
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="dask")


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


class Params(_Block):
    """The whole ``params.yaml``: one block per stage."""

    scenes: ScenesParams = ScenesParams()
    poses: PosesParams = PosesParams()
    rir: RirParams = RirParams()
    labels: LabelsParams = LabelsParams()
    views: ViewsParams = ViewsParams()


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


def load_params(path: str | Path = "params.yaml") -> Params:
    """Read and validate a params file.

    Raises
    ------
    ConfigError
        When the file is missing, is not YAML, or holds a bad key or value (the message names it).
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
    return parse_params(data, str(path))


def block_dict(block: BaseModel) -> dict[str, Any]:
    """A params block as plain JSON-able data (what goes into Parquet metadata)."""
    return json.loads(block.model_dump_json())


def block_hash(block: BaseModel) -> str:
    """SHA-256 (hex, 16 chars) of a block's canonical JSON: a cache key for its settings."""
    canon = json.dumps(block_dict(block), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]
