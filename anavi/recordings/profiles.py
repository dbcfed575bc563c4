"""Action profiles: the level at the robot of each robot action, over takes (what the planner reads).

One row per (robot, action, speed, level_unit) from the recordings of role ``source`` whose status is
``ok``: the arithmetic mean and sample standard deviation (ddof 1; NaN for a single take) of the takes'
``laeq_db``, ``lafmax_db`` and ``lzfmax_db`` (at the microphone, as recorded), the number of takes ``n`` and
the mean ``velocity_m_s`` of the takes that give one.  Calibrated (dB SPL) and uncalibrated (dBFS) takes are
never mixed: ``level_unit`` is part of the key.  Columns: :data:`anavi.schemas.ACTION_PROFILES`.

The action at 1 m in free field
    What another module needs to hear an action somewhere else (``L_A = 10 log10 sum_b 10^((L_A,src,b + G_b)/10)``
    with the room's octave gains ``G_b`` re free field at 1 m, :mod:`anavi.acoustics.transfer`) is its level at
    :data:`~anavi.acoustics.transfer.REFERENCE_DISTANCE_M` (1 m) in free field.  A take recorded with the
    microphone ``mic_distance_m`` from the robot (manifest column, default 1 m) is brought to 1 m by the
    free-field (inverse-distance) law: ``ref_1m_db = 20 log10(mic_distance_m / 1 m)`` is added to each of its
    levels (-12.04 dB for a take at 0.25 m).  Limitation: a close microphone also hears some of the room (and
    the robot is not a point source at 25 cm); the law treats all it hears as direct sound, so that a take in a
    live room reads a little high at 1 m.  The ``*_1m_*`` columns (``laeq_1m_db``, ``lafmax_1m_db``,
    ``band_lzeq_1m_db_<tag>``, ``band_laeq_1m_db_<tag>``) are energy means over the takes, each take first
    brought to 1 m: ``10 log10(mean_takes 10^((L + ref_1m_db) / 10))`` (a band: over the takes that have it).
    ``source_recording_id`` names the take whose trimmed audio a convolution uses (the first by recording_id);
    :func:`source_signal` gives its sound pressure at 1 m.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from anavi.acoustics.transfer import GAIN_BANDS_HZ, REFERENCE_DISTANCE_M, band_tag
from anavi.recordings.audio import RecordingError, read_audio
from anavi.recordings.levels import P_REF_PA
from anavi.recordings.manifest import DEFAULT_MIC_DISTANCE_M
from anavi.schemas import ACTION_PROFILES

__all__ = ["PROFILE_KEYS", "TRIMMED_DIR", "action_name", "action_profiles", "format_actions", "source_level",
           "source_signal"]

PROFILE_KEYS = ("robot", "action", "speed", "level_unit")
#: The folder of the recordings stage's output that holds ``<recording_id>.flac``, the trimmed segments.
TRIMMED_DIR = "trimmed"
_LEVELS = ("laeq_db", "lafmax_db", "lzfmax_db")
_TAGS = tuple(band_tag(fc) for fc in GAIN_BANDS_HZ)


def _sd(v: np.ndarray) -> float:
    return float(np.std(v, ddof=1)) if v.size > 1 else float("nan")


def _energy_mean_db(v: np.ndarray) -> float:
    """``10 log10(mean 10^(v/10))`` over the non-NaN values (``-inf`` counts as silence), dB; NaN if none."""
    v = np.asarray(v, dtype=np.float64)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    with np.errstate(divide="ignore"):
        return float(10.0 * np.log10(np.mean(10.0 ** (v / 10.0))))


def _column(g: pd.DataFrame, name: str, default: float = math.nan) -> np.ndarray:
    """(n,) float64 of a column of the group (missing column or nulls: ``default``)."""
    if name not in g:
        return np.full(len(g), default)
    v = pd.to_numeric(g[name], errors="coerce").to_numpy(dtype=np.float64)
    return np.where(np.isnan(v), default, v)


def action_name(row: dict[str, Any] | pd.Series) -> str:
    """``robot/action/speed`` of a profile row."""
    return f"{row['robot']}/{row['action']}/{row['speed']}"


def action_profiles(recordings: pd.DataFrame) -> pd.DataFrame:
    """Source level per robot action from a ``recordings`` table, at the microphone and at 1 m in free field.

    Parameters
    ----------
    recordings : DataFrame with the :data:`anavi.schemas.RECORDINGS` columns (extra rows of role
        ``listener`` or status ``error`` are ignored; a null ``mic_distance_m`` reads as 1 m, missing band
        columns as NaN)

    Returns
    -------
    DataFrame with exactly the :data:`anavi.schemas.ACTION_PROFILES` columns, sorted by robot, action, speed
    (empty when there is no usable source recording).  Levels in dB SPL (or dBFS, per ``level_unit``);
    ``mic_distance_m`` m (mean over takes); ``ref_1m_db`` dB (mean over takes of ``20 log10(mic_distance_m /
    1 m)``); the ``*_1m_*`` columns are energy means over the takes, each brought to 1 m by the free-field law
    (see the module docstring for the limitation).
    """
    cols = ACTION_PROFILES.names
    if recordings.empty:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})
    src = recordings[(recordings["role"] == "source") & (recordings["status"] == "ok")]
    rows = []
    for key, g in src.groupby(list(PROFILE_KEYS), sort=True):
        row: dict[str, Any] = dict(zip(PROFILE_KEYS, key))
        vel = g["velocity_m_s"].dropna().to_numpy(dtype=float)
        row["velocity_m_s"] = float(vel.mean()) if vel.size else None
        row["n"] = len(g)
        for k in _LEVELS:
            v = g[k].to_numpy(dtype=float)
            row[k] = float(v.mean())
            row[k.replace("_db", "_sd_db")] = _sd(v)
        row["sessions"] = ",".join(sorted(set(g["session"])))
        row["recording_ids"] = ",".join(g["recording_id"])
        dist = _column(g, "mic_distance_m", DEFAULT_MIC_DISTANCE_M)
        ref = 20.0 * np.log10(dist / REFERENCE_DISTANCE_M)  # (n,) dB per take
        row["mic_distance_m"] = float(dist.mean())
        row["ref_1m_db"] = float(ref.mean())
        row["laeq_1m_db"] = _energy_mean_db(g["laeq_db"].to_numpy(dtype=float) + ref)
        row["lafmax_1m_db"] = _energy_mean_db(g["lafmax_db"].to_numpy(dtype=float) + ref)
        for w in ("z", "a"):
            for t in _TAGS:
                row[f"band_l{w}eq_1m_db_{t}"] = _energy_mean_db(_column(g, f"band_l{w}eq_db_{t}") + ref)
        first = int(np.argmin(g["recording_id"].to_numpy(dtype=str)))
        row["source_recording_id"] = str(g["recording_id"].iloc[first])
        row["source_level_offset_db"] = float(_column(g, "level_offset_db")[first])
        row["source_mic_distance_m"] = float(dist[first])
        rows.append(row)
    if not rows:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})
    return pd.DataFrame(rows)[list(cols)]


def source_level(profiles: pd.DataFrame, robot: str, action: str, speed: str, level: str = "lafmax_db",
                 level_unit: str = "dB SPL") -> float | None:
    """The profile's mean ``level`` of one action (``laeq_db``, ``lafmax_db``, ``laeq_1m_db``, ...), or None."""
    m = profiles[(profiles["robot"] == robot) & (profiles["action"] == action) & (profiles["speed"] == speed)
                 & (profiles["level_unit"] == level_unit)]
    return None if m.empty else float(m[level].iloc[0])


