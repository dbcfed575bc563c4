"""The ``labels`` stage: labels and acoustic parameters of every IR, one scene at a time."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from anavi.acoustics.storage import decode_ir
from anavi.config import (
    LabelsParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, write_partition
from anavi.plotting import serialised
from anavi.schemas import RIR
from anavi.stages.common import (
    log,
    png_bytes,
    samples_dir,
)


def plan_labels(rir_dir: str | Path) -> list[tuple[str, str]]:
    """The (split, scene_id) partitions of the ``rir`` dataset."""
    rir_dir = samples_dir(rir_dir)
    if not rir_dir.is_dir():
        raise FileNotFoundError(f"{rir_dir}: no such dataset (run the rir stage)")
    parts = sorted({(p.parent.parent.name.split("=", 1)[1], p.parent.name.split("=", 1)[1])
                    for p in rir_dir.glob("split=*/scene_id=*/part-*.parquet")})
    return parts


def label_partition(split: str, scene_id: str, cfg: LabelsParams, rir_dir: str | Path,
                    out_dir: str | Path) -> dict:
    """Labels and acoustic parameters of every sample of one scene (mean over calls).

    IRs that cannot be analysed (empty, all zeros, non-finite) are rejected and reported in the
    returned summary (``rejected``: list of {sample_id, call, error}); they are not written as labels.
    """

    from anavi.acoustics.labels import IRError, acoustic_parameters, parameter_keys
    from anavi.io import read_dataset
    from anavi.schemas import labels_schema

    keys = parameter_keys(cfg)
    schema = labels_schema(keys)
    rir = read_dataset(samples_dir(rir_dir), RIR, partition={"split": split, "scene_id": scene_id})
    rir = rir.sort_by([("sample_id", "ascending"), ("call", "ascending")])
    per_sample: dict[str, list[dict]] = {}
    geometry: dict[str, dict] = {}
    rejected = []
    cols = rir.drop_columns(["ir_pcm"]).to_pylist()
    pcm_col = rir.column("ir_pcm")
    for i, row in enumerate(cols):
        pcm = pcm_col[i].values.to_numpy(zero_copy_only=False)
        ir = decode_ir(pcm, row["ir_scale"], row["ir_length"])
        where = f"{rir_dir}: scene {scene_id} sample {row['sample_id']} call {row['call']}"
        try:
            params = acoustic_parameters(ir, row["sample_rate"], cfg, where=where)
        except IRError as err:
            rejected.append({"sample_id": row["sample_id"], "call": row["call"], "error": str(err)})
            continue
        per_sample.setdefault(row["sample_id"], []).append(params)
        geometry[row["sample_id"]] = row
    out_rows = []
    for sid, calls in per_sample.items():
        g = geometry[sid]
        dx, dy = g["listener_x"] - g["source_x"], g["listener_y"] - g["source_y"]
        row = {
            "sample_id": sid, "scene_id": scene_id, "split": split, "pose_id": g["pose_id"],
            "swapped": g["swapped"], "n_calls": len(calls),
            **{k: g[k] for k in ("source_x", "source_y", "source_z", "listener_x", "listener_y", "listener_z")},
            "distance_m": float(np.hypot(dx, dy)),
            "direction_deg": float(np.degrees(np.arctan2(dy, dx)) % 360.0),
        }
        for k in keys:
            vals = np.array([c[k] for c in calls], dtype=float)
            row[k] = float(np.mean(vals))
        dbs = np.array([c["max_db"] for c in calls])
        row["y"] = float(np.clip(row["max_db"] / cfg.db_norm, 0, 1))
        row["audible_y"] = float(np.clip(row["audible_max_db"] / cfg.db_norm, 0, 1))
        row["max_db_call_sd"] = float(np.std(dbs, ddof=1)) if len(dbs) > 1 else float("nan")
        out_rows.append(row)
    if out_rows:
        write_partition(pa.Table.from_pylist(out_rows, schema=schema), samples_dir(out_dir), schema,
                        params=block_dict(cfg))
    return {"split": split, "scene_id": scene_id, "n_irs": len(cols), "n_samples": len(out_rows),
            "rejected": rejected}


def finish_labels(summaries: list[dict], cfg: LabelsParams, out_dir: str | Path) -> Path:
    """Write ``summary.json`` (counts, rejected IRs) and ``histogram.png`` (label distribution)."""
    from anavi.acoustics.labels import parameter_keys
    from anavi.io import read_dataset
    from anavi.schemas import labels_schema

    out_dir = Path(out_dir)
    rejected = [dict(r, scene_id=s["scene_id"]) for s in summaries for r in s["rejected"]]
    for r in rejected:
        log.warning("labels: rejected IR %s call %s: %s", r["sample_id"], r["call"], r["error"])
    n = sum(s["n_samples"] for s in summaries)
    stats: dict[str, Any] = {"n_samples": n, "n_irs": sum(s["n_irs"] for s in summaries),
                             "n_rejected": len(rejected), "rejected": rejected}
    if n:
        table = read_dataset(samples_dir(out_dir), labels_schema(parameter_keys(cfg)))
        db = table.column("max_db").to_numpy()
        aud = table.column("audible_max_db").to_numpy()
        stats.update({"max_db_mean": float(db.mean()), "max_db_sd": float(db.std()),
                      "max_db_min": float(db.min()), "max_db_max": float(db.max()),
                      "audible_max_db_mean": float(aud.mean())})
        atomic_write_bytes(out_dir / "histogram.png", png_bytes(_label_histogram(table)))
    return atomic_write_bytes(out_dir / "summary.json", json.dumps(stats, indent=1, sort_keys=True).encode())


@serialised
def _label_histogram(table: pa.Table):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    bins = np.arange(0, 129, 2)
    ax.hist(table.column("max_db").to_numpy(), bins=bins, alpha=0.75, label="max_db (paper's label)",
            color="tab:blue")
    ax.hist(table.column("audible_max_db").to_numpy(), bins=bins, alpha=0.5,
            label="audible_max_db (20 Hz-20 kHz)", color="tab:orange")
    for mode in (68, 110):
        ax.axvline(mode, color="k", ls="--", lw=1)
    ax.text(68, ax.get_ylim()[1] * 0.95, " paper mode 68 dB", fontsize=8, va="top")
    ax.text(110, ax.get_ylim()[1] * 0.95, " 110 dB", fontsize=8, va="top")
    ax.set_xlabel("dB (re 1e-12 W/m², impulse of 120 dB at the robot)")
    ax.set_ylabel("samples")
    ax.set_title(f"Label distribution, {table.num_rows} samples")
    ax.legend(fontsize=8)
    return fig
