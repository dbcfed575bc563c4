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

SCHEMA_VERSION = "2"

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


# One row per simulated IR realisation: (sample, call).  A sample's label is the mean over its calls
# (the fidelity of its split: ``rir.split_fidelity``).  ``data/rir/samples`` holds the label rows
# (``purpose`` "label"); ``data/rir/checks`` holds the label-quality checks of ``rir.checks`` in the same
# schema: "noise" rows are further calls (call >= the fidelity's calls) of a pair on the same context,
# "calibration" rows a train pair simulated again at the test fidelity.
RIR_PURPOSES = ("label", "noise", "calibration")
RIR = pa.schema(
    [
        pa.field("sample_id", pa.string(), nullable=False),  # POSES.sample_id
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("pose_id", pa.string(), nullable=False),  # robot position
        pa.field("call", pa.int16(), nullable=False),  # successive engine call on one context, from 0
        pa.field("purpose", pa.string(), nullable=False),  # label | noise | calibration
        pa.field("fidelity", pa.string(), nullable=False),  # name in rir.fidelities
        pa.field("rays", pa.int32(), nullable=False),  # indirect rays (pyroomacoustics: n_rays)
        pa.field("ray_depth", pa.int32(), nullable=False),  # indirect ray depth (bounces; 0: not applicable)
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

#: path types of a pair (labels ``path_type``; the strata of the rir checks)
PATH_TYPES = ("line_of_sight", "same_room", "other_room")

LABEL_GEOMETRY = [
    pa.field("sample_id", pa.string(), nullable=False),  # POSES.sample_id, or {sample_id}-swap
    pa.field("scene_id", pa.string(), nullable=False),
    pa.field("split", pa.string(), nullable=False),
    pa.field("pose_id", pa.string(), nullable=False),  # robot position; {sample_id}-swap if swapped
    pa.field("swapped", pa.bool_(), nullable=False),  # robot and listener exchanged (reciprocity)
    pa.field("n_calls", pa.int16(), nullable=False),
    pa.field("fidelity", pa.string(), nullable=False),  # rir.fidelities name the IRs were made with
    pa.field("rays", pa.int32(), nullable=False),
    pa.field("source_x", pa.float64(), nullable=False),
    pa.field("source_y", pa.float64(), nullable=False),
    pa.field("source_z", pa.float64(), nullable=False),
    pa.field("listener_x", pa.float64(), nullable=False),
    pa.field("listener_y", pa.float64(), nullable=False),
    pa.field("listener_z", pa.float64(), nullable=False),
    pa.field("distance_m", pa.float64(), nullable=False),  # horizontal robot -> listener
    pa.field("direction_deg", pa.float64(), nullable=False),  # [0, 360), CCW from +x
    pa.field("line_of_sight", pa.bool_(), nullable=False),  # POSES (symmetric, so also for swapped)
    pa.field("same_room", pa.bool_(), nullable=False),
    pa.field("geodesic_m", pa.float64(), nullable=False),
    pa.field("path_type", pa.string(), nullable=False),  # PATH_TYPES
    pa.field("bias_correction_db", pa.float64(), nullable=False),  # added to max_db (0: none)
]


def labels_schema(parameter_keys: tuple[str, ...]) -> pa.Schema:
    """The ``labels`` table for a list of acoustic-parameter keys (see ``anavi.acoustics.labels``).

    Every parameter is the mean over the sample's calls (``max_db`` as the mean of per-call labels
    in dB, plus ``bias_correction_db``); ``max_db_raw`` is that mean before the correction and
    ``max_db_call_sd`` the calls' standard deviation (NaN for one call).  ``y`` and ``audible_y`` are
    the training targets (``max_db / db_norm``, clamped to [0, 1]).
    """
    fields = list(LABEL_GEOMETRY)
    fields += [pa.field(k, pa.float64(), nullable=False) for k in parameter_keys]
    fields += [pa.field("max_db_raw", pa.float64(), nullable=False),
               pa.field("max_db_call_sd", pa.float64(), nullable=False)]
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


# ---------------------------------------------------------------------------------------- recordings
# The manifest of real recordings is a CSV written by people (``recordings.manifest`` in params.yaml), one
# row per recording; ``anavi.recordings.manifest`` parses it into RECORDINGS_MANIFEST rows.  A manifest
# without one of MANIFEST_REQUIRED_COLUMNS is rejected as a whole; the other columns may be left out.
# Paths (file, calibration_file, panorama) are relative to the manifest's folder and must lie inside it.
# direction is degrees (CCW from east, i.e. +x = east, +y = north) or a compass phrase such as
# ``1m-south-1m-east``, ``0.5m S`` or ``origin``; calibration is ``tone`` (calibration_file recorded at
# calibration_level_db dB SPL, nominal calibration_hz), ``offset`` (dB SPL = dBFS + calibration_offset_db)
# or ``none`` (uncalibrated: levels in dBFS, flagged).  synthetic (yes/no, default no) marks recordings that
# were made up rather than measured (the demo session): the report says so wherever it shows them.
MANIFEST_REQUIRED_COLUMNS: tuple[str, ...] = (
    "file", "session", "role", "robot", "action", "speed", "distance_m", "direction", "line_of_sight",
    "outside_room", "device", "calibration",
)

RECORDINGS_MANIFEST = pa.schema(
    [
        pa.field("line", pa.int32(), nullable=False),  # line of the CSV (header = line 1)
        pa.field("recording_id", pa.string(), nullable=False),  # default: the file's stem; unique
        pa.field("file", pa.string(), nullable=False),  # audio (WAV/FLAC/OGG), relative to the manifest folder
        pa.field("session", pa.string(), nullable=False),
        pa.field("role", pa.string(), nullable=False),  # source (at the robot) | listener
        pa.field("robot", pa.string(), nullable=False),
        pa.field("action", pa.string(), nullable=False),
        pa.field("speed", pa.string(), nullable=False),  # slow | normal | fast | any label
        pa.field("take", pa.int32(), nullable=True),
        pa.field("velocity_m_s", pa.float64(), nullable=True),
        pa.field("distance_m", pa.float64(), nullable=True),  # horizontal robot -> microphone, m
        # source rows: the microphone's (3-D) distance from the robot's sound, m (default 1.0; > 0): the action
        # profiles bring the take to 1 m by the free-field law (+20 log10(mic_distance_m / 1 m) dB); null on
        # listener rows that leave it empty (unused there: distance_m and the room set their level)
        pa.field("mic_distance_m", pa.float64(), nullable=True),
        pa.field("direction", pa.string(), nullable=False),  # as written in the manifest
        pa.field("direction_deg", pa.float64(), nullable=True),  # [0, 360) CCW from east; null at the origin
        pa.field("offset_x_m", pa.float64(), nullable=True),  # microphone - robot, east, m
        pa.field("offset_y_m", pa.float64(), nullable=True),  # microphone - robot, north, m
        pa.field("line_of_sight", pa.bool_(), nullable=True),
        pa.field("outside_room", pa.bool_(), nullable=True),
        pa.field("device", pa.string(), nullable=False),
        pa.field("calibration", pa.string(), nullable=False),  # tone | offset | none
        pa.field("calibration_file", pa.string(), nullable=True),
        pa.field("calibration_level_db", pa.float64(), nullable=True),  # dB SPL of the tone
        pa.field("calibration_hz", pa.float64(), nullable=True),  # nominal tone frequency, Hz
        pa.field("calibration_offset_db", pa.float64(), nullable=True),  # dB SPL - dBFS
        pa.field("trim_start_s", pa.float64(), nullable=True),
        pa.field("trim_end_s", pa.float64(), nullable=True),
        pa.field("channel", pa.string(), nullable=True),  # mean | channel index; null: params default
        pa.field("panorama", pa.string(), nullable=True),  # RGB panorama at the robot (anavi convention)
        pa.field("panorama_rotation_deg", pa.float64(), nullable=True),  # panorama frame CCW from the compass frame
        pa.field("notes", pa.string(), nullable=True),
        pa.field("synthetic", pa.bool_(), nullable=False),  # made up, not measured (e.g. the demo session)
    ],
    metadata={"anavi.table": "recordings_manifest"},
)

# One row per manifest row, processed or not (status error with a one-line message naming the line).
# Levels are dB SPL re 20 uPa when calibrated, dB re full scale (dBFS: a full-scale RMS of 1 is 0 dB) when
# the manifest says calibration none (level_unit tells which).  Z/A/C: IEC 61672-1 frequency weightings;
# F: fast time weighting (125 ms exponential); eq: equivalent (energy mean) level over the trimmed segment;
# peak: largest |sample| (C-weighted for lcpeak_db).  fft_max_db is the paper's label formula applied to the
# trimmed digital samples (10 log10(clip(max |FFT|^2 / (rho c))) + 120, uncalibrated as in the paper);
# loudness_lufs is ITU-R BS.1770 integrated loudness of the trimmed samples (re full scale).
RECORDING_LEVEL_KEYS: tuple[str, ...] = (
    "laeq_db", "lceq_db", "lzeq_db", "lafmax_db", "lcfmax_db", "lzfmax_db", "lcpeak_db", "lzpeak_db",
    "fft_max_db", "fft_max_db_unclipped", "loudness_lufs",
)

# Octave-band levels of the trimmed segment (band_lzeq_db_<tag> unweighted, band_laeq_db_<tag> A-weighted),
# dB SPL or dBFS as the other levels, for the bands of anavi.acoustics.transfer.GAIN_BANDS_HZ (63 Hz - 8 kHz,
# tags by anavi.acoustics.transfer.band_tag; tests hold the two equal): the energy of the segment's FFT bins in
# [fc / sqrt 2, fc sqrt 2) (zero-padded to 1 Hz bins; A-weighting as the power gain on the bins) per second of
# segment.  Bands tile the spectrum: their energies sum to the segment's between 44.5 Hz and 11.3 kHz (or
# Nyquist).  NaN for a band whose lower edge is at or above Nyquist.
SPECTRUM_BAND_TAGS: tuple[str, ...] = ("63", "125", "250", "500", "1000", "2000", "4000", "8000")
RECORDING_BAND_KEYS: tuple[str, ...] = tuple(
    f"band_l{w}eq_db_{t}" for w in ("z", "a") for t in SPECTRUM_BAND_TAGS
)

RECORDINGS = pa.schema(
    # the manifest's columns, except its requested trim bounds: trim_start_s / trim_end_s below are the
    # bounds used (the requested ones when trim_method is manifest)
    [f for f in RECORDINGS_MANIFEST if f.name not in ("trim_start_s", "trim_end_s")]
    + [
        pa.field("status", pa.string(), nullable=False),  # ok | error
        pa.field("error", pa.string(), nullable=True),
        pa.field("flags", pa.string(), nullable=False),  # ';'-separated: clipped, uncalibrated, whole_file
        pa.field("sample_rate", pa.int32(), nullable=True),  # Hz
        pa.field("n_channels", pa.int32(), nullable=True),
        pa.field("duration_s", pa.float64(), nullable=True),
        pa.field("peak_dbfs", pa.float64(), nullable=True),  # of the whole file, all channels
        pa.field("clipped_fraction", pa.float64(), nullable=True),  # samples at clip_level, all channels
        pa.field("trim_method", pa.string(), nullable=True),  # manifest | markers | energy | whole
        pa.field("trim_start_s", pa.float64(), nullable=True),
        pa.field("trim_end_s", pa.float64(), nullable=True),
        pa.field("marker_start_s", pa.float64(), nullable=True),  # end of the "Action" marker (markers only)
        pa.field("marker_end_s", pa.float64(), nullable=True),  # start of the "Cut" marker
        pa.field("calibrated", pa.bool_(), nullable=True),
        pa.field("level_unit", pa.string(), nullable=True),  # dB SPL | dBFS
        pa.field("level_offset_db", pa.float64(), nullable=True),  # level = dBFS + this (0 uncalibrated)
    ]
    + [pa.field(k, pa.float64(), nullable=True) for k in RECORDING_LEVEL_KEYS]
    + [pa.field(k, pa.float64(), nullable=True) for k in RECORDING_BAND_KEYS]
    + [
        # FLAC (PCM_24 by default), relative to the recordings folder: the trimmed segment's full-scale
        # samples as read (uncalibrated: dB SPL = dBFS + level_offset_db)
        pa.field("trimmed_path", pa.string(), nullable=True),
        pa.field("picture_path", pa.string(), nullable=True),  # PNG, relative to the recordings folder
    ],
    metadata={"anavi.table": "recordings"},
)

# Source level per robot action (recordings of role source): what the planner reads.  dB means are
# arithmetic means of the takes' levels; sd is the sample standard deviation (ddof 1; NaN for one take).
# The *_1m_* columns are the action at 1 m in free field: each take is brought to 1 m by the free-field law
# (ref_1m_db = 20 log10(mic_distance_m / 1 m) added to its levels; a close microphone also hears some room,
# which this does not remove) and the takes are energy-averaged (10 log10 mean 10^(L/10)).  The octave bands
# (SPECTRUM_BAND_TAGS) are the recordings' band_l?eq_db_<tag> brought to 1 m; NaN where no take has the band.
# source_recording_id is the take whose trimmed audio a convolution uses (the first by recording_id), with its
# calibration offset and microphone distance (anavi.recordings.profiles.source_signal).
ACTION_PROFILE_BAND_KEYS: tuple[str, ...] = tuple(
    f"band_l{w}eq_1m_db_{t}" for w in ("z", "a") for t in SPECTRUM_BAND_TAGS
)

ACTION_PROFILES = pa.schema(
    [
        pa.field("robot", pa.string(), nullable=False),
        pa.field("action", pa.string(), nullable=False),
        pa.field("speed", pa.string(), nullable=False),
        pa.field("velocity_m_s", pa.float64(), nullable=True),  # mean of the takes that give one
        pa.field("level_unit", pa.string(), nullable=False),  # dB SPL | dBFS
        pa.field("n", pa.int32(), nullable=False),  # takes
        pa.field("laeq_db", pa.float64(), nullable=False),  # at the microphone (mic_distance_m)
        pa.field("laeq_sd_db", pa.float64(), nullable=False),
        pa.field("lafmax_db", pa.float64(), nullable=False),
        pa.field("lafmax_sd_db", pa.float64(), nullable=False),
        pa.field("lzfmax_db", pa.float64(), nullable=False),
        pa.field("lzfmax_sd_db", pa.float64(), nullable=False),
        pa.field("sessions", pa.string(), nullable=False),  # ','-separated
        pa.field("recording_ids", pa.string(), nullable=False),  # ','-separated
        pa.field("mic_distance_m", pa.float64(), nullable=False),  # mean over takes, m
        pa.field("ref_1m_db", pa.float64(), nullable=False),  # mean over takes of 20 log10(mic_distance_m / 1 m), dB
        pa.field("laeq_1m_db", pa.float64(), nullable=False),  # at 1 m in free field, energy mean, dB(A)
        pa.field("lafmax_1m_db", pa.float64(), nullable=False),  # at 1 m in free field, energy mean, dB(A)
    ]
    + [pa.field(k, pa.float64(), nullable=True) for k in ACTION_PROFILE_BAND_KEYS]
    + [
        pa.field("source_recording_id", pa.string(), nullable=False),  # the take a convolution uses
        pa.field("source_level_offset_db", pa.float64(), nullable=False),  # its dB SPL - dBFS (0: dBFS)
        pa.field("source_mic_distance_m", pa.float64(), nullable=False),  # its microphone distance, m
    ],
    metadata={"anavi.table": "action_profiles"},
)

# Measured vs predicted listener level (listener recordings with a panorama), as the paper's real-world
# table: paper_linear_db = predicted_max_db / 128 x source_db (the paper's linear approximation);
# physical_db = source_db + predicted_max_db - 120 (the label is the level of a 120 dB impulse).
# Errors are measured - predicted, as in the paper.
RECORDINGS_COMPARISON = pa.schema(
    [
        pa.field("recording_id", pa.string(), nullable=False),
        pa.field("session", pa.string(), nullable=False),
        pa.field("robot", pa.string(), nullable=False),
        pa.field("action", pa.string(), nullable=False),
        pa.field("speed", pa.string(), nullable=False),
        pa.field("direction", pa.string(), nullable=False),
        pa.field("distance_m", pa.float64(), nullable=False),
        pa.field("direction_deg", pa.float64(), nullable=False),
        pa.field("model", pa.string(), nullable=False),
        pa.field("level", pa.string(), nullable=False),  # which RECORDINGS level column is compared
        pa.field("level_unit", pa.string(), nullable=False),
        pa.field("measured_db", pa.float64(), nullable=False),
        pa.field("source_db", pa.float64(), nullable=True),
        pa.field("source_from", pa.string(), nullable=True),  # session | profile
        pa.field("predicted_max_db", pa.float64(), nullable=True),
        pa.field("predicted_normalised", pa.float64(), nullable=True),
        pa.field("paper_linear_db", pa.float64(), nullable=True),
        pa.field("physical_db", pa.float64(), nullable=True),
        pa.field("error_linear_db", pa.float64(), nullable=True),
        pa.field("error_physical_db", pa.float64(), nullable=True),
        # the spectral way: the action's octave spectrum at 1 m + the model's predicted octave gains, dB(A)
        pa.field("spectral_db", pa.float64(), nullable=True),
        pa.field("error_spectral_db", pa.float64(), nullable=True),
        pa.field("error", pa.string(), nullable=True),  # why a row has no prediction
    ],
    metadata={"anavi.table": "recordings_comparison"},
)

# One row per coarse cell of a test scene's acoustic maps (the ``maps`` stage, ``maps/cells``): the cell
# and the panorama rendered there, encoded as in ``VIEWS`` (see ``anavi.maps.cells``).
MAP_CELLS = pa.schema(
    [
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("cell_index", pa.int32(), nullable=False),  # position in the scene's coarse cells
        pa.field("row", pa.int32(), nullable=False),  # navigability grid cell
        pa.field("col", pa.int32(), nullable=False),
        pa.field("x", pa.float64(), nullable=False),  # cell centre, m
        pa.field("y", pa.float64(), nullable=False),
        pa.field("floor_z", pa.float64(), nullable=False),
        pa.field("room_id", pa.int32(), nullable=False),  # -1: not inside a room
        pa.field("source_z", pa.float64(), nullable=False),  # robot noise source above this cell, m
        pa.field("listener_z", pa.float64(), nullable=False),  # a listener standing on this cell, m
        pa.field("camera_x", pa.float64(), nullable=False),  # the panorama's camera, m
        pa.field("camera_y", pa.float64(), nullable=False),
        pa.field("camera_z", pa.float64(), nullable=False),
        pa.field("pitch_deg", pa.float64(), nullable=False),
        pa.field("height_px", pa.int32(), nullable=False),
        pa.field("width_px", pa.int32(), nullable=False),
        pa.field("rgb_png", pa.binary(), nullable=False),
        pa.field("depth_f16", pa.binary(), nullable=False),
        pa.field("material_ids_i16", pa.binary(), nullable=False),
        pa.field("category_ids_i16", pa.binary(), nullable=False),
    ],
    metadata={"anavi.table": "map_cells"},
)

# Hive partition columns of each partitioned table, outermost first.
PARTITIONED: dict[str, tuple[str, ...]] = {
    "poses": ("split", "scene_id"),
    "rir": ("split", "scene_id"),
    "labels": ("split", "scene_id"),
    "views": ("split", "scene_id"),
    "map_cells": ("split", "scene_id"),
}

# One row per (held-out sample, model): the prediction next to the label and the sample's geometry.
PREDICTIONS = pa.schema(
    [
        pa.field("sample_id", pa.string(), nullable=False),
        pa.field("scene_id", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("pose_id", pa.string(), nullable=False),
        pa.field("model", pa.string(), nullable=False),  # run name (data/train/<model>)
        pa.field("network", pa.string(), nullable=False),  # pano, heuristic, ...
        pa.field("distance_m", pa.float64(), nullable=False),
        pa.field("direction_deg", pa.float64(), nullable=False),
        pa.field("line_of_sight", pa.bool_(), nullable=False),
        pa.field("same_room", pa.bool_(), nullable=False),
        pa.field("true_db", pa.float64(), nullable=False),  # label max_db
        pa.field("pred_db", pa.float64(), nullable=False),
        pa.field("error_db", pa.float64(), nullable=False),  # pred_db - true_db
    ],
    metadata={"anavi.table": "predictions"},
)


TABLES: dict[str, pa.Schema] = {
    "scenes": SCENES,
    "navigability": NAVIGABILITY,
    "poses": POSES,
    "rir": RIR,
    "views": VIEWS,
    "map_cells": MAP_CELLS,
    "recordings": RECORDINGS,
    "action_profiles": ACTION_PROFILES,
    "recordings_comparison": RECORDINGS_COMPARISON,
    "predictions": PREDICTIONS,
}


def table_name(schema: pa.Schema) -> str:
    """The ``anavi.table`` name stored in a schema's metadata."""
    return (schema.metadata or {}).get(b"anavi.table", b"?").decode()