def source_signal(profile_row: dict[str, Any] | pd.Series, recordings_dir: str | Path) -> tuple[np.ndarray, float]:
    """The sound pressure at 1 m in free field of an action's source take (what a room IR is convolved with).

    The take is ``source_recording_id``; its trimmed segment ``<recordings_dir>/trimmed/<id>.flac`` holds
    full-scale samples ``x`` (the ``recordings`` stage writes them uncalibrated), so that
    ``p = x * 20e-6 * 10^(source_level_offset_db / 20) * (source_mic_distance_m / 1 m)`` Pa: the calibrated
    pressure at the microphone brought to 1 m by the free-field law (a close microphone's share of the room
    is kept; see the module docstring).  ``levels(p, fs, 0, len(p) / fs, offset_db=20 log10(1 / 20e-6))``
    therefore reads the take's levels at 1 m (a single-take profile's ``laeq_1m_db``).

    Parameters
    ----------
    profile_row : one row of the :data:`anavi.schemas.ACTION_PROFILES` table (dict or Series)
    recordings_dir : the ``recordings`` stage's output folder (holding ``trimmed/``)

    Returns
    -------
    p : (N,) float64, Pa, the trimmed segment at 1 m
    sample_rate : float, Hz

    Raises
    ------
    RecordingError
        An uncalibrated profile (``level_unit`` dBFS: no pressure to give), or a missing or unreadable file
        (one line naming the action, the take and the file).
    """
    name = action_name(profile_row)
    rid = str(profile_row["source_recording_id"])
    if profile_row["level_unit"] != "dB SPL":
        raise RecordingError(f"action {name}: its takes are uncalibrated (level_unit {profile_row['level_unit']}): "
                             "no sound pressure at 1 m; calibrate them (manifest calibration tone or offset)")
    offset = float(profile_row["source_level_offset_db"])
    dist = float(profile_row["source_mic_distance_m"])
    if not (math.isfinite(offset) and math.isfinite(dist) and dist > 0):
        raise RecordingError(f"action {name}: take {rid} has no calibration offset or microphone distance "
                             f"(source_level_offset_db {offset}, source_mic_distance_m {dist})")
    path = Path(recordings_dir) / TRIMMED_DIR / f"{rid}.flac"
    if not path.is_file():
        raise RecordingError(f"action {name}: trimmed audio of take {rid} not found: {path} "
                             "(run the recordings stage)")
    audio = read_audio(path, "mean", where=f"action {name} (take {rid})")
    scale = P_REF_PA * 10.0 ** (offset / 20.0) * (dist / REFERENCE_DISTANCE_M)
    return audio.samples * scale, float(audio.sample_rate)


