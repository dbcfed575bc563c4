"""The ``labels`` stage: labels and acoustic parameters of every IR, one scene at a time."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from anavi.acoustics.ir import IRError
from anavi.acoustics.ir_codec import decode_ir
from anavi.acoustics.label_histogram import label_histogram_png
from anavi.acoustics.label_quality import calibrate, measure_noise, path_type
from anavi.acoustics.labels import acoustic_parameters, combine_decay_status, normalised_label, parameter_keys
from anavi.acoustics.transfer import FREE_FIELD_FILE, band_energy
from anavi.config import (
    LabelsParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, read_dataset, write_partition
from anavi.schemas import PATH_TYPES, POSES, RIR, labels_schema
from anavi.stages.common import (
    checks_dir,
    log,
    samples_dir,
    stable_seed,
)


def plan_labels(rir_dir: str | Path) -> list[tuple[str, str]]:
    """The (split, scene_id) partitions of the ``rir`` dataset."""
    rir_dir = samples_dir(rir_dir)
    if not rir_dir.is_dir():
        raise FileNotFoundError(f"{rir_dir}: no such dataset (run the rir stage)")
    parts = sorted({(p.parent.parent.name.split("=", 1)[1], p.parent.name.split("=", 1)[1])
                    for p in rir_dir.glob("split=*/scene_id=*/part-*.parquet")})
    return parts


def _pose_geometry(poses_dir: str | Path, split: str | None = None, scene_id: str | None = None) -> dict[str, dict]:
    """sample_id -> line_of_sight, same_room, geodesic_m, path_type from the poses table."""
    part = {k: v for k, v in (("split", split), ("scene_id", scene_id)) if v is not None}
    poses = read_dataset(samples_dir(poses_dir), POSES, partition=part)
    cols = poses.select(["sample_id", "line_of_sight", "same_room", "geodesic_m"]).to_pylist()
    return {r["sample_id"]: {**r, "path_type": path_type(r["line_of_sight"], r["same_room"])} for r in cols}


def free_field_energy(rir_dir: str | Path, cfg: LabelsParams) -> dict[str, np.ndarray]:
    """``engine_settings_hash`` -> (B,) band energy of that engine's free-field IR at 1 m
    (``rir_dir/free_field.json``, :func:`anavi.stages.rir.free_field_references`) in ``cfg.gain_bands_hz``."""
    path = Path(rir_dir) / FREE_FIELD_FILE
    try:
        refs = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no free-field reference (rerun the rir stage)") from None
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: not a free-field reference file ({err})") from None
    out = {}
    for key, ref in refs.items():
        try:
            out[key] = band_energy(np.asarray(ref["ir"], dtype=np.float64), float(ref["sample_rate"]),
                                   cfg.gain_bands_hz, where=f"{path}: {key}")
        except (KeyError, TypeError, IRError) as err:
            raise ValueError(f"{path}: entry {key}: not a free-field IR ({err})") from None
    return out


def _ir_labels(table: pa.Table, cfg: LabelsParams, where: str, references: dict[str, np.ndarray] | None = None
               ) -> tuple[list[dict], list[dict | None]]:
    """(rows without the IR column, acoustic parameters of each IR or None when it cannot be analysed);
    ``references``: :func:`free_field_energy` (gains NaN without)."""
    cols = table.drop_columns(["ir_pcm"]).to_pylist()
    pcm_col = table.column("ir_pcm")
    out: list[dict | None] = []
    for i, row in enumerate(cols):
        ir = decode_ir(pcm_col[i].values.to_numpy(zero_copy_only=False), row["ir_scale"], row["ir_length"])
        ref = None
        if references is not None:
            ref = references.get(row["engine_settings_hash"])
            if ref is None:
                raise ValueError(f"{where}: sample {row['sample_id']}: engine settings {row['engine_settings_hash']} "
                                 f"have no free-field reference in {FREE_FIELD_FILE} (rerun the rir stage)")
        try:
            out.append(acoustic_parameters(ir, row["sample_rate"], cfg, reference_energy=ref,
                                           where=f"{where}: sample {row['sample_id']} call {row['call']}"))
        except IRError as err:
            row["error"] = str(err)
            out.append(None)
    return cols, out


def label_checks(cfg: LabelsParams, rir_dir: str | Path, poses_dir: str | Path, seed: int = 0) -> dict:
    """The label-quality checks of the rir stage: the cheap labels' bias (calibration) and the labels'
    noise per fidelity, from ``rir_dir/checks`` and the label rows of the same pairs.

    Returns
    -------
    dict with ``calibration`` (:class:`~anavi.acoustics.label_quality.Calibration` as a dict, or None
    without calibration rows), ``noise`` (fidelity -> :class:`LabelNoise` dict) and ``corrections``
    (fidelity -> path type -> dB added to that fidelity's labels).
    """
    out: dict[str, Any] = {"calibration": None, "noise": {}, "corrections": {}}
    cdir = checks_dir(rir_dir)
    if not cdir.is_dir():
        return out
    checks = read_dataset(cdir, RIR)
    if checks.num_rows == 0:
        return out
    ids = pa.array(sorted(set(checks.column("sample_id").to_pylist())))
    labels = read_dataset(samples_dir(rir_dir), RIR, filter=pa.compute.field("sample_id").isin(ids))
    geometry = _pose_geometry(poses_dir)
    rows, params = _ir_labels(pa.concat_tables([labels, checks]), cfg, str(rir_dir))
    per: dict[tuple[str, str], list[tuple[int, float]]] = {}  # (sample_id, purpose) -> [(call, max_db)]
    fidelity_of: dict[tuple[str, str], str] = {}
    for row, par in zip(rows, params):
        if par is None:
            continue
        key = (row["sample_id"], "calibration" if row["purpose"] == "calibration" else "label")
        per.setdefault(key, []).append((row["call"], par["max_db"]))
        fidelity_of[key] = row["fidelity"]
    # noise: pairs with more calls than their fidelity's label calls (label + noise rows of one context)
    n_label = Counter(r["sample_id"] for r in rows if r["purpose"] == "label")
    by_fid: dict[str, tuple[list[np.ndarray], list[str], int]] = {}
    for (sid, kind), calls in sorted(per.items()):
        if kind != "label" or len(calls) < 2 or sid not in geometry:
            continue
        values = np.array([v for _, v in sorted(calls)])
        fid = fidelity_of[(sid, kind)]
        groups, types, _ = by_fid.setdefault(fid, ([], [], n_label[sid]))
        groups.append(values)
        types.append(geometry[sid]["path_type"])
    for fid, (groups, types, k) in sorted(by_fid.items()):
        out["noise"][fid] = measure_noise(groups, types, calls=k, fidelity=fid).to_dict()
    # calibration: the training label (mean of its label calls) vs the reference (mean of its calls)
    pairs = sorted(sid for sid, kind in per if kind == "calibration" and (sid, "label") in per and sid in geometry)
    if pairs:
        cheap = np.array([np.mean([v for c, v in per[(sid, "label")] if c < n_label[sid]]) for sid in pairs])
        ref = np.array([np.mean([v for _, v in per[(sid, "calibration")]]) for sid in pairs])
        types = [geometry[sid]["path_type"] for sid in pairs]
        rng = np.random.default_rng(stable_seed(seed, "labels-calibration"))
        cal = calibrate(cheap, ref, types, rng, cheap=fidelity_of[(pairs[0], "label")],
                        reference=fidelity_of[(pairs[0], "calibration")], mode=cfg.bias_correction)
        out["calibration"] = cal.to_dict()
        out["corrections"][cal.cheap] = {t: cal.correction_db(t) for t in PATH_TYPES}
    return out


def label_partition(split: str, scene_id: str, cfg: LabelsParams, rir_dir: str | Path, poses_dir: str | Path,
                    out_dir: str | Path, corrections: dict[str, dict[str, float]] | None = None) -> dict:
    """Labels and acoustic parameters of every sample of one scene (mean over its label calls).

    ``corrections`` (fidelity -> path type -> dB, from :func:`label_checks`) is added to ``max_db``
    (and ``y``) of the samples made at that fidelity.  With ``cfg.reciprocity`` every pair also gives
    the swapped sample (``{sample_id}-swap``: robot and listener exchanged, the same IRs by acoustic
    reciprocity for an omnidirectional source and receiver; its panorama is the one rendered at the
    listener's place).  IRs that cannot be analysed (empty, all zeros, non-finite: e.g. a sealed room)
    are rejected and reported in the returned summary (``rejected``: list of {sample_id, call, error});
    such a sample gets no label (nor does its swap).
    """
    keys = parameter_keys(cfg)
    schema = labels_schema(keys)
    rir = read_dataset(samples_dir(rir_dir), RIR, partition={"split": split, "scene_id": scene_id})
    rir = rir.sort_by([("sample_id", "ascending"), ("call", "ascending")])
    geometry = _pose_geometry(poses_dir, split, scene_id)
    rows, params = _ir_labels(rir, cfg, f"{rir_dir}: scene {scene_id}", free_field_energy(rir_dir, cfg))
    per_sample: dict[str, list[dict]] = {}
    first: dict[str, dict] = {}
    rejected = []
    for row, par in zip(rows, params):
        if par is None:
            rejected.append({"sample_id": row["sample_id"], "call": row["call"], "error": row["error"]})
            continue
        per_sample.setdefault(row["sample_id"], []).append(par)
        first.setdefault(row["sample_id"], row)
    bad = {r["sample_id"] for r in rejected}
    corrections = corrections or {}
    out_rows = []
    for sid, calls in per_sample.items():
        if sid in bad:
            continue
        g = first[sid]
        if sid not in geometry:
            raise ValueError(f"{rir_dir}: sample {sid} of scene {scene_id} is not in the poses table {poses_dir}")
        geo = geometry[sid]
        correction = float(corrections.get(g["fidelity"], {}).get(geo["path_type"], 0.0))
        row = {"sample_id": sid, "scene_id": scene_id, "split": split, "pose_id": g["pose_id"], "swapped": False,
               "n_calls": len(calls), "fidelity": g["fidelity"], "rays": g["rays"],
               **{k: g[k] for k in ("source_x", "source_y", "source_z", "listener_x", "listener_y", "listener_z")},
               **{k: geo[k] for k in ("line_of_sight", "same_room", "geodesic_m", "path_type")},
               "bias_correction_db": correction}
        for k in keys:
            row[k] = float(np.mean([c[k] for c in calls]))
        row["decay_status"] = combine_decay_status([c["decay_status"] for c in calls], keys)
        dbs = np.array([c["max_db"] for c in calls])
        row["max_db_raw"] = row["max_db"]
        row["max_db"] = row["max_db_raw"] + correction
        row["y"] = float(normalised_label(row["max_db"], cfg))
        row["audible_y"] = float(normalised_label(row["audible_max_db"], cfg))
        row["max_db_call_sd"] = float(np.std(dbs, ddof=1)) if len(dbs) > 1 else float("nan")
        out_rows.append(row)
        if cfg.reciprocity:
            out_rows.append(swapped_sample(row))
    for row in out_rows:
        dx, dy = row["listener_x"] - row["source_x"], row["listener_y"] - row["source_y"]
        row["distance_m"] = float(np.hypot(dx, dy))
        row["direction_deg"] = float(np.degrees(np.arctan2(dy, dx)) % 360.0)
    out_rows.sort(key=lambda r: r["sample_id"])
    if out_rows:
        write_partition(pa.Table.from_pylist(out_rows, schema=schema), samples_dir(out_dir), schema,
                        params=block_dict(cfg))
    return {"split": split, "scene_id": scene_id, "n_irs": len(rows), "n_pairs": len(per_sample) - len(bad & set(per_sample)),
            "n_samples": len(out_rows), "rejected": rejected}


def swapped_sample(row: dict) -> dict:
    """The reciprocal sample of a labels row: robot and listener exchanged (``{sample_id}-swap``, its own
    robot position ``pose_id``), the same label and acoustic parameters."""
    sid = f"{row['sample_id']}-swap"
    out = {**row, "sample_id": sid, "pose_id": sid, "swapped": True}
    for a in ("x", "y", "z"):
        out[f"source_{a}"], out[f"listener_{a}"] = row[f"listener_{a}"], row[f"source_{a}"]
    return out


def finish_labels(summaries: list[dict], cfg: LabelsParams, out_dir: str | Path, checks: dict | None = None) -> Path:
    """Write ``summary.json`` (counts per split and fidelity, rejected IRs, the label-quality ``checks`` of
    :func:`label_checks`: bias calibration and measured noise) and ``histogram.png`` (label distribution)."""
    out_dir = Path(out_dir)
    rejected = [dict(r, scene_id=s["scene_id"]) for s in summaries for r in s["rejected"]]
    for r in rejected:
        log.warning("labels: rejected IR %s call %s: %s", r["sample_id"], r["call"], r["error"])
    n = sum(s["n_samples"] for s in summaries)
    stats: dict[str, Any] = {"n_samples": n, "n_irs": sum(s["n_irs"] for s in summaries),
                             "n_pairs": sum(s["n_pairs"] for s in summaries), "reciprocity": cfg.reciprocity,
                             "n_rejected": len(rejected), "rejected": rejected, **(checks or {})}
    if n:
        table = read_dataset(samples_dir(out_dir), labels_schema(parameter_keys(cfg)))
        db = table.column("max_db").to_numpy()
        # per split with numpy over the rows in their stored order: Arrow's threaded hash aggregation sums in
        # the order its threads happen to finish, which changed the last digits of the means between runs
        split = np.asarray(table.column("split").to_pylist())
        fidelity = np.asarray(table.column("fidelity").to_pylist())
        stats["splits"] = {str(s): {"fidelity": str(fidelity[split == s][0]), "n_samples": int((split == s).sum()),
                                    "max_db_mean": float(db[split == s].mean())} for s in sorted(set(split))}
        aud = table.column("audible_max_db").to_numpy()
        stats.update({"max_db_mean": float(db.mean()), "max_db_sd": float(db.std()),
                      "max_db_min": float(db.min()), "max_db_max": float(db.max()),
                      "audible_max_db_mean": float(aud.mean())})
        # the one label histogram of the library, the paper's modes marked (also the evaluate stage's figure)
        atomic_write_bytes(out_dir / "histogram.png", label_histogram_png(
            {"max_db (the paper's label)": db, "audible_max_db (20 Hz-20 kHz)": aud}))
    return atomic_write_bytes(out_dir / "summary.json", json.dumps(stats, indent=1, sort_keys=True).encode())
