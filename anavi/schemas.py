"""Arrow schemas of every Parquet table anavi writes: the dataset contract.

Writers validate against these before writing and readers validate on read (``anavi.io``).  Tests
import them instead of re-declaring columns.  Bump :data:`SCHEMA_VERSION` whenever a column is added,
removed, renamed or changes type or meaning.

Conventions (all tables)
------------------------
- Coordinates are metres in the scene frame: right-handed, Z up, floor of the lowest storey near z=0.
- ``direction_deg`` is the angle of the listener seen from the robot, in degrees in [0, 360),
  measured counter-clockwise from the scene's +x axis (towards +y): ``atan2(dy, dx)``.
- ``distance_m`` is the horizontal (floor-plane) Euclidean distance robot -> listener.
- Hive-partitioned tables (``PARTITIONED``) keep ``split`` and ``scene_id`` in the directory names
  (``split=train/scene_id=home_0001/part-0.parquet``), not inside the files; ``anavi.io`` restores
  them as string columns on read.
"""

from __future__ import annotations

import pyarrow as pa

SCHEMA_VERSION = "1"

SCENES = pa.schema(
    [
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("origin", pa.string(), nullable=False),  # procedural | imported
        pa.field("kind", pa.string(), nullable=False),  # home | office | imported
        pa.field("mesh_path", pa.string(), nullable=False),  # relative to the scenes folder
        pa.field("mesh_sha256", pa.string(), nullable=False),
        pa.field("layout_path", pa.string(), nullable=False),  # relative to the scenes folder
        pa.field("generator_version", pa.string(), nullable=False),
        pa.field("seed", pa.int64(), nullable=False),  # -1 for imported meshes
        pa.field("source_file", pa.string(), nullable=True),  # imported meshes only
        pa.field("n_vertices", pa.int64(), nullable=False),
        pa.field("n_faces", pa.int64(), nullable=False),
        pa.field("floor_area_m2", pa.float64(), nullable=False),
        pa.field("n_rooms", pa.int32(), nullable=False),
        pa.field("ceiling_height_m", pa.float64(), nullable=True),
        pa.field("bbox_min_x", pa.float64(), nullable=False),
        pa.field("bbox_min_y", pa.float64(), nullable=False),
        pa.field("bbox_min_z", pa.float64(), nullable=False),
        pa.field("bbox_max_x", pa.float64(), nullable=False),
        pa.field("bbox_max_y", pa.float64(), nullable=False),
        pa.field("bbox_max_z", pa.float64(), nullable=False),
        pa.field("materials", pa.string(), nullable=False),  # comma-separated material names used
    ],
    metadata={"anavi.table": "scenes"},
)

NAVIGABILITY = pa.schema(
    [
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("grid_path", pa.string(), nullable=False),  # NPZ, relative to the poses folder
        pa.field("preview_path", pa.string(), nullable=False),  # PNG, relative to the poses folder
        pa.field("cell_size_m", pa.float64(), nullable=False),
        pa.field("origin_x", pa.float64(), nullable=False),  # x of the centre of cell (0, 0), m
        pa.field("origin_y", pa.float64(), nullable=False),
        pa.field("n_rows", pa.int32(), nullable=False),  # cells along y
        pa.field("n_cols", pa.int32(), nullable=False),  # cells along x
        pa.field("n_floor_cells", pa.int64(), nullable=False),
        pa.field("n_navigable_cells", pa.int64(), nullable=False),
        pa.field("navigable_area_m2", pa.float64(), nullable=False),
        pa.field("n_components", pa.int32(), nullable=False),
        pa.field("largest_component_m2", pa.float64(), nullable=False),
        pa.field("n_samples", pa.int64(), nullable=False),
    ],
    metadata={"anavi.table": "navigability"},
)

POSES = pa.schema(
    [
        pa.field("sample_id", pa.string(), nullable=False),  # {scene_id}-p{pose:05d}-l{listener:02d}
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("pose_id", pa.string(), nullable=False),  # {scene_id}-p{pose:05d}: the robot position
        pa.field("centre_index", pa.int32(), nullable=False),  # which of the n_centres grid circles
        pa.field("source_x", pa.float64(), nullable=False),  # robot noise source, m
        pa.field("source_y", pa.float64(), nullable=False),
        pa.field("source_z", pa.float64(), nullable=False),
        pa.field("listener_x", pa.float64(), nullable=False),
        pa.field("listener_y", pa.float64(), nullable=False),
        pa.field("listener_z", pa.float64(), nullable=False),
        pa.field("camera_z", pa.float64(), nullable=False),  # camera height of the robot's panorama, m
        pa.field("source_floor_z", pa.float64(), nullable=False),
        pa.field("listener_floor_z", pa.float64(), nullable=False),
        pa.field("source_row", pa.int32(), nullable=False),  # navigability grid cell of the robot
        pa.field("source_col", pa.int32(), nullable=False),
        pa.field("listener_row", pa.int32(), nullable=False),
        pa.field("listener_col", pa.int32(), nullable=False),
        pa.field("component_id", pa.int32(), nullable=False),
        pa.field("distance_m", pa.float64(), nullable=False),  # horizontal robot -> listener
        pa.field("direction_deg", pa.float64(), nullable=False),  # [0, 360), CCW from +x
        pa.field("height_diff_m", pa.float64(), nullable=False),  # listener_z - source_z
        pa.field("geodesic_m", pa.float64(), nullable=False),  # shortest 8-connected grid path
        pa.field("line_of_sight", pa.bool_(), nullable=False),  # no geometry on the source-listener segment
        pa.field("source_room_id", pa.int32(), nullable=False),  # -1: not inside a room
        pa.field("listener_room_id", pa.int32(), nullable=False),
        pa.field("same_room", pa.bool_(), nullable=False),
    ],
    metadata={"anavi.table": "poses"},
)


