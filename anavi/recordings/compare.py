"""Measured listener levels next to a model's prediction: the paper's real-world table.

For every listener recording with a panorama (status ``ok``), a ``predictor(panorama_rgb, direction_deg,
distance_m)`` gives the max dB of the IR from the robot to the listener (the ANP label: the level of a
120 dB impulse at the robot).  With ``source_db`` the level of the same robot action at the robot:

* the paper's linear approximation (appendix, "multiplying the normalized max dB output with the estimated
  max decibels at the origin"): ``paper_linear_db = predicted_max_db / 128 x source_db``
  (:func:`paper_linear_db`; e.g. 0.68 x 76 = 51.68 dB);
* the physically consistent one, the label being a gain re 120 dB: ``physical_db = source_db +
  predicted_max_db - 120`` (:func:`physical_db`);
* the spectral one (``spectral_db``, dB(A); for the A-weighted levels ``laeq_db`` and ``lafmax_db``): the action
  profile's A-weighted octave levels at 1 m plus the model's predicted octave gains re free field at 1 m
  (``gain_predictor``, :mod:`anavi.models.gains`), summed over the bands
  (:func:`anavi.acoustics.transfer.shortcut_level_db`); LAFmax as the profile's LAFmax at 1 m plus the predicted
  change of LAeq.  This is the level the rest of anavi computes; the two above stay for the paper's arithmetic;
* errors as the paper: measured - predicted.

``source_db`` is the mean of the session's own source recordings of that robot, action and speed (same
``level_unit``), else the action profile over all sessions; without either the row keeps an ``error``.
The direction given to the predictor is ``direction_deg - panorama_rotation_deg`` (the panorama's own
frame; anavi's panorama convention, see README).  Columns: :data:`anavi.schemas.RECORDINGS_COMPARISON`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from anavi.recordings.profiles import action_profiles, source_level
from anavi.schemas import RECORDINGS_COMPARISON

__all__ = ["DB_NORM", "LABEL_OFFSET_DB", "GainPredictor", "Predictor", "compare", "free_field_gains",
           "heuristic_predictor", "load_panorama", "paper_linear_db", "physical_db"]

DB_NORM = 128.0  # the paper's normalisation of the label (y = dB / 128)
LABEL_OFFSET_DB = 120.0  # the label is the level at the listener of a 120 dB impulse at the robot

Predictor = Callable[[np.ndarray | None, float, float], float]


def paper_linear_db(normalised: float | np.ndarray, source_db: float | np.ndarray) -> float | np.ndarray:
    """The paper's linear approximation: normalised prediction (max dB / 128) x source dB."""
    return np.asarray(normalised, dtype=np.float64) * np.asarray(source_db, dtype=np.float64) + 0.0


def physical_db(predicted_max_db: float | np.ndarray, source_db: float | np.ndarray) -> float | np.ndarray:
    """Source level plus the predicted gain re the label's 120 dB impulse: ``source + max_db - 120``, dB."""
    return np.asarray(source_db, dtype=np.float64) + np.asarray(predicted_max_db, dtype=np.float64) - LABEL_OFFSET_DB


def free_field_gains(panorama_rgb: np.ndarray | None, direction_deg: float, distance_m: float,
                     n_bands: int = 8) -> np.ndarray:
    """The heuristic's octave gains: the free field ``-20 log10 max(r, 0.1 m)`` in every band, (B,) dB."""
    return np.full(n_bands, -20.0 * math.log10(max(float(distance_m), 0.1)))


def heuristic_predictor(panorama_rgb: np.ndarray | None, direction_deg: float, distance_m: float) -> float:
    """The paper's Heuristic baseline as a predictor: ``120 - 20 log10(max(r, 0.1 m))`` dB (free field),
    clipped to [0, 128] dB like every model prediction.

    The same as ``predict_one`` of the ``heuristic`` model (:func:`anavi.models.baselines.heuristic_db`; a test
    checks they agree), without importing torch, so that the ``recordings`` stage stays fast.
    """
    r = float(distance_m)
    if not math.isfinite(r) or r < 0:
        raise ValueError(f"heuristic: distance_m must be finite and >= 0, got {distance_m!r}")
    return min(DB_NORM, max(0.0, LABEL_OFFSET_DB - 20.0 * math.log10(max(r, 0.1))))


def load_panorama(path: str | Path) -> np.ndarray:
    """An RGB panorama file as (H, W, 3) uint8 (any format Pillow reads)."""
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.uint8)


def _session_sources(recs: pd.DataFrame, level: str) -> dict[tuple, float]:
    src = recs[(recs["role"] == "source") & (recs["status"] == "ok")]
    out = {}
    for key, g in src.groupby(["session", "robot", "action", "speed", "level_unit"]):
        out[key] = float(g[level].mean())
    return out


GainPredictor = Callable[[np.ndarray | None, float, float], np.ndarray]


