"""The manifest of real recordings: a CSV, one row per recording (columns in :mod:`anavi.schemas`).

A manifest without one of :data:`~anavi.schemas.MANIFEST_REQUIRED_COLUMNS` is refused as a whole
(:class:`ManifestError`, naming the column).  Everything else is checked row by row: a row that cannot be
used keeps its one-line ``error`` (naming the manifest line and the recording) and the other rows go on.

Conventions
    * Rows are named by their CSV line (the header is line 1) and ``recording_id`` (default: the file's stem).
    * ``file``, ``calibration_file`` and ``panorama`` are relative to the manifest's folder (the data folder)
      and must resolve inside it (symbolic links included); anything else is refused.
    * Compass frame: +x east, +y north; ``direction_deg`` is CCW from east, as ``direction_deg`` everywhere in
      anavi (east 0, north 90, west 180, south 270).  ``direction`` is degrees (``"90"``, ``"90deg"``) or a
      compass phrase: legs of an optional distance and compass words, e.g. ``1m-south-1m-east``, ``0.5m S``,
      ``2m north-west``, ``north-east``, or ``origin`` (the robot's own place).  With distances in the phrase the offset is their
      vector sum and ``distance_m`` may be left empty (if given it must agree within 5 cm + 5 %); without,
      ``distance_m`` gives the length.
    * ``mic_distance_m`` (optional column, m, a positive finite number): how far the source microphone is from
      the robot's sound on a ``source`` row (default :data:`DEFAULT_MIC_DISTANCE_M`, 1 m); the action profiles
      bring the take to 1 m by the free-field law.  Listener rows may leave it empty (null; unused there).
    * Booleans: yes/no, true/false, y/n, 1/0 (empty: unknown).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from anavi.recordings.audio import RecordingError
from anavi.schemas import MANIFEST_REQUIRED_COLUMNS, RECORDINGS_MANIFEST

__all__ = [
    "CALIBRATIONS",
    "DEFAULT_MIC_DISTANCE_M",
    "ROLES",
    "Manifest",
    "ManifestError",
    "ManifestRow",
    "inside",
    "parse_direction",
    "read_manifest",
]

ROLES = ("source", "listener")
CALIBRATIONS = ("tone", "offset", "none")
DEFAULT_MIC_DISTANCE_M = 1.0  # m, a source row's microphone distance when mic_distance_m is empty
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_COMPASS = {
    "n": (0.0, 1.0), "north": (0.0, 1.0), "s": (0.0, -1.0), "south": (0.0, -1.0),
    "e": (1.0, 0.0), "east": (1.0, 0.0), "w": (-1.0, 0.0), "west": (-1.0, 0.0),
    "ne": (1.0, 1.0), "northeast": (1.0, 1.0), "nw": (-1.0, 1.0), "northwest": (-1.0, 1.0),
    "se": (1.0, -1.0), "southeast": (1.0, -1.0), "sw": (-1.0, -1.0), "southwest": (-1.0, -1.0),
}
_WORDS = "|".join(sorted(_COMPASS, key=len, reverse=True))
_LEG_RE = re.compile(rf"(?:(\d+(?:\.\d*)?|\.\d+)\s*(?:m|metres?|meters?)?\s*[-_]?\s*)?({_WORDS})(?![a-z])")
_DEG_RE = re.compile(r"^([+-]?(?:\d+(?:\.\d*)?|\.\d+))\s*(?:deg|degrees?|°)?$")
_ORIGIN_RE = re.compile(r"^(?:(?:0+(?:\.0*)?|\.0+)\s*m?\s*[,;-]?\s*)?origin$|^(?:0+(?:\.0*)?|\.0+)\s*m$")
_TRUE, _FALSE = {"yes", "y", "true", "t", "1"}, {"no", "n", "false", "f", "0"}


class ManifestError(ValueError):
    """A manifest that cannot be read at all (missing file or column); names the file and the column."""


@dataclass(frozen=True)
class ManifestRow:
    """One parsed manifest row: the :data:`~anavi.schemas.RECORDINGS_MANIFEST` columns plus ``error``.

    ``error`` is None for a usable row, else one line naming the manifest line and the recording.
    Paths are as written in the manifest (relative to its folder).
    """

    line: int
    recording_id: str
    file: str
    session: str = ""
    role: str = ""
    robot: str = ""
    action: str = ""
    speed: str = ""
    take: int | None = None
    velocity_m_s: float | None = None
    distance_m: float | None = None
    mic_distance_m: float | None = None
    direction: str = ""
    direction_deg: float | None = None
    offset_x_m: float | None = None
    offset_y_m: float | None = None
    line_of_sight: bool | None = None
    outside_room: bool | None = None
    device: str = ""
    calibration: str = ""
    calibration_file: str | None = None
    calibration_level_db: float | None = None
    calibration_hz: float | None = None
    calibration_offset_db: float | None = None
    trim_start_s: float | None = None
    trim_end_s: float | None = None
    channel: str | None = None
    panorama: str | None = None
    panorama_rotation_deg: float | None = None
    notes: str | None = None
    synthetic: bool = False
    error: str | None = None

    @property
    def where(self) -> str:
        """How errors name this row: ``line N (recording_id)``."""
        return f"line {self.line} ({self.recording_id})"

    def columns(self) -> dict[str, Any]:
        """The row as RECORDINGS_MANIFEST columns (no ``error``)."""
        d = asdict(self)
        d.pop("error")
        return d


@dataclass(frozen=True)
class Manifest:
    """A read manifest.

    Attributes
    ----------
    path : the CSV file
    root : its folder: every path of the manifest is relative to it and must lie inside it
    rows : the rows, in file order (``error`` set on the unusable ones)
    columns : the header, as written
    """

    path: Path
    root: Path
    rows: tuple[ManifestRow, ...]
    columns: tuple[str, ...]


# ---------------------------------------------------------------------------------- directions
def parse_direction(text: str, distance_m: float | None = None) -> tuple[float | None, float, float, float]:
    """Direction and offset of a microphone from the robot.

    Parameters
    ----------
    text : degrees (``"270"``, ``"90deg"``), a compass phrase (``"1m-south-1m-east"``, ``"0.5m S"``,
        ``"north-east"``) or ``"origin"`` / ``"0m, origin"`` / empty (at the robot)
    distance_m : float or None, m, the manifest's distance (needed when the phrase has no distances)

    Returns
    -------
    direction_deg : float in [0, 360) CCW from east, or None at the origin
    offset_x_m, offset_y_m : float, m, east and north offset of the microphone
    distance_m : float, m, horizontal distance

    Raises
    ------
    ValueError
        Unparsable text, legs with and without distances mixed, a direction without any distance, a
        distance that disagrees with the phrase, or a non-zero distance at the origin.
    """
    s = " ".join(str(text).strip().lower().replace("_", " ").split())
    if distance_m is not None and (not math.isfinite(distance_m) or distance_m < 0):
        raise ValueError(f"distance_m must be a finite number >= 0, got {distance_m!r}")
    if s == "" or _ORIGIN_RE.match(s):
        if distance_m not in (None, 0.0):
            raise ValueError(f"direction {text!r} is the origin but distance_m is {distance_m:g}")
        return None, 0.0, 0.0, 0.0
    m = _DEG_RE.match(s)
    if m:
        deg = float(m.group(1)) % 360.0
        if distance_m is None:
            raise ValueError(f"direction {text!r} is in degrees: distance_m is needed")
        r = math.radians(deg)
        return deg, distance_m * math.cos(r), distance_m * math.sin(r), distance_m
    legs: list[tuple[float | None, list[tuple[float, float]]]] = []  # (distance, compass words) per leg
    pos = 0
    for lm in _LEG_RE.finditer(s):
        if s[pos:lm.start()].strip(" -,;&+") or (lm.start() == pos and pos and s[pos - 1].isalnum()):
            raise ValueError(f"unparsable direction {text!r} (degrees, a compass phrase like '1m-south-1m-east', "
                             "or 'origin')")
        unit = _COMPASS[lm.group(2)]
        if lm.group(1) is not None or not legs:
            legs.append((None if lm.group(1) is None else float(lm.group(1)), [unit]))
        else:
            legs[-1][1].append(unit)  # "2m north west": one leg of 2 m towards the north-west
        pos = lm.end()
    if not legs or s[pos:].strip(" -,;&+"):
        raise ValueError(f"unparsable direction {text!r} (degrees, a compass phrase like '1m-south-1m-east', "
                         "or 'origin')")
    with_d = [d is not None for d, _ in legs]
    if any(with_d) and not all(with_d):
        raise ValueError(f"direction {text!r} mixes legs with and without distances")

    def heading(units: list[tuple[float, float]]) -> tuple[float, float]:
        vx = sum(u[0] / math.hypot(*u) for u in units)
        vy = sum(u[1] / math.hypot(*u) for u in units)
        n = math.hypot(vx, vy)
        if n < 1e-9:
            raise ValueError(f"direction {text!r} has no net direction")
        return vx / n, vy / n

    if all(with_d):
        dx = sum(d * heading(u)[0] for d, u in legs)
        dy = sum(d * heading(u)[1] for d, u in legs)
        dist = math.hypot(dx, dy)
        if dist < 1e-9:
            raise ValueError(f"direction {text!r} adds up to the origin: write 'origin'")
        if distance_m is not None and abs(distance_m - dist) > 0.05 + 0.05 * dist:
            raise ValueError(f"direction {text!r} is {dist:.2f} m from the robot but distance_m is {distance_m:g}")
        deg = math.degrees(math.atan2(dy, dx)) % 360.0
        return deg, dx, dy, dist
    ux, uy = heading(legs[0][1])
    if distance_m is None:
        raise ValueError(f"direction {text!r} has no distance: give distance_m or distances in the phrase")
    deg = math.degrees(math.atan2(uy, ux)) % 360.0
    r = math.radians(deg)
    return deg, distance_m * math.cos(r), distance_m * math.sin(r), distance_m


# ---------------------------------------------------------------------------------------- paths
def inside(root: Path, rel: str, what: str, where: str) -> Path:
    """``root / rel`` resolved, or RecordingError when it lies outside ``root`` (links followed)."""
    if not rel:
        raise RecordingError(f"{where}: {what} is empty")
    root_r = root.resolve()
    path = (root / rel).resolve()
    if path != root_r and root_r not in path.parents:
        raise RecordingError(f"{where}: {what} {rel!r} lies outside the data folder {root}")
    return path


# --------------------------------------------------------------------------------------- values
def _float(raw: dict[str, str], key: str, where: str, *, minimum: float | None = None,
           positive: bool = False) -> float | None:
    v = raw.get(key, "").strip()
    if v == "":
        return None
    try:
        x = float(v)
    except ValueError:
        raise RecordingError(f"{where}: {key} {v!r} is not a number") from None
    if not math.isfinite(x):
        raise RecordingError(f"{where}: {key} {v!r} is not finite")
    if minimum is not None and x < minimum:
        raise RecordingError(f"{where}: {key} {x:g} must be >= {minimum:g}")
    if positive and x <= 0:
        raise RecordingError(f"{where}: {key} {x:g} must be > 0")
    return x


def _bool(raw: dict[str, str], key: str, where: str) -> bool | None:
    v = raw.get(key, "").strip().lower()
    if v == "":
        return None
    if v in _TRUE:
        return True
    if v in _FALSE:
        return False
    raise RecordingError(f"{where}: {key} {v!r} is not yes/no")


def _text(raw: dict[str, str], key: str, where: str, required: bool = False) -> str:
    v = raw.get(key, "").strip()
    if required and not v:
        raise RecordingError(f"{where}: {key} is empty")
    return v


def _parse_row(raw: dict[str, str], line: int, root: Path) -> ManifestRow:
    file = raw.get("file", "").strip()
    rid = raw.get("recording_id", "").strip() or (Path(file).stem if file else f"line{line}")
    # the raw text stays on the row even when a later check fails, so that error rows still say what they were
    row = ManifestRow(line=line, recording_id=rid, file=file,
                      synthetic=raw.get("synthetic", "").strip().lower() in _TRUE,
                      **{k: raw.get(k, "").strip() for k in ("session", "role", "robot", "action", "speed", "direction",
                                                             "device", "calibration")})
    where = row.where
    try:
        if not _ID_RE.match(rid):
            raise RecordingError(f"{where}: recording_id {rid!r} must be letters, digits, '_', '.', '-' "
                                 "(it names output files)")
        inside(root, file, "file", where)
        role = _text(raw, "role", where, True).lower()
        if role not in ROLES:
            raise RecordingError(f"{where}: role {role!r} must be one of {', '.join(ROLES)}")
        values: dict[str, Any] = {
            "session": _text(raw, "session", where, True), "role": role,
            "robot": _text(raw, "robot", where, True), "action": _text(raw, "action", where, True),
            "speed": _text(raw, "speed", where, True), "device": _text(raw, "device", where),
            "velocity_m_s": _float(raw, "velocity_m_s", where, minimum=0.0),
            "line_of_sight": _bool(raw, "line_of_sight", where), "outside_room": _bool(raw, "outside_room", where),
            "trim_start_s": _float(raw, "trim_start_s", where), "trim_end_s": _float(raw, "trim_end_s", where),
            "notes": _text(raw, "notes", where) or None, "synthetic": bool(_bool(raw, "synthetic", where)),
        }
        take = raw.get("take", "").strip()
        if take:
            try:
                values["take"] = int(take)
            except ValueError:
                raise RecordingError(f"{where}: take {take!r} is not an integer") from None
        direction = raw.get("direction", "").strip()
        dist = _float(raw, "distance_m", where, minimum=0.0)
        try:
            deg, dx, dy, dist = parse_direction(direction, dist)
        except ValueError as err:
            raise RecordingError(f"{where}: {err}") from None
        if role == "listener" and deg is None:
            raise RecordingError(f"{where}: a listener recording needs a direction and distance, not the origin")
        values.update(direction=direction, direction_deg=deg, offset_x_m=dx, offset_y_m=dy, distance_m=dist)
        mic = _float(raw, "mic_distance_m", where, positive=True)
        values["mic_distance_m"] = DEFAULT_MIC_DISTANCE_M if mic is None and role == "source" else mic
        cal = _text(raw, "calibration", where, True).lower()
        if cal not in CALIBRATIONS:
            raise RecordingError(f"{where}: calibration {cal!r} must be one of {', '.join(CALIBRATIONS)}")
        values["calibration"] = cal
        values["calibration_hz"] = _float(raw, "calibration_hz", where, positive=True)
        if cal == "tone":
            cfile = _text(raw, "calibration_file", where)
            if not cfile:
                raise RecordingError(f"{where}: calibration tone needs calibration_file")
            inside(root, cfile, "calibration_file", where)
            level = _float(raw, "calibration_level_db", where)
            if level is None:
                raise RecordingError(f"{where}: calibration tone needs calibration_level_db (e.g. 94)")
            values.update(calibration_file=cfile, calibration_level_db=level,
                          calibration_hz=values["calibration_hz"] or 1000.0)
        elif cal == "offset":
            off = _float(raw, "calibration_offset_db", where)
            if off is None:
                raise RecordingError(f"{where}: calibration offset needs calibration_offset_db")
            values["calibration_offset_db"] = off
        ch = raw.get("channel", "").strip().lower()
        if ch:
            if ch != "mean" and not ch.isdigit():
                raise RecordingError(f"{where}: channel {ch!r} must be 'mean' or a channel index")
            values["channel"] = ch
        pano = raw.get("panorama", "").strip()
        if pano:
            inside(root, pano, "panorama", where)
            values["panorama"] = pano
        values["panorama_rotation_deg"] = _float(raw, "panorama_rotation_deg", where)
        return replace(row, **values)
    except RecordingError as err:
        return replace(row, error=str(err))


def read_manifest(path: str | Path) -> Manifest:
    """Read and check a manifest CSV (UTF-8, comma-separated, header row; ``#`` lines are comments).

    Parameters
    ----------
    path : the CSV file; its folder is the data folder of every path it names

    Returns
    -------
    Manifest, every row parsed (unusable ones with ``error`` set; a repeated recording_id is an error of
    the later rows).

    Raises
    ------
    ManifestError
        Missing or unreadable file, no header, or a header without a required column (named).
    """
    path = Path(path)
    if not path.is_file():
        raise ManifestError(f"{path}: manifest not found")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        raise ManifestError(f"{path}: cannot read the manifest ({err})") from None
    lines = text.splitlines()
    numbered = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise ManifestError(f"{path}: the manifest is empty (no header row)")
    reader = csv.reader([ln for _, ln in numbered])
    try:
        table = list(reader)
    except csv.Error as err:
        raise ManifestError(f"{path}: not a readable CSV ({err})") from None
    header = tuple(h.strip() for h in table[0])
    missing = [c for c in MANIFEST_REQUIRED_COLUMNS if c not in header]
    if missing:
        raise ManifestError(f"{path}: missing column {missing[0]!r} (required: {', '.join(MANIFEST_REQUIRED_COLUMNS)})")
    known = set(RECORDINGS_MANIFEST.names) - {"line"}
    unknown = [c for c in header if c not in known]
    if unknown:
        raise ManifestError(f"{path}: unknown column {unknown[0]!r} (known: {', '.join(sorted(known))})")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ManifestError(f"{path}: column {dup[0]!r} appears twice")
    rows: list[ManifestRow] = []
    seen: dict[str, int] = {}
    root = path.parent
    for (line, _), cells in zip(numbered[1:], table[1:]):
        if len(cells) > len(header):
            rows.append(ManifestRow(line=line, recording_id=f"line{line}", file="",
                                    error=f"line {line}: {len(cells)} cells for {len(header)} columns"))
            continue
        raw = dict(zip(header, (c.strip() for c in cells)))
        row = _parse_row(raw, line, root)
        if row.recording_id in seen and row.error is None:
            row = replace(row, error=f"{row.where}: recording_id repeats line {seen[row.recording_id]}")
        seen.setdefault(row.recording_id, line)
        rows.append(row)
    return Manifest(path=path, root=root, rows=tuple(rows), columns=header)

