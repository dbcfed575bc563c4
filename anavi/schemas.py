"""Arrow schemas of every Parquet table anavi writes: the dataset contract.

Writers validate against these before writing and readers validate on read (``anavi.io``).  Tests
import them instead of re-declaring columns.  Bump :data:`SCHEMA_VERSION` whenever a column is added,
removed, renamed or changes type or meaning.

Every field carries its unit and a one-sentence meaning as Arrow field metadata (``b"unit"``,
``b"description"``, :func:`col`); the one writer (:mod:`anavi.io.parquet`) stores them in the files, so
``pyarrow.parquet.read_schema(f).field(name).metadata`` describes any column, ``anavi schema TABLE`` prints
them and ``docs/data.md`` is generated from them (``python -m anavi.schema_docs``).  Units: SI symbols
(m, s, Hz, m2, m/s, deg), ``dB`` (a level or level difference; its reference in the meaning), ``dB SPL``
(re 20 uPa), ``dBFS``, ``LUFS``; ``1`` for a dimensionless number, ``count`` for a count, ``-`` for
text, identifiers, flags and encoded bytes.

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

SCHEMA_VERSION = "3"

#: field metadata keys of the unit and the one-sentence meaning of a column
UNIT, DESCRIPTION = b"unit", b"description"
STR, F64, F32, I64, I32, I16, BOOL, BIN = (pa.string(), pa.float64(), pa.float32(), pa.int64(), pa.int32(),
                                           pa.int16(), pa.bool_(), pa.binary())


def col(name: str, type_: pa.DataType, unit: str, meaning: str, nullable: bool = False) -> pa.Field:
    """A field with its unit and one-sentence meaning as metadata (``{b"unit": ..., b"description": ...}``)."""
    if not unit or not meaning:
        raise ValueError(f"anavi/schemas.py: column {name!r} needs a unit and a meaning")
    return pa.field(name, type_, nullable=nullable, metadata={UNIT: unit.encode(), DESCRIPTION: meaning.encode()})


def unit_of(field: pa.Field) -> str:
    """The unit of a field (``""`` when it has none)."""
    return (field.metadata or {}).get(UNIT, b"").decode()


def meaning_of(field: pa.Field) -> str:
    """The one-sentence meaning of a field (``""`` when it has none)."""
    return (field.metadata or {}).get(DESCRIPTION, b"").decode()


def _xyz(prefix: str, what: str, nullable: bool = False) -> list[pa.Field]:
    return [col(f"{prefix}_{a}", F64, "m", f"{a} coordinate of {what} in the scene frame.", nullable) for a in "xyz"]


SCENE_ID = col("scene_id", STR, "-", "Scene identifier (home_0001, office_0003 or an imported mesh's id).")
SPLIT = col("split", STR, "-", "Dataset split of the scene: train, val or test (whole scenes are split).")
SAMPLE_ID = col("sample_id", STR, "-", "Robot/listener pair: {scene_id}-p{pose:05d}-l{listener:02d}.")
POSE_ID = col("pose_id", STR, "-", "Robot position: {scene_id}-p{pose:05d} (the panorama is rendered there).")
SOURCE = _xyz("source", "the robot's noise source")
LISTENER = _xyz("listener", "the listener's ear")
DISTANCE = col("distance_m", F64, "m", "Horizontal (floor-plane) distance robot -> listener.")
DIRECTION = col("direction_deg", F64, "deg", "Direction of the listener seen from the robot, [0, 360), "
                "counter-clockwise from the scene's +x axis.")
LOS = col("line_of_sight", BOOL, "-", "True when no mesh triangle lies on the segment robot source -> listener.")
SAME_ROOM = col("same_room", BOOL, "-", "True when robot and listener stand in the same room.")
GEODESIC = col("geodesic_m", F64, "m", "Shortest 8-connected path over navigable grid cells robot -> listener.")

SCENES = pa.schema(
    [
        SCENE_ID, SPLIT,
        col("origin", STR, "-", "How the scene was made: procedural or imported."),
        col("kind", STR, "-", "Kind of scene: home, office or imported."),
        col("mesh_path", STR, "-", "Triangle mesh of the scene, relative to the scenes folder."),
        col("mesh_sha256", STR, "-", "SHA-256 of the mesh file (the IRs record it to tie them to the mesh)."),
        col("layout_path", STR, "-", "Room layout of the scene (JSON), relative to the scenes folder."),
        col("generator_version", STR, "-", "Version of the procedural generator (or importer) that made it."),
        col("seed", I64, "1", "Random seed of the procedural generator; -1 for an imported mesh."),
        col("source_file", STR, "-", "The imported mesh file as given; null for procedural scenes.", True),
        col("n_vertices", I64, "count", "Vertices of the mesh."),
        col("n_faces", I64, "count", "Triangles of the mesh."),
        col("floor_area_m2", F64, "m2", "Floor area of the rooms."),
        col("n_rooms", I32, "count", "Rooms of the layout."),
        col("ceiling_height_m", F64, "m", "Ceiling height above the floor; null when it varies or is unknown.",
            True),
        *(col(f"bbox_{e}_{a}", F64, "m", f"{e.capitalize()}imum {a} of the mesh's axis-aligned bounding box.")
          for e in ("min", "max") for a in "xyz"),
        col("materials", STR, "-", "Comma-separated acoustic material names the mesh's faces use."),
    ],
    metadata={"anavi.table": "scenes"},
)

NAVIGABILITY = pa.schema(
    [
        SCENE_ID, SPLIT,
        col("grid_path", STR, "-", "Navigability grid (NPZ), relative to the poses folder."),
        col("preview_path", STR, "-", "Picture of the grid and the sampled poses (PNG), relative to the poses folder."),
        col("cell_size_m", F64, "m", "Side of a square grid cell."),
        col("origin_x", F64, "m", "x of the centre of grid cell (0, 0)."),
        col("origin_y", F64, "m", "y of the centre of grid cell (0, 0)."),
        col("n_rows", I32, "count", "Grid cells along y."),
        col("n_cols", I32, "count", "Grid cells along x."),
        col("n_floor_cells", I64, "count", "Cells with a floor under them."),
        col("n_navigable_cells", I64, "count", "Floor cells a robot can stand on (clear of obstacles and walls)."),
        col("navigable_area_m2", F64, "m2", "n_navigable_cells times the cell area."),
        col("n_components", I32, "count", "Connected (8-neighbour) components of the navigable cells."),
        col("largest_component_m2", F64, "m2", "Area of the largest connected navigable component."),
        col("n_samples", I64, "count", "Robot/listener pairs sampled in the scene (rows of the poses table)."),
    ],
    metadata={"anavi.table": "navigability"},
)

POSES = pa.schema(
    [
        SAMPLE_ID, SCENE_ID, SPLIT, POSE_ID,
        col("centre_index", I32, "1", "Which of the n_centres sampling circle centres the robot was drawn around."),
        *SOURCE, *LISTENER,
        col("camera_z", F64, "m", "Height of the robot's panorama camera in the scene frame."),
        col("source_floor_z", F64, "m", "Floor height under the robot."),
        col("listener_floor_z", F64, "m", "Floor height under the listener."),
        col("source_row", I32, "1", "Navigability grid row (along y) of the robot's cell."),
        col("source_col", I32, "1", "Navigability grid column (along x) of the robot's cell."),
        col("listener_row", I32, "1", "Navigability grid row of the listener's cell."),
        col("listener_col", I32, "1", "Navigability grid column of the listener's cell."),
        col("component_id", I32, "1", "Connected navigable component holding both robot and listener."),
        DISTANCE, DIRECTION,
        col("height_diff_m", F64, "m", "listener_z - source_z."),
        GEODESIC, LOS,
        col("source_room_id", I32, "1", "Room of the robot in the layout; -1 when not inside a room."),
        col("listener_room_id", I32, "1", "Room of the listener in the layout; -1 when not inside a room."),
        SAME_ROOM,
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
        SAMPLE_ID, SCENE_ID, SPLIT, POSE_ID,
        col("call", I16, "1", "Successive engine call on one simulation context, from 0 (a new ray draw each)."),
        col("purpose", STR, "-", "label (a training label's call), noise or calibration (label-quality checks)."),
        col("fidelity", STR, "-", "Name in rir.fidelities of the engine settings used."),
        col("rays", I32, "count", "Indirect rays traced (pyroomacoustics: n_rays)."),
        col("ray_depth", I32, "count", "Indirect ray depth in bounces (0: not applicable to the engine)."),
        *SOURCE, *LISTENER,
        col("sample_rate", I32, "Hz", "Sample rate of the IR."),
        col("ir_length", I32, "count", "Samples of the IR as simulated, before trimming."),
        col("ir_scale", F32, "1", "Peak |IR| in engine units: IR = ir_pcm * ir_scale / 32767 (0: a silent IR)."),
        col("ir_pcm", pa.list_(I16), "1", "IR trimmed after its last sample above rir.trim_floor_db re its peak, "
            "as 16-bit PCM of the peak."),
        col("engine", STR, "-", "Acoustic simulator: rlr or pyroomacoustics."),
        col("engine_settings_hash", STR, "-", "Hash of the engine settings (keys the free-field reference)."),
        col("material_hash", STR, "-", "Hash of the acoustic materials assigned to the mesh's faces."),
        col("mesh_sha256", STR, "-", "SHA-256 of the scene mesh simulated."),
    ],
    metadata={"anavi.table": "rir"},
)

#: path types of a pair (labels ``path_type``; the strata of the rir checks)
PATH_TYPES = ("line_of_sight", "same_room", "other_room")

LABEL_GEOMETRY = [
    col("sample_id", STR, "-", "Robot/listener pair: the poses table's sample_id, or {sample_id}-swap for its "
        "reciprocal copy."),
    SCENE_ID, SPLIT,
    col("pose_id", STR, "-", "Robot position (its panorama); {sample_id}-swap when robot and listener are swapped."),
    col("swapped", BOOL, "-", "True when robot and listener are exchanged (the same IRs by reciprocity)."),
    col("n_calls", I16, "count", "Engine calls (IR realisations) the row's values are the mean of."),
    col("fidelity", STR, "-", "Name in rir.fidelities of the engine settings the IRs were made with."),
    col("rays", I32, "count", "Indirect rays per engine call."),
    *SOURCE, *LISTENER, DISTANCE, DIRECTION,
    col("line_of_sight", BOOL, "-", "No mesh triangle on the robot -> listener segment (symmetric: also for swaps)."),
    SAME_ROOM, GEODESIC,
    col("path_type", STR, "-", "line_of_sight, same_room (no line of sight) or other_room."),
    col("bias_correction_db", F64, "dB", "Correction of the cheap fidelity's bias for this path type, added to "
        "max_db (0: none)."),
]

_LABEL_MEAN = ", mean over the row's calls"
#: unit and meaning of each fixed acoustic-parameter key of ``anavi.acoustics.labels`` (all float64)
LABEL_PARAMETERS: dict[str, tuple[str, str]] = {
    "max_db": ("dB", ("The paper's label: 10 log10(max over frequency of |FFT(ir)|^2 / (rho c), clipped to "
                      "labels.intensity_clip) + 120 on the raw engine IR, mean over the calls plus "
                      "bias_correction_db (0 .. 128 dB by default; the 0 Hz bin, the squared sum of the IR, often "
                      "sets it).")),
    "y": ("1", "Training target: max_db / labels.db_norm (128) clamped to [0, 1]."),
    "max_db_freq_hz": ("Hz", "Frequency of the FFT bin that sets max_db (0: the 0 Hz bin)" + _LABEL_MEAN + "."),
    "audible_max_db": ("dB", "max_db over the FFT bins within labels.audible_band_hz (20 Hz - 20 kHz) only, same "
                       "clip and reference, without bias correction" + _LABEL_MEAN + "."),
    "audible_y": ("1", "audible_max_db / labels.db_norm clamped to [0, 1]."),
    "audible_max_db_freq_hz": ("Hz", "Frequency of the FFT bin that sets audible_max_db" + _LABEL_MEAN + "."),
    "energy_db": ("dB", "Total energy of the IR, 10 log10(sum of its squared samples / (rho c)) + 120 unclipped, on "
                  "max_db's scale (by Parseval the mean of |FFT|^2 over all bins)" + _LABEL_MEAN + "."),
    "a_weighted_db": ("dB", "energy_db of the IR heard through the IEC 61672 A-weighting (applied on its FFT "
                      "bins)" + _LABEL_MEAN + "."),
    "t30_s": ("s", "Reverberation time T30: -60 dB over the slope of the least-squares line through the "
              "Schroeder energy decay curve from -5 to -35 dB (ISO 3382-1); NaN when the IR does not show that "
              "decay, with the reason in decay_status" + _LABEL_MEAN + "."),
    "t20_s": ("s", "Reverberation time T20: as t30_s over -5 to -25 dB of the decay curve; NaN with the reason "
              "in decay_status" + _LABEL_MEAN + "."),
    "edt_s": ("s", "Early decay time: as t30_s over 0 to -10 dB of the decay curve; NaN with the reason in "
              "decay_status" + _LABEL_MEAN + "."),
    "c50_db": ("dB", "Clarity C50: 10 log10 of the energy in the first labels.c50_ms (50 ms) after the onset "
               "over the energy after them; +inf when nothing arrives later" + _LABEL_MEAN + "."),
    "drr_db": ("dB", "Direct-to-reverberant ratio: 10 log10 of the energy within labels.direct_window_ms "
               "(2.5 ms) of the direct-sound peak over the energy after that window" + _LABEL_MEAN + "."),
    "onset_s": ("s", "Time of the IR's onset (first sample at -20 dB of its peak) from its first sample"
                + _LABEL_MEAN + "."),
}
#: unit and meaning (``{fc}``: the band's centre frequency, Hz) of the per-band keys, by prefix
LABEL_BAND_PARAMETERS: dict[str, tuple[str, str]] = {
    "band_energy_db_": ("dB", "Energy of the IR in the octave band around {fc} Hz (FFT bins in [fc / sqrt 2, "
                        "fc sqrt 2)), energy_db's reference; NaN above Nyquist" + _LABEL_MEAN + "."),
    "band_t30_s_": ("s", "T30 in the octave band around {fc} Hz (zero-phase Butterworth band-pass, then "
                    "t30_s's rules); NaN with the reason in decay_status" + _LABEL_MEAN + "."),
    "gain_db_": ("dB", "Gain of the octave band around {fc} Hz: the IR's band energy over that of the engine's "
                 "free-field IR at 1 m (what a gain head learns); NaN without a reference" + _LABEL_MEAN + "."),
}


def label_parameter_field(key: str) -> pa.Field:
    """The float64 field of one acoustic-parameter key of :func:`anavi.acoustics.labels.parameter_keys`.

    Raises
    ------
    ValueError
        For a key this contract does not describe (the message names it).
    """
    if key in LABEL_PARAMETERS:
        return col(key, F64, *LABEL_PARAMETERS[key])
    for prefix, (unit, meaning) in LABEL_BAND_PARAMETERS.items():
        if key.startswith(prefix):
            return col(key, F64, unit, meaning.format(fc=key.removeprefix(prefix).replace("p", ".")))
    raise ValueError(f"anavi/schemas.py: labels column {key!r} has no unit and meaning (add it to LABEL_PARAMETERS)")


def labels_schema(parameter_keys: tuple[str, ...]) -> pa.Schema:
    """The ``labels`` table for a list of acoustic-parameter keys (see ``anavi.acoustics.labels``).

    Every parameter is the mean over the sample's calls (``max_db`` as the mean of per-call labels
    in dB, plus ``bias_correction_db``); ``max_db_raw`` is that mean before the correction and
    ``max_db_call_sd`` the calls' standard deviation (NaN for one call).  ``y`` and ``audible_y`` are
    the training targets (``max_db / db_norm``, clamped to [0, 1]); ``decay_status`` says why a decay
    time is NaN.
    """
    fields = list(LABEL_GEOMETRY)
    fields += [label_parameter_field(k) for k in parameter_keys]
    fields += [
        col("max_db_raw", F64, "dB", "max_db before bias_correction_db: the mean of the calls' labels."),
        col("max_db_call_sd", F64, "dB", "Standard deviation (ddof 1) of the calls' max_db; NaN for one call."),
        col("decay_status", STR, "-", "ok when every decay time (t30_s, t20_s, edt_s, band_t30_s_*) is defined, "
            "else '<column>:<reason>' of each NaN one, ';'-separated; reasons: no_decay, too_short_decay_range, "
            "too_few_samples, exceeds_ir_length, above_nyquist (anavi.acoustics.decay)."),
    ]
    return pa.schema(fields, metadata={"anavi.table": "labels"})


def _panorama(what: str) -> list[pa.Field]:
    return [
        *_xyz("camera", f"the camera of the {what}"),
        col("pitch_deg", F64, "deg", "Camera pitch (0: horizontal, unless randomised)."),
        col("height_px", I32, "count", "Panorama height H in pixels."),
        col("width_px", I32, "count", "Panorama width in pixels: 4 x the width W of one 90-degree view."),
        col("rgb_png", BIN, "-", "(H, 4W, 3) uint8 RGB panorama as PNG bytes."),
        col("depth_f16", BIN, "-", "(H, 4W) float16 little-endian depth along the ray in metres; inf: no hit."),
        col("material_ids_i16", BIN, "-", "(H, 4W) int16 little-endian acoustic material id per pixel; -1: no hit."),
        col("category_ids_i16", BIN, "-", "(H, 4W) int16 little-endian mpcat40 category id per pixel; -1: no hit."),
    ]


# One row per robot position (pose): the panorama the robot sees there.
# Panorama column u (0 .. 4W-1) looks at azimuth ``yaw_left_deg - (pinhole angle of u)``, i.e. left to
# right is clockwise seen from above; see ``anavi.vision`` for the exact pinhole mapping.
VIEWS = pa.schema(
    [SCENE_ID, SPLIT, col("pose_id", STR, "-", "Robot position the panorama is rendered at (poses pose_id)."),
     *_panorama("robot's panorama")],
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
        col("line", I32, "1", "Line of the manifest CSV the row comes from (header = line 1)."),
        col("recording_id", STR, "-", "Unique name of the recording (default: the audio file's stem)."),
        col("file", STR, "-", "Audio file (WAV/FLAC/OGG), relative to the manifest's folder."),
        col("session", STR, "-", "Recording session the take belongs to."),
        col("role", STR, "-", "source (microphone at the robot) or listener (microphone where a person is)."),
        col("robot", STR, "-", "Robot that makes the noise."),
        col("action", STR, "-", "What the robot does (e.g. drive, vacuum)."),
        col("speed", STR, "-", "Speed label of the action: slow, normal, fast or any label."),
        col("take", I32, "1", "Take number within session, robot, action and speed.", True),
        col("velocity_m_s", F64, "m/s", "Robot velocity during the take.", True),
        col("distance_m", F64, "m", "Horizontal distance robot -> microphone.", True),
        col("mic_distance_m", F64, "m", "Source rows: 3-D distance of the microphone from the robot's sound "
            "(default 1; the action profiles bring the take to 1 m by the free-field law); null if unused.", True),
        col("direction", STR, "-", "Direction of the microphone from the robot as written in the manifest."),
        col("direction_deg", F64, "deg", "That direction in [0, 360), counter-clockwise from east; null at the "
            "origin.", True),
        col("offset_x_m", F64, "m", "Microphone - robot position, east.", True),
        col("offset_y_m", F64, "m", "Microphone - robot position, north.", True),
        col("line_of_sight", BOOL, "-", "True when the microphone sees the robot.", True),
        col("outside_room", BOOL, "-", "True when the microphone is outside the robot's room.", True),
        col("device", STR, "-", "Recording device."),
        col("calibration", STR, "-", "tone (a calibrator recording), offset (a known dB SPL - dBFS) or none."),
        col("calibration_file", STR, "-", "Calibrator tone recording, relative to the manifest's folder.", True),
        col("calibration_level_db", F64, "dB SPL", "Level of the calibrator tone.", True),
        col("calibration_hz", F64, "Hz", "Nominal frequency of the calibrator tone.", True),
        col("calibration_offset_db", F64, "dB", "dB SPL - dBFS of the device (calibration offset).", True),
        col("trim_start_s", F64, "s", "Requested start of the action in the file.", True),
        col("trim_end_s", F64, "s", "Requested end of the action in the file.", True),
        col("channel", STR, "-", "Channel to analyse: mean or a channel index; null: the params default.", True),
        col("panorama", STR, "-", "RGB panorama at the robot (anavi convention), relative to the manifest's "
            "folder.", True),
        col("panorama_rotation_deg", F64, "deg", "Rotation of the panorama frame counter-clockwise from the "
            "compass frame.", True),
        col("notes", STR, "-", "Free text.", True),
        col("synthetic", BOOL, "-", "True for recordings made up rather than measured (e.g. the demo session)."),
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
_LEVEL = " of the trimmed segment, in level_unit (dB SPL or dBFS)."
RECORDING_LEVELS: dict[str, tuple[str, str]] = {
    "laeq_db": ("dB", "A-weighted equivalent (energy mean) level" + _LEVEL),
    "lceq_db": ("dB", "C-weighted equivalent level" + _LEVEL),
    "lzeq_db": ("dB", "Unweighted (Z) equivalent level" + _LEVEL),
    "lafmax_db": ("dB", "Maximum A-weighted fast (125 ms) time-weighted level" + _LEVEL),
    "lcfmax_db": ("dB", "Maximum C-weighted fast time-weighted level" + _LEVEL),
    "lzfmax_db": ("dB", "Maximum unweighted fast time-weighted level" + _LEVEL),
    "lcpeak_db": ("dB", "C-weighted peak level (largest |sample|)" + _LEVEL),
    "lzpeak_db": ("dB", "Unweighted peak level (largest |sample|)" + _LEVEL),
    "fft_max_db": ("dB", ("The paper's label formula on the trimmed digital samples (10 log10(clip(max |FFT|^2 "
                          "/ (rho c))) + 120), uncalibrated as in the paper.")),
    "fft_max_db_unclipped": ("dB", "fft_max_db without the clip."),
    "loudness_lufs": ("LUFS", "ITU-R BS.1770 integrated loudness of the trimmed samples, re full scale."),
}
RECORDING_LEVEL_KEYS: tuple[str, ...] = tuple(RECORDING_LEVELS)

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
_WEIGHTING = {"z": "Unweighted", "a": "A-weighted"}


def _band_level(key: str, where: str) -> pa.Field:
    w, tag = key[len("band_l")], key.rsplit("_", 1)[1]
    return col(key, F64, "dB", f"{_WEIGHTING[w]} equivalent level in the octave band around {tag} Hz {where}; "
               "NaN above Nyquist.", True)


RECORDINGS = pa.schema(
    # the manifest's columns, except its requested trim bounds: trim_start_s / trim_end_s below are the
    # bounds used (the requested ones when trim_method is manifest)
    [f for f in RECORDINGS_MANIFEST if f.name not in ("trim_start_s", "trim_end_s")]
    + [
        col("status", STR, "-", "ok, or error when the row could not be processed."),
        col("error", STR, "-", "One-line reason of an error row, naming the manifest line.", True),
        col("flags", STR, "-", "';'-separated warnings: clipped, uncalibrated, whole_file."),
        col("sample_rate", I32, "Hz", "Sample rate of the audio file.", True),
        col("n_channels", I32, "count", "Channels of the audio file.", True),
        col("duration_s", F64, "s", "Length of the audio file.", True),
        col("peak_dbfs", F64, "dBFS", "Peak |sample| of the whole file, all channels.", True),
        col("clipped_fraction", F64, "1", "Fraction of samples at the clip level, all channels.", True),
        col("trim_method", STR, "-", "How the action was found: manifest, markers, energy or whole.", True),
        col("trim_start_s", F64, "s", "Start of the trimmed segment used.", True),
        col("trim_end_s", F64, "s", "End of the trimmed segment used.", True),
        col("marker_start_s", F64, "s", "End of the spoken Action marker (trim method markers only).", True),
        col("marker_end_s", F64, "s", "Start of the spoken Cut marker (trim method markers only).", True),
        col("calibrated", BOOL, "-", "True when the levels are dB SPL.", True),
        col("level_unit", STR, "-", "Unit of the levels: dB SPL or dBFS.", True),
        col("level_offset_db", F64, "dB", "level = dBFS + this (0 when uncalibrated).", True),
    ]
    + [col(k, F64, *RECORDING_LEVELS[k], nullable=True) for k in RECORDING_LEVEL_KEYS]
    + [_band_level(k, "of the trimmed segment, in level_unit") for k in RECORDING_BAND_KEYS]
    + [
        col("trimmed_path", STR, "-", "The trimmed segment's full-scale samples as read (FLAC), relative to the "
            "recordings folder.", True),
        col("picture_path", STR, "-", "Picture of the waveform and trim (PNG), relative to the recordings folder.",
            True),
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
_AT_MIC = ", arithmetic mean over the takes at their microphone, in level_unit."
_SD = "Sample standard deviation (ddof 1) over the takes of "

ACTION_PROFILES = pa.schema(
    [
        col("robot", STR, "-", "Robot that makes the noise."),
        col("action", STR, "-", "What the robot does."),
        col("speed", STR, "-", "Speed label of the action."),
        col("velocity_m_s", F64, "m/s", "Mean velocity of the takes that give one.", True),
        col("level_unit", STR, "-", "Unit of the levels: dB SPL or dBFS."),
        col("n", I32, "count", "Takes (source recordings) of the action."),
        col("laeq_db", F64, "dB", "LAeq" + _AT_MIC),
        col("laeq_sd_db", F64, "dB", _SD + "laeq_db; NaN for one take."),
        col("lafmax_db", F64, "dB", "LAFmax" + _AT_MIC),
        col("lafmax_sd_db", F64, "dB", _SD + "lafmax_db; NaN for one take."),
        col("lzfmax_db", F64, "dB", "LZFmax" + _AT_MIC),
        col("lzfmax_sd_db", F64, "dB", _SD + "lzfmax_db; NaN for one take."),
        col("sessions", STR, "-", "','-separated sessions of the takes."),
        col("recording_ids", STR, "-", "','-separated recording ids of the takes."),
        col("mic_distance_m", F64, "m", "Mean microphone distance of the takes."),
        col("ref_1m_db", F64, "dB", "Mean over the takes of 20 log10(mic_distance_m / 1 m), the free-field "
            "correction to 1 m."),
        col("laeq_1m_db", F64, "dB", "LAeq at 1 m in free field, energy mean over the takes, in level_unit."),
        col("lafmax_1m_db", F64, "dB", "LAFmax at 1 m in free field, energy mean over the takes, in level_unit."),
    ]
    + [_band_level(k, "at 1 m in free field, energy mean over the takes, in level_unit")
       for k in ACTION_PROFILE_BAND_KEYS]
    + [
        col("source_recording_id", STR, "-", "The take whose trimmed audio a convolution uses (first by id)."),
        col("source_level_offset_db", F64, "dB", "That take's dB SPL - dBFS (0: dBFS)."),
        col("source_mic_distance_m", F64, "m", "That take's microphone distance."),
    ],
    metadata={"anavi.table": "action_profiles"},
)

# Measured vs predicted listener level (listener recordings with a panorama), as the paper's real-world
# table: paper_linear_db = predicted_max_db / 128 x source_db (the paper's linear approximation);
# physical_db = source_db + predicted_max_db - 120 (the label is the level of a 120 dB impulse).
# Errors are measured - predicted, as in the paper.
RECORDINGS_COMPARISON = pa.schema(
    [
        col("recording_id", STR, "-", "Listener recording compared."),
        col("session", STR, "-", "Its recording session."),
        col("robot", STR, "-", "Robot that makes the noise."),
        col("action", STR, "-", "What the robot does."),
        col("speed", STR, "-", "Speed label of the action."),
        col("direction", STR, "-", "Direction of the microphone from the robot as written in the manifest."),
        col("distance_m", F64, "m", "Horizontal distance robot -> microphone."),
        col("direction_deg", F64, "deg", "Direction of the microphone from the robot, [0, 360) counter-clockwise "
            "from east."),
        col("model", STR, "-", "Trained model (data/train/<model>) that predicts."),
        col("level", STR, "-", "Which recordings level column is compared (e.g. laeq_db)."),
        col("level_unit", STR, "-", "Unit of the levels: dB SPL or dBFS."),
        col("measured_db", F64, "dB", "The listener recording's level."),
        col("source_db", F64, "dB", "The action's level at the robot (same session, else its profile).", True),
        col("source_from", STR, "-", "Where source_db comes from: session or profile.", True),
        col("predicted_max_db", F64, "dB", "The model's predicted max_db label for the pair.", True),
        col("predicted_normalised", F64, "1", "predicted_max_db / 128.", True),
        col("paper_linear_db", F64, "dB", "The paper's linear approximation predicted_max_db / 128 x source_db.",
            True),
        col("physical_db", F64, "dB", "source_db + predicted_max_db - 120 (the label is the level of a 120 dB "
            "impulse).", True),
        col("error_linear_db", F64, "dB", "measured_db - paper_linear_db.", True),
        col("error_physical_db", F64, "dB", "measured_db - physical_db.", True),
        col("spectral_db", F64, "dB", "The action's octave spectrum at 1 m plus the model's predicted octave "
            "gains, summed to dB(A).", True),
        col("error_spectral_db", F64, "dB", "measured_db - spectral_db.", True),
        col("error", STR, "-", "Why the row has no prediction.", True),
    ],
    metadata={"anavi.table": "recordings_comparison"},
)

# One row per coarse cell of a test scene's acoustic maps (the ``maps`` stage, ``maps/cells``): the cell
# and the panorama rendered there, encoded as in ``VIEWS`` (see ``anavi.maps.cells``).
MAP_CELLS = pa.schema(
    [
        SCENE_ID, SPLIT,
        col("cell_index", I32, "1", "Position of the cell in the scene's coarse cells."),
        col("row", I32, "1", "Navigability grid row of the cell."),
        col("col", I32, "1", "Navigability grid column of the cell."),
        col("x", F64, "m", "x of the cell centre."),
        col("y", F64, "m", "y of the cell centre."),
        col("floor_z", F64, "m", "Floor height of the cell."),
        col("room_id", I32, "1", "Room of the cell in the layout; -1 when not inside a room."),
        col("source_z", F64, "m", "Height of the robot's noise source above this cell."),
        col("listener_z", F64, "m", "Height of a listener standing on this cell."),
        *_panorama("panorama rendered at the cell"),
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
        SAMPLE_ID, SCENE_ID, SPLIT, POSE_ID,
        col("model", STR, "-", "Run name of the trained model (data/train/<model>)."),
        col("network", STR, "-", "Network kind of the model: pano, heuristic, ..."),
        DISTANCE, DIRECTION, LOS, SAME_ROOM,
        col("true_db", F64, "dB", "The sample's label max_db."),
        col("pred_db", F64, "dB", "The model's predicted max_db."),
        col("error_db", F64, "dB", "pred_db - true_db."),
    ],
    metadata={"anavi.table": "predictions"},
)

# One row per (test pair, recorded action, model) of the evaluate stage (``evaluate/listener.parquet``): the
# action's dB(A) at the listener, exactly (the calibrated take convolved with the pair's IRs) and predicted
# (the take's octave levels + the model's gains; model octave_shortcut: the simulated gains); see
# ``anavi.evaluation.listener``.
LISTENER = pa.schema(
    [
        col("sample_id", STR, "-", "Test pair (reciprocal copies are not pairs of their own)."),
        SCENE_ID,
        col("action", STR, "-", "Recorded robot action: robot/action/speed."),
        col("model", STR, "-", "Trained model, or octave_shortcut (the simulator's own octave gains)."),
        col("true_laeq_db", F64, "dB SPL", "A-weighted LAeq at the listener of the take convolved with the IRs."),
        col("true_lafmax_db", F64, "dB SPL", "A-weighted LAFmax at the listener of the take convolved with the IRs."),
        col("pred_laeq_db", F64, "dB SPL", "LAeq from the take's A-weighted octave levels plus the predicted gains."),
        col("pred_lafmax_db", F64, "dB SPL", "The take's LAFmax plus the predicted change of LAeq."),
    ],
    metadata={"anavi.table": "listener"},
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
    "listener": LISTENER,
}


def table_name(schema: pa.Schema) -> str:
    """The ``anavi.table`` name stored in a schema's metadata."""
    return (schema.metadata or {}).get(b"anavi.table", b"?").decode()