def _spectral(profiles: pd.DataFrame, r: dict, level: str, gains: np.ndarray) -> float | None:
    """The listener's ``level`` (``laeq_db`` / ``lafmax_db``) by the octave path, dB(A); None without a spectrum."""
    from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_tag, shortcut_level_db

    if level not in ("laeq_db", "lafmax_db"):
        return None
    m = profiles[(profiles["robot"] == r["robot"]) & (profiles["action"] == r["action"])
                 & (profiles["speed"] == r["speed"]) & (profiles["level_unit"] == r["level_unit"])]
    cols = [f"band_laeq_1m_db_{band_tag(fc)}" for fc in GAIN_BANDS_HZ]
    if m.empty or any(c not in m.columns for c in cols) or len(gains) != len(cols):
        return None
    p = m.iloc[0]
    la = float(shortcut_level_db(np.array([float(p[c]) for c in cols]), np.asarray(gains, dtype=np.float64)))
    if not math.isfinite(la):
        return None
    return la if level == "laeq_db" else float(p["lafmax_1m_db"]) + la - float(p["laeq_1m_db"])


def compare(recordings: pd.DataFrame, predictor: Predictor, *, root: str | Path = ".", level: str = "lafmax_db",
            model: str = "model", profiles: pd.DataFrame | None = None,
            gain_predictor: GainPredictor | None = None) -> pd.DataFrame:
    """Measured vs predicted listener levels.

    Parameters
    ----------
    recordings : DataFrame with the :data:`anavi.schemas.RECORDINGS` columns
    predictor : ``(panorama_rgb (H, W, 3) uint8, direction_deg, distance_m) -> predicted max dB``, e.g.
        ``functools.partial(anavi.models.predict.predict_one, (net, spec))``
    root : folder the ``panorama`` paths are relative to (the manifest's folder)
    level : the measured level compared: a level column of RECORDINGS (``lafmax_db``, ``laeq_db``, ...)
    model : the model's name, stored in the ``model`` column
    profiles : action profiles for sources missing in a session (default: :func:`action_profiles` of
        ``recordings``); their octave spectra give ``spectral_db``
    gain_predictor : ``(panorama_rgb, direction_deg, distance_m) -> (B,) predicted octave gains re free field
        at 1 m, dB`` (e.g. ``functools.partial(anavi.models.predict.predict_one_gains, (net, spec))``), or None
        (no ``spectral_db``)

    Returns
    -------
    DataFrame with exactly the RECORDINGS_COMPARISON columns, one row per listener recording with a
    panorama, in input order.  A row whose panorama does not load, whose predictor raises ``ValueError``
    or that has no source level keeps NaN predictions and an ``error``.
    """
    cols = RECORDINGS_COMPARISON.names
    if recordings.empty:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})
    if level not in recordings.columns:
        raise KeyError(f"compare: level {level!r} is not a column of the recordings table")
    profiles = action_profiles(recordings) if profiles is None else profiles
    sessions = _session_sources(recordings, level)
    root = Path(root)
    images: dict[str, np.ndarray | Exception] = {}
    rows = []
    sel = recordings[(recordings["role"] == "listener") & (recordings["status"] == "ok")
                     & recordings["panorama"].notna() & (recordings["panorama"].astype(str) != "")]
    for r in sel.to_dict("records"):
        unit = r["level_unit"]
        row = {k: r[k] for k in ("recording_id", "session", "robot", "action", "speed", "direction", "distance_m",
                                 "direction_deg")}
        row.update(model=model, level=level, level_unit=unit, measured_db=float(r[level]), source_db=None,
                   source_from=None, predicted_max_db=None, predicted_normalised=None, paper_linear_db=None,
                   physical_db=None, error_linear_db=None, error_physical_db=None, spectral_db=None,
                   error_spectral_db=None, error=None)
        key = (r["session"], r["robot"], r["action"], r["speed"], unit)
        if key in sessions:
            row.update(source_db=sessions[key], source_from="session")
        else:
            s = source_level(profiles, r["robot"], r["action"], r["speed"], level, unit)
            if s is not None:
                row.update(source_db=s, source_from="profile")
        pano = r["panorama"]
        if pano not in images:
            try:
                images[pano] = load_panorama(root / pano)
            except (OSError, ValueError) as err:
                images[pano] = err
        img = images[pano]
        if isinstance(img, Exception):
            row["error"] = f"{r['recording_id']}: panorama {pano} does not load ({img})"
            rows.append(row)
            continue
        rot = r.get("panorama_rotation_deg")
        rot = 0.0 if rot is None or (isinstance(rot, float) and math.isnan(rot)) else float(rot)
        direction = (float(r["direction_deg"]) - rot) % 360.0
        try:
            pred = float(predictor(img, direction, float(r["distance_m"])))
            gains = gain_predictor(img, direction, float(r["distance_m"])) if gain_predictor is not None else None
        except ValueError as err:
            row["error"] = f"{r['recording_id']}: prediction failed ({err})"
            rows.append(row)
            continue
        spec = _spectral(profiles, r, level, gains) if gains is not None else None
        if spec is not None:
            row.update(spectral_db=spec, error_spectral_db=row["measured_db"] - spec)
        row.update(predicted_max_db=pred, predicted_normalised=pred / DB_NORM)
        if row["source_db"] is None:
            row["error"] = (f"{r['recording_id']}: no source recording of {r['robot']} {r['action']} "
                            f"{r['speed']} ({unit}) to scale the prediction")
        else:
            lin = float(paper_linear_db(pred / DB_NORM, row["source_db"]))
            phys = float(physical_db(pred, row["source_db"]))
            row.update(paper_linear_db=lin, physical_db=phys, error_linear_db=row["measured_db"] - lin,
                       error_physical_db=row["measured_db"] - phys)
        rows.append(row)
    if not rows:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})
    return pd.DataFrame(rows)[list(cols)]