def format_actions(profiles: pd.DataFrame) -> str:
    """A fixed-width table of the actions at 1 m in free field, one row per action (for ``anavi actions``).

    Parameters
    ----------
    profiles : the :data:`anavi.schemas.ACTION_PROFILES` table

    Returns
    -------
    str, lines ending in ``\\n``: a title naming the units, a header, then per action ``robot/action/speed``,
    the number of takes, the unit (dB SPL, or dBFS for uncalibrated takes), ``laeq_1m_db`` and
    ``lafmax_1m_db`` (A-weighted) and the A-weighted octave spectrum ``band_laeq_1m_db_<tag>`` per band
    (63 Hz - 8 kHz; ``-`` where a band is missing), all at 1 m in free field, 0.1 dB.
    """
    heads = [f"{fc / 1000:g}k" if fc >= 1000 else f"{fc:g}" for fc in GAIN_BANDS_HZ]
    names = [action_name(r) for _, r in profiles.iterrows()]
    w = max([len("action"), *map(len, names)])

    def num(v: Any) -> str:
        try:
            x = float(v)
        except (TypeError, ValueError):
            return "-"
        return f"{x:.1f}" if math.isfinite(x) else "-"

    lines = [
        "Robot actions at 1 m in free field: A-weighted levels, dB(A) re 20 uPa (dBFS(A) where uncalibrated)",
        f"{'action':<{w}}  takes  unit    {'LAeq':>6} {'LAFmax':>6}  | octave band LAeq (Hz)",
        f"{'':<{w}}  {'':5}  {'':6}  {'':>6} {'':>6}  | " + " ".join(f"{h:>5}" for h in heads),
    ]
    for name, (_, r) in zip(names, profiles.iterrows()):
        bands = " ".join(f"{num(r.get(f'band_laeq_1m_db_{t}')):>5}" for t in _TAGS)
        lines.append(f"{name:<{w}}  {int(r['n']):>5}  {r['level_unit']!s:<6}  {num(r['laeq_1m_db']):>6} "
                     f"{num(r['lafmax_1m_db']):>6}  | {bands}")
    if profiles.empty:
        lines.append("(no action profiles: no usable source recordings)")
    return "\n".join(lines) + "\n"


#: the action profiles' file in the ``recordings`` stage's folder
PROFILES_PARQUET = "action_profiles.parquet"


def read_action_profiles(recordings_dir: str | Path) -> pd.DataFrame:
    """The ``recordings`` stage's action profiles (``recordings_dir/action_profiles.parquet``).

    Raises
    ------
    FileNotFoundError
        No such file (the message says to run the stage).
    ValueError
        A file that does not read as a table, or profiles without octave spectra (of an older stage).
    """
    path = Path(recordings_dir) / PROFILES_PARQUET
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no action profiles (run `anavi recordings`, or give --recordings DIR)")
    try:
        prof = pd.read_parquet(path)
    except Exception as err:  # noqa: BLE001 -- Arrow raises many types on bad files
        raise ValueError(f"{path}: cannot read action profiles ({type(err).__name__})") from None
    if "laeq_1m_db" not in prof.columns:
        raise ValueError(f"{path}: the profiles have no octave spectra (rerun `anavi recordings`)")
    return prof

