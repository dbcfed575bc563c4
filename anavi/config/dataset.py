"""Params blocks of the stages that make the simulated dataset: ``scenes`` (procedural and imported meshes),
``poses`` (navigability and robot/listener sampling), ``rir`` (impulse responses: engines, fidelities,
label checks), ``labels`` (max-dB labels) and ``views`` (panoramas).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from anavi.config.base import (
    SPLITS,
    NonNegFloat,
    NonNegInt,
    PositiveFloat,
    PositiveInt,
    SplitCounts,
    TaskRunnerParams,
    _Block,
    _ordered_range,
)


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
    n_scenes: NonNegInt = 85  # the paper's 59 + 11 + 15 scenes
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
    source_height_m: NonNegFloat = 0.01  # the paper's sources sat on the floor (1 cm keeps the point in the air)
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

    calibration_pairs: NonNegInt = 30
    calibration_extra_calls: NonNegInt = 2
    noise_pairs: NonNegInt = 30
    noise_extra_calls: NonNegInt = 1
    seed: NonNegInt = 0


def _default_fidelities() -> dict[str, FidelityParams]:
    return {"cheap": FidelityParams(rays=1000, ray_depth=50), "reference": FidelityParams(rays=5000, calls=2)}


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
    chunk_poses: PositiveInt = 4
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="dask", retries=3, retry_delay_s=2.0)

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
    # transfer gains re free field at 1 m (anavi/acoustics/transfer.py), one labels column gain_db_<fc> per band
    gain_bands_hz: list[PositiveFloat] = [63.0, 125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0, 8000.0]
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
