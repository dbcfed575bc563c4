"""The ``evaluate`` stage's listener part: the dB(A) of every recorded action at the held-out listeners.

Reads the test split's IRs (``data/rir``), their free-field reference (``data/rir/free_field.json``), the
action profiles and source takes (``data/recordings``) and the models' predicted gains (:func:`predict_run`'s
``pred_gains``), and writes, into the evaluate folder:

* ``listener.parquet`` -- one row per (pair, action, model): exact and predicted LAeq / LAFmax, dB(A)
  (:data:`anavi.evaluation.listener.LISTENER_COLUMNS`; model ``octave_shortcut`` is the simulator's own gains);
* ``plots/listener.png`` (predicted vs exact, per action), ``plots/action_spectra.png`` and, with the ``maps``
  stage's output, ``plots/listener_maps.png`` (the simulator's dB(A) map of every action);
* ``tables/listener.{md,csv}`` and ``tables/gains.{md,csv}`` (per-band gain MAE);

and returns the ``listener`` entry of ``evaluation.json`` (:func:`anavi.evaluation.listener.listener_summary`
per action, the gains' errors, the reference and why).  The science is in :mod:`anavi.evaluation.listener`.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.dataset as pads
from tqdm.auto import tqdm

from anavi.acoustics.ir_codec import decode_ir
from anavi.acoustics.transfer import FREE_FIELD_FILE, band_energy
from anavi.config import EvaluateParams
from anavi.evaluation.claims import choose_reference
from anavi.evaluation.listener import (
    LISTENER_COLUMNS,
    SHORTCUT,
    ListenerPair,
    gain_errors,
    listener_rows,
    listener_summary,
    prepare_source,
)
from anavi.evaluation.metrics import jsonable, to_csv, to_markdown
from anavi.evaluation.plots import action_spectra_png, listener_scatter_png
from anavi.io import atomic_write_bytes, read_dataset, samples_dir, write_table
from anavi.schemas import LISTENER, RIR

log = logging.getLogger("anavi")

#: the file of the rows
LISTENER_FILE = "listener.parquet"


def read_sources(recordings_dir: str | Path, bands_hz, actions: list[str]) -> list:
    """The calibrated actions of ``recordings_dir/action_profiles.parquet`` with a source take, prepared
    (:func:`anavi.evaluation.listener.prepare_source`); ``actions`` (names) restricts them (empty: all).

    Raises
    ------
    ValueError
        An action of ``actions`` that the profiles do not have (the message lists the known ones).
    """
    from anavi.recordings.profiles import action_name, read_action_profiles, source_signal

    if not (Path(recordings_dir) / "action_profiles.parquet").is_file():
        return []
    prof = read_action_profiles(recordings_dir)
    rows = [r for r in prof.to_dict("records") if r.get("level_unit") == "dB SPL" and r.get("source_recording_id")]
    known = [action_name(r) for r in rows]
    unknown = [a for a in actions if a not in known]
    if unknown:
        raise ValueError(f"evaluate.listener_actions: unknown action {unknown[0]!r} (known: {', '.join(known) or 'none'})")
    out = []
    for r in rows:
        name = action_name(r)
        if actions and name not in actions:
            continue
        x, fs = source_signal(r, recordings_dir)
        out.append(prepare_source(name, x, fs, bands_hz))
    return out


def read_pairs(labels, rir_dir: str | Path, split: str, bands_hz) -> list[ListenerPair]:
    """The split's simulated pairs (labels rows that are not reciprocal copies) with their label calls' IRs."""
    refs = json.loads((Path(rir_dir) / FREE_FIELD_FILE).read_text())
    ref_of = {k: (float(v["amplitude"]), band_energy(np.asarray(v["ir"], float), float(v["sample_rate"]), bands_hz))
              for k, v in refs.items()}
    keep = [sid for sid, sw in zip(labels.column("sample_id").to_pylist(), labels.column("swapped").to_pylist())
            if not sw]
    rir = read_dataset(samples_dir(rir_dir), RIR, filter=pads.field("split") == split)
    rir = rir.filter(pa.compute.is_in(rir.column("sample_id"), value_set=pa.array(keep)))
    rir = rir.sort_by([("sample_id", "ascending"), ("call", "ascending")])
    meta = rir.drop_columns(["ir_pcm"]).to_pylist()
    pcm = rir.column("ir_pcm")
    irs: dict[str, list] = {}
    first: dict[str, dict] = {}
    for i, row in enumerate(meta):
        irs.setdefault(row["sample_id"], []).append(
            decode_ir(pcm[i].values.to_numpy(zero_copy_only=False), row["ir_scale"], row["ir_length"]).astype(np.float64))
        first.setdefault(row["sample_id"], row)
    pairs = []
    for sid in sorted(irs):
        row = first[sid]
        amp, energy = ref_of[row["engine_settings_hash"]]
        pairs.append(ListenerPair(sid, row["scene_id"], tuple(irs[sid]), float(row["sample_rate"]), amp, energy))
    return pairs


def bands_of(keys) -> list[float]:
    """Band centres (Hz) of gain columns ``gain_db_<tag>`` (``63``, ``31p5``)."""
    return [float(k.removeprefix("gain_db_").replace("p", ".")) for k in keys]


def action_maps_png(maps_dir: str | Path | None, poses_dir: str | Path | None, scenes_dir: str | Path | None,
                    sources: list) -> tuple[bytes | None, str | None]:
    """The simulator's map of the listener's LAeq of every action (one panel each), on the first fixed-listener map
    of ``maps_dir`` that has octave gains: ``(PNG, map id)``, or ``(None, None)`` without one."""
    if maps_dir is None or poses_dir is None or not sources:
        return None, None
    from anavi.maps.cells import load_grid
    from anavi.maps.index import load_maps
    from anavi.maps.pictures import map_png

    sims = [m for m in load_maps(maps_dir, kind="fixed_listener") if m.gains_db is not None]
    if not sims:
        return None, None
    sim = sims[0]
    maps = [sim.with_values(sim.dba(s.band_la_db), s.name, gains_db=sim.gains_db) for s in sources]
    titles = [f"{s.name} ({s.laeq_db:.1f} dB(A) at 1 m)" for s in sources]
    png = map_png(load_grid(poses_dir, sim.scene_id), maps, titles, mesh=scene_mesh(scenes_dir, sim.scene_id),
                  mark_db=None, level_label="LAeq at the listener, dB(A)",
                  suptitle=f"{sim.map_id}: what the listener (star) hears of each action with the robot at each cell "
                           "(simulator, octave gains)")
    return png, sim.map_id


def evaluate_listener(cfg: EvaluateParams, results: list[dict], labels, rir_dir: str | Path | None,
                      recordings_dir: str | Path | None, out_dir: str | Path, maps_dir: str | Path | None = None,
                      poses_dir: str | Path | None = None, scenes_dir: str | Path | None = None
                      ) -> tuple[dict | None, list[str]]:
    """The listener part of the stage (see the module docstring): ``(evaluation.json entry or None, files)``.

    ``labels``: the split's labels table (``read_samples``).  Skipped (None) without ``rir_dir`` /
    ``recordings_dir``, without calibrated actions, or when no model has a gain head.  With ``maps_dir`` (and
    ``poses_dir``, ``scenes_dir`` for the grid and walls) also ``plots/listener_maps.png``
    (:func:`action_maps_png`).
    """
    if rir_dir is None or recordings_dir is None or not Path(rir_dir, FREE_FIELD_FILE).is_file():
        return None, []
    with_gains = [r for r in results if r.get("pred_gains") is not None]
    if not with_gains:
        return None, []
    bands_hz = bands_of(with_gains[0]["gain_keys"])
    sources = read_sources(recordings_dir, bands_hz, cfg.listener_actions)
    if not sources:
        return None, []
    out = Path(out_dir)
    pairs = read_pairs(labels, rir_dir, cfg.split, bands_hz)
    if cfg.listener_max_pairs and len(pairs) > cfg.listener_max_pairs:  # evenly spaced by sample id
        pick = np.linspace(0, len(pairs) - 1, cfg.listener_max_pairs).round().astype(int)
        pairs = [pairs[i] for i in sorted(set(pick.tolist()))]
    preds = {r["model"]: dict(zip(r["sample_ids"], np.asarray(r["pred_gains"], float))) for r in with_gains}
    bar = tqdm(total=len(pairs), desc="evaluate listener", unit="pair", leave=False,
               disable=not sys.stderr.isatty())  # a bar on a terminal; on a log the one line below
    rows = listener_rows(pairs, sources, preds, bands_hz, progress=lambda n: bar.update(1))
    bar.close()
    gain_val = {r["model"]: r.get("gain_val_mae_db") for r in with_gains}
    candidates = [m for m in cfg.reference_candidates if m in preds]
    reference, why = choose_reference(candidates, gain_val) if candidates else (None, "no candidate has a gain head")
    primary = [m for m in cfg.primary if m in preds]
    summary = listener_summary(rows, primary, reference, cfg.seed, cfg.alpha, cfg.mc_tol, cfg.bootstrap)

    keys = tuple(with_gains[0]["gain_keys"])
    sids = labels.column("sample_id").to_pylist()
    scenes = labels.column("scene_id").to_pylist()
    true = np.stack([labels.column(k).to_numpy(zero_copy_only=False).astype(float) for k in keys], 1)
    aligned = {m: np.stack([p[s] for s in sids]) for m, p in preds.items() if all(s in p for s in sids)}
    gains = gain_errors(sids, scenes, true, aligned, keys)

    files = [LISTENER_FILE]
    table = pa.table({c: [r[c] for r in rows] for c in LISTENER_COLUMNS})
    write_table(table, out / LISTENER_FILE, LISTENER)
    (out / "plots").mkdir(parents=True, exist_ok=True)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    best = min(primary, key=lambda m: np.mean([summary[a]["models"][m]["mae_laeq_db"] for a in summary])) \
        if primary else None
    drawn = [m for m in (best, reference, SHORTCUT) if m]
    png = listener_scatter_png(rows, drawn, {SHORTCUT: "octave shortcut (simulated gains)"})
    if png is not None:
        atomic_write_bytes(out / "plots/listener.png", png)
        files.append("plots/listener.png")
    png = action_spectra_png([s.name for s in sources], list(bands_hz), [s.band_la_db for s in sources],
                             [s.laeq_db for s in sources])
    if png is not None:
        atomic_write_bytes(out / "plots/action_spectra.png", png)
        files.append("plots/action_spectra.png")
    png, map_id = action_maps_png(maps_dir, poses_dir, scenes_dir, sources)
    if png is not None:
        atomic_write_bytes(out / "plots/listener_maps.png", png)
        files.append("plots/listener_maps.png")
    table_rows = [{"action": a, "model": m, **{k: v[k] for k in ("mae_laeq_db", "bias_laeq_db", "mae_lafmax_db",
                                                                  "n_pairs", "n_scenes")},
                   "mae_laeq_ci95_low": v["mae_laeq_ci95"][0], "mae_laeq_ci95_high": v["mae_laeq_ci95"][1]}
                  for a, e in summary.items() for m, v in e["models"].items()]
    cols = ("action", "model", "mae_laeq_db", "mae_laeq_ci95_low", "mae_laeq_ci95_high", "bias_laeq_db",
            "mae_lafmax_db", "n_pairs", "n_scenes")
    atomic_write_bytes(out / "tables/listener.csv", to_csv(table_rows, cols))
    atomic_write_bytes(out / "tables/listener.md", to_markdown(table_rows, cols).encode())
    grow = [{"model": m, **v} for m, v in gains.items()]
    gcols = ("model", *keys, "mean")
    atomic_write_bytes(out / "tables/gains.csv", to_csv(grow, gcols))
    atomic_write_bytes(out / "tables/gains.md", to_markdown(grow, gcols).encode())
    files += ["tables/listener.csv", "tables/listener.md", "tables/gains.csv", "tables/gains.md"]
    log.info("evaluate listener: %d pairs x %d actions; octave shortcut MAE %s dB", len(pairs), len(sources),
             ", ".join(f"{a} {e['shortcut']['mae_db']:.2f}" for a, e in summary.items() if "shortcut" in e))
    entry = {"actions": summary, "gains_mae_db": gains, "gain_keys": list(keys), "bands_hz": list(bands_hz),
             "reference": reference, "reference_reason": why, "primary": primary, "best": best, "map_id": map_id,
             "n_pairs": len(pairs), "sources": {s.name: {"laeq_1m_db": s.laeq_db, "lafmax_1m_db": s.lafmax_db,
                                                         "band_la_1m_db": s.band_la_db.tolist(),
                                                         "duration_s": s.duration_s, "sample_rate": s.sample_rate}
                                                for s in sources}}
    return jsonable(entry), files


def scene_mesh(scenes_dir: str | Path | None, scene_id: str):
    """The scene's mesh for the walls of the map pictures, or None when the scenes folder is not given."""
    if scenes_dir is None:
        return None
    from anavi.stages.common import load_scene_mesh, read_scenes

    for s in read_scenes(scenes_dir).to_pylist():
        if s["scene_id"] == scene_id:
            return load_scene_mesh(Path(scenes_dir) / s["mesh_path"], s["mesh_sha256"], scene_id)
    return None
