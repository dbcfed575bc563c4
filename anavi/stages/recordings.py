"""The ``recordings`` stage: the recordings of a manifest -> trimmed audio, calibrated levels, action profiles.

Plan: read the manifest (``recordings.manifest``; a missing file or column fails the stage) and compute each
calibration tone once (:func:`calibrate_recordings`).  Unit: one recording (:func:`process_recording`):
decode, check, trim, calibrate, level (broadband and octave bands), write ``trimmed/<recording_id>.flac`` (the
segment's full-scale samples; dB SPL = dBFS + ``level_offset_db``) and
``pictures/<recording_id>.png``.  A recording that cannot be used becomes a row with ``status`` error and a
one-line ``error`` naming its manifest line; the others go on.  Finish (:func:`finish_recordings`):
``recordings.parquet``, ``action_profiles.parquet``/``.csv``, ``comparison.parquet``/``.csv`` when a model is
configured, the paper's two tables with their arithmetic (``paper_apartment_table.csv``,
``paper_house_table.csv``) and ``summary.json`` (counts, errors, flags).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from anavi.config import RecordingsCompareParams, RecordingsParams, block_dict
from anavi.io import atomic_write_bytes, write_table
from anavi.plotting import png_bytes
from anavi.recordings.audio import RecordingError, encode_flac, peak_dbfs, read_audio
from anavi.recordings.compare import compare
from anavi.recordings.levels import band_levels, tone_calibration
from anavi.recordings.levels import levels as compute_levels
from anavi.recordings.manifest import ManifestRow, inside, read_manifest
from anavi.recordings.profiles import TRIMMED_DIR, action_profiles
from anavi.recordings.reference import reproduce_apartment_table, reproduce_house_table
from anavi.recordings.trim import trim
from anavi.schemas import (
    ACTION_PROFILES,
    RECORDING_BAND_KEYS,
    RECORDING_LEVEL_KEYS,
    RECORDINGS,
    RECORDINGS_COMPARISON,
)
from anavi.stages.common import log

__all__ = ["RecordingsPlan", "calibrate_recordings", "calibration_for", "finish_recordings", "make_predictor",
           "plan_recordings", "predictor_checkpoint", "process_recording"]

TRIMMED = TRIMMED_DIR  # trimmed/<recording_id>.flac: the segment's full-scale samples (uncalibrated)
PICTURES = "pictures"


@dataclass(frozen=True)
class RecordingsPlan:
    """The recordings of one manifest.

    Attributes
    ----------
    manifest : the manifest CSV (absolute)
    root : its folder, which every path of the manifest is relative to (absolute)
    rows : parsed rows, in file order
    """

    manifest: str
    root: str
    rows: tuple[ManifestRow, ...]


def plan_recordings(manifest: str | Path) -> RecordingsPlan:
    """Read the manifest (:func:`anavi.recordings.read_manifest`); ManifestError when it cannot be used at all."""
    m = read_manifest(manifest)
    return RecordingsPlan(manifest=str(m.path.resolve()), root=str(m.root.resolve()), rows=m.rows)


def _channel(row: ManifestRow, cfg: RecordingsParams) -> str:
    return row.channel or str(cfg.channel)


def _cal_key(row: ManifestRow, cfg: RecordingsParams) -> tuple:
    return (row.calibration_file, _channel(row, cfg), row.calibration_level_db, row.calibration_hz)


def calibrate_recordings(plan: RecordingsPlan, cfg: RecordingsParams) -> dict[tuple, dict[str, Any]]:
    """The calibration of every distinct tone file of the plan (file, channel, level, frequency).

    Returns
    -------
    dict: key -> ``{"offset_db", "tone_dbfs", "peak_hz", "purity"}`` or ``{"error": message}`` (the message
    names the calibration file; the rows using it add their line).
    """
    out: dict[tuple, dict[str, Any]] = {}
    root = Path(plan.root)
    for row in plan.rows:
        if row.error or row.calibration != "tone":
            continue
        key = _cal_key(row, cfg)
        if key in out:
            continue
        where = f"calibration_file {row.calibration_file}"
        try:
            audio = read_audio(inside(root, row.calibration_file, "calibration_file", where), key[1], where=where)
            cal = tone_calibration(audio.samples, audio.sample_rate, row.calibration_level_db, row.calibration_hz,
                                   where=where, tolerance=cfg.tone_tolerance, purity=cfg.tone_purity,
                                   silence_dbfs=cfg.silence_dbfs)
            out[key] = {"offset_db": cal.offset_db, "tone_dbfs": cal.tone_dbfs, "peak_hz": cal.peak_hz,
                        "purity": cal.purity, "file": row.calibration_file}
            log.info("recordings: %s: %.2f dBFS at %.0f Hz -> offset %.2f dB", where, cal.tone_dbfs, cal.peak_hz,
                     cal.offset_db)
        except RecordingError as err:
            out[key] = {"error": str(err), "file": row.calibration_file}
    return out


def _base(row: ManifestRow) -> dict[str, Any]:
    d = row.columns()
    d.pop("trim_start_s")
    d.pop("trim_end_s")
    d.update({k: None for k in RECORDINGS.names if k not in d})
    d.update(status="ok", error=None, flags="")
    return d


def _fmt(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.1f}"


def process_recording(row: ManifestRow, cfg: RecordingsParams, root: str | Path, out_dir: str | Path,
                      calibration: dict[str, Any] | None = None) -> dict[str, Any]:
    """One recording -> its RECORDINGS row (+ trimmed FLAC and check picture under ``out_dir``).

    Parameters
    ----------
    row : the manifest row (an unusable one gives an error row straight away)
    cfg : the ``recordings`` block
    root : the manifest's folder
    out_dir : the stage's (staging) folder
    calibration : the row's tone calibration from :func:`calibrate_recordings` (tone rows only)

    Returns
    -------
    dict with every :data:`anavi.schemas.RECORDINGS` column.  Input errors never raise: they end in
    ``status`` error and a one-line ``error`` naming the manifest line.
    """
    out = _base(row)
    if row.error:
        out.update(status="error", error=row.error)
        return out
    where, root, out_dir = row.where, Path(root), Path(out_dir)
    flags: list[str] = []
    try:
        audio = read_audio(inside(root, row.file, "file", where), _channel(row, cfg), where=where,
                           clip_level=cfg.clip_level, clip_min_run=cfg.clip_min_run)
        pk = peak_dbfs(audio.peak)
        out.update(sample_rate=audio.sample_rate, n_channels=audio.n_channels, duration_s=audio.duration_s,
                   peak_dbfs=pk, clipped_fraction=audio.clipped_fraction, channel=audio.channel)
        if pk < cfg.silence_dbfs:
            raise RecordingError(f"{where}: audio file {row.file} is silent (peak {pk:.1f} dBFS, "
                                 f"silence_dbfs {cfg.silence_dbfs:g})")
        if audio.clipped_samples:
            flags.append("clipped")
            log.warning("recordings: %s: %s is clipped (%.3f%% of its samples)", where, row.file,
                        100 * audio.clipped_fraction)
        seg = trim(audio.samples, audio.sample_rate, cfg.trim, row.trim_start_s, row.trim_end_s, where=where)
        if seg.method == "whole":
            flags.append("whole_file")
        out.update(trim_method=seg.method, trim_start_s=seg.start_s, trim_end_s=seg.end_s)
        if seg.markers:
            out.update(marker_start_s=seg.markers[0][1], marker_end_s=seg.markers[1][0])
        fs = audio.sample_rate
        i0, i1 = round(seg.start_s * fs), round(seg.end_s * fs)
        rel = f"{TRIMMED}/{row.recording_id}.flac"
        atomic_write_bytes(out_dir / rel, encode_flac(audio.samples[i0:i1], fs, cfg.trimmed_subtype))
        out["trimmed_path"] = rel
        cal_error = None
        if row.calibration == "tone":
            if calibration is None or "error" in calibration:
                cal_error = (f"{where}: {calibration['error']}" if calibration else
                             f"{where}: calibration of {row.calibration_file} missing")
            else:
                out.update(calibrated=True, level_unit="dB SPL", level_offset_db=calibration["offset_db"])
        elif row.calibration == "offset":
            out.update(calibrated=True, level_unit="dB SPL", level_offset_db=row.calibration_offset_db)
        else:
            flags.append("uncalibrated")
            out.update(calibrated=False, level_unit="dBFS", level_offset_db=0.0)
        if cal_error is None:
            lv = compute_levels(audio.samples, fs, seg.start_s, seg.end_s, out["level_offset_db"])
            out.update({k: lv[k] for k in RECORDING_LEVEL_KEYS})
            bands = band_levels(audio.samples, fs, seg.start_s, seg.end_s, out["level_offset_db"])
            out.update({k: bands[k] for k in RECORDING_BAND_KEYS})
            sub = (f"LAeq {_fmt(lv['laeq_db'])}  LAFmax {_fmt(lv['lafmax_db'])}  LZFmax {_fmt(lv['lzfmax_db'])} "
                   f"{out['level_unit']}  |  FFT max {_fmt(lv['fft_max_db'])} dB  |  {_fmt(lv['loudness_lufs'])} LUFS")
        else:
            sub = cal_error
        if flags:
            sub += "  [" + ", ".join(flags) + "]"
        if cfg.pictures:
            from anavi.recordings.pictures import recording_figure

            rel = f"{PICTURES}/{row.recording_id}.png"
            title = f"{row.recording_id} ({row.role}, {row.robot} {row.action} {row.speed}, {row.direction or 'origin'})"
            atomic_write_bytes(out_dir / rel, png_bytes(recording_figure(audio.samples, fs, seg, title, sub)))
            out["picture_path"] = rel
        if cal_error is not None:
            raise RecordingError(cal_error)
    except RecordingError as err:
        out.update(status="error", error=str(err))
    out["flags"] = ";".join(flags)
    return out


def predictor_checkpoint(cfg: RecordingsCompareParams, root: str | Path = ".") -> Path | None:
    """The checkpoint file ``recordings.compare`` names (relative to ``root``), or None for ``none``/``heuristic``.

    Raises
    ------
    FileNotFoundError
        When the checkpoint does not exist (the message names it).
    """
    if cfg.model != "checkpoint":
        return None
    path = Path(root) / cfg.checkpoint
    if not path.is_file():
        raise FileNotFoundError(f"recordings.compare.checkpoint: {path} not found (run the train stage)")
    return path


def make_predictor(cfg: RecordingsCompareParams, root: str | Path = ".") -> ComparePredictor | None:
    """The predictor of ``recordings.compare`` (:class:`ComparePredictor`), or None for ``model: none``.

    ``heuristic`` is :func:`anavi.recordings.compare.heuristic_predictor` (no torch); ``checkpoint`` loads
    :func:`predictor_checkpoint` with :func:`anavi.models.predict.load_checkpoint` and predicts with
    ``functools.partial(anavi.models.predict.predict_one, (net, spec))``.

    Raises
    ------
    FileNotFoundError
        When the checkpoint does not exist (the message names it).
    """
    if cfg.model == "none":
        return None
    path = predictor_checkpoint(cfg, root)
    if path is None:
        from anavi.recordings.compare import free_field_gains, heuristic_predictor

        return ComparePredictor(heuristic_predictor, "heuristic", free_field_gains)
    from anavi.models.predict import load_checkpoint, predict_one, predict_one_gains

    net, spec = load_checkpoint(path)
    gains = functools.partial(predict_one_gains, (net, spec)) if getattr(net, "gain_head", None) else None
    return ComparePredictor(functools.partial(predict_one, (net, spec)), spec.name, gains)


@dataclass(frozen=True)
class ComparePredictor:
    """The comparison's model: ``fn(panorama, direction_deg, distance_m) -> max dB``, its ``name`` and its octave
    gain predictor ``gains(...) -> (B,) dB`` (None: a model without a gain head)."""

    fn: Callable
    name: str
    gains: Callable | None = None


def _records(df: pd.DataFrame, schema: pa.Schema) -> pa.Table:
    """A DataFrame as an Arrow table of ``schema`` (NaN -> null in nullable columns)."""
    rows = df.to_dict("records") if not df.empty else []
    for r in rows:
        for f in schema:
            v = r.get(f.name)
            if f.nullable and isinstance(v, float) and math.isnan(v):
                r[f.name] = None
    return pa.Table.from_pylist(rows, schema=schema)


def finish_recordings(plan: RecordingsPlan, rows: list[dict[str, Any]], cfg: RecordingsParams,
                      out_dir: str | Path, predictor: tuple[Callable, str] | None = None) -> dict[str, Any]:
    """Write the stage's tables and ``summary.json``; returns the summary.

    Parameters
    ----------
    plan : the plan the rows come from
    rows : the :func:`process_recording` rows, in manifest order
    cfg : the ``recordings`` block
    out_dir : the stage's (staging) folder
    predictor : :func:`make_predictor`'s, or None (no comparison)
    """
    out_dir = Path(out_dir)
    params = block_dict(cfg)
    table = pa.Table.from_pylist(rows, schema=RECORDINGS)
    write_table(table, out_dir / "recordings.parquet", RECORDINGS, params=params)
    df = table.to_pandas()
    profiles = action_profiles(df)
    prof_t = _records(profiles, ACTION_PROFILES)
    write_table(prof_t, out_dir / "action_profiles.parquet", ACTION_PROFILES, params=params)
    atomic_write_bytes(out_dir / "action_profiles.csv", profiles.to_csv(index=False).encode())
    summary: dict[str, Any] = {
        "manifest": _shown_path(plan.manifest), "n_rows": len(rows),
        "n_ok": int(sum(r["status"] == "ok" for r in rows)),
        "n_errors": int(sum(r["status"] == "error" for r in rows)),
        "errors": [{"line": r["line"], "recording_id": r["recording_id"], "file": r["file"], "error": r["error"]}
                   for r in rows if r["status"] == "error"],
        "flagged": [{"line": r["line"], "recording_id": r["recording_id"], "flags": r["flags"]}
                    for r in rows if r["flags"]],
        "trim_methods": {m: int(sum(r["trim_method"] == m for r in rows))
                         for m in ("manifest", "markers", "energy", "whole")},
        "n_action_profiles": len(profiles),
    }
    if predictor is not None:
        name = predictor.name
        comp = compare(df, predictor.fn, root=plan.root, level=cfg.compare.level, model=name, profiles=profiles,
                       gain_predictor=predictor.gains)
        write_table(_records(comp, RECORDINGS_COMPARISON), out_dir / "comparison.parquet", RECORDINGS_COMPARISON,
                    params=params)
        atomic_write_bytes(out_dir / "comparison.csv", comp.to_csv(index=False).encode())
        ok = comp.dropna(subset=["error_linear_db"]) if not comp.empty else comp
        summary["comparison"] = {
            "model": name, "level": cfg.compare.level, "n_rows": len(comp), "n_predicted": len(ok),
            "mae_linear_db": float(np.abs(ok["error_linear_db"].astype(float)).mean()) if len(ok) else None,
            "mae_physical_db": float(np.abs(ok["error_physical_db"].astype(float)).mean()) if len(ok) else None,
            "mae_spectral_db": _mae(comp, "error_spectral_db"),
            "n_spectral": int(comp["error_spectral_db"].notna().sum()) if not comp.empty else 0,
            "errors": [e for e in comp["error"].dropna()] if not comp.empty else [],
        }
    atomic_write_bytes(out_dir / "paper_apartment_table.csv", reproduce_apartment_table().to_csv(index=False).encode())
    atomic_write_bytes(out_dir / "paper_house_table.csv", reproduce_house_table().to_csv(index=False).encode())
    for e in summary["errors"]:
        log.warning("recordings: %s", e["error"])
    atomic_write_bytes(out_dir / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())
    return summary


def _mae(df: pd.DataFrame, col: str) -> float | None:
    """Mean absolute value of a column's non-missing values (None when there are none)."""
    if df.empty:
        return None
    v = df[col].dropna().astype(float)
    return float(np.abs(v).mean()) if len(v) else None


def _shown_path(path: str | Path) -> str:
    """``path`` relative to the working directory when inside it (the same in every clone), else as it is."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def calibration_for(row: ManifestRow, cfg: RecordingsParams, cals: dict[tuple, dict]) -> dict | None:
    """The entry of :func:`calibrate_recordings` that a row uses (None unless it is a tone row)."""
    if row.error or row.calibration != "tone":
        return None
    return cals.get(_cal_key(row, cfg))