# One row per simulated IR realisation: (sample, call).  ``calls_per_sample`` > 1 gives several
# realisations of the same pair (the engine's random error averages out in ``labels``).
RIR = pa.schema(
    [
        pa.field("sample_id", pa.string(), nullable=False),  # POSES.sample_id, or {sample_id}-swap
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("pose_id", pa.string(), nullable=False),  # robot position; {sample_id}-swap if swapped
        pa.field("call", pa.int16(), nullable=False),  # realisation index 0..calls_per_sample-1
        pa.field("swapped", pa.bool_(), nullable=False),  # robot and listener exchanged (reciprocity)
        pa.field("source_x", pa.float64(), nullable=False),  # m
        pa.field("source_y", pa.float64(), nullable=False),
        pa.field("source_z", pa.float64(), nullable=False),
        pa.field("listener_x", pa.float64(), nullable=False),
        pa.field("listener_y", pa.float64(), nullable=False),
        pa.field("listener_z", pa.float64(), nullable=False),
        pa.field("sample_rate", pa.int32(), nullable=False),  # Hz
        pa.field("ir_length", pa.int32(), nullable=False),  # samples as simulated
        pa.field("ir_scale", pa.float32(), nullable=False),  # IR = ir_pcm * ir_scale / 32767
        pa.field("ir_pcm", pa.list_(pa.int16()), nullable=False),  # trimmed IR, 16-bit PCM of peak
        pa.field("engine", pa.string(), nullable=False),  # rlr | pyroomacoustics
        pa.field("engine_settings_hash", pa.string(), nullable=False),
        pa.field("material_hash", pa.string(), nullable=False),
        pa.field("mesh_sha256", pa.string(), nullable=False),
    ],
    metadata={"anavi.table": "rir"},
)

LABEL_GEOMETRY = [
    pa.field("sample_id", pa.string(), nullable=False),
    pa.field("scene_id", pa.string(), nullable=False),
    pa.field("split", pa.string(), nullable=False),
    pa.field("pose_id", pa.string(), nullable=False),
    pa.field("swapped", pa.bool_(), nullable=False),
    pa.field("n_calls", pa.int16(), nullable=False),
    pa.field("source_x", pa.float64(), nullable=False),
    pa.field("source_y", pa.float64(), nullable=False),
    pa.field("source_z", pa.float64(), nullable=False),
    pa.field("listener_x", pa.float64(), nullable=False),
    pa.field("listener_y", pa.float64(), nullable=False),
    pa.field("listener_z", pa.float64(), nullable=False),
    pa.field("distance_m", pa.float64(), nullable=False),  # horizontal robot -> listener
    pa.field("direction_deg", pa.float64(), nullable=False),  # [0, 360), CCW from +x
]


def labels_schema(parameter_keys: tuple[str, ...]) -> pa.Schema:
    """The ``labels`` table for a list of acoustic-parameter keys (see ``anavi.acoustics.labels``).

    Every parameter is the mean over the sample's calls (``max_db`` as the mean of per-call labels
    in dB); ``max_db_call_sd`` is their standard deviation (NaN for one call).
    """
    fields = list(LABEL_GEOMETRY)
    fields += [pa.field(k, pa.float64(), nullable=False) for k in parameter_keys]
    fields.append(pa.field("max_db_call_sd", pa.float64(), nullable=False))
    return pa.schema(fields, metadata={"anavi.table": "labels"})


# One row per robot position (pose): the panorama the robot sees there.
# Panorama column u (0 .. 4W-1) looks at azimuth ``yaw_left_deg - (pinhole angle of u)``, i.e. left to
# right is clockwise seen from above; see ``anavi.vision`` for the exact pinhole mapping.
VIEWS = pa.schema(
    [
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("pose_id", pa.string(), nullable=False),
        pa.field("camera_x", pa.float64(), nullable=False),  # m
        pa.field("camera_y", pa.float64(), nullable=False),
        pa.field("camera_z", pa.float64(), nullable=False),
        pa.field("pitch_deg", pa.float64(), nullable=False),  # 0 unless randomised
        pa.field("height_px", pa.int32(), nullable=False),  # H
        pa.field("width_px", pa.int32(), nullable=False),  # 4 x view width
        pa.field("rgb_png", pa.binary(), nullable=False),  # (H, 4W, 3) uint8 PNG
        pa.field("depth_f16", pa.binary(), nullable=False),  # (H, 4W) float16 little-endian, metres; inf: no hit
        pa.field("material_ids_i16", pa.binary(), nullable=False),  # (H, 4W) int16 LE; -1: no hit
        pa.field("category_ids_i16", pa.binary(), nullable=False),  # (H, 4W) int16 LE; -1: no hit
    ],
    metadata={"anavi.table": "views"},
)

# Hive partition columns of each partitioned table, outermost first.
PARTITIONED: dict[str, tuple[str, ...]] = {
    "poses": ("split", "scene_id"),
    "rir": ("split", "scene_id"),
    "labels": ("split", "scene_id"),
    "views": ("split", "scene_id"),
}

TABLES: dict[str, pa.Schema] = {
    "scenes": SCENES,
    "navigability": NAVIGABILITY,
    "poses": POSES,
    "rir": RIR,
    "views": VIEWS,
}


def table_name(schema: pa.Schema) -> str:
    """The ``anavi.table`` name stored in a schema's metadata."""
    return (schema.metadata or {}).get(b"anavi.table", b"?").decode()
