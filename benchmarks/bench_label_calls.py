"""How many engine calls a test label needs: the claims' interval width with K = 1, 2, 3 calls per pair.

On a built project whose test labels were made with 3 reference calls per pair (``rir.fidelities.reference.calls:
3``; ``--project DIR``, default the repository's ``data/``), every test pair's label is recomputed from its first
K calls (``max_db`` of each call's IR, the mean over calls, plus the labels stage's bias correction), and the
pre-registered claims of ``data/evaluate/predictions.parquet`` (the same predictions: no model sees a test label)
are recomputed against those labels with :func:`anavi.evaluation.claims.vision_claims` (the same seed, so the
same scene resamples for every K).

Label noise is paired (both models are scored against the same noisy label), so it widens the interval of R
only through ``|e + n|``; with calls averaging independent noise of variance ``s^2``, the width follows
``w(K)^2 = w_inf^2 + c / K`` and the least-squares fit over K = 1, 2, 3 extrapolates the width that infinitely
clean labels would give (``w_inf``).  The width used is ``2 * 1.96 * se(log R)`` (the cluster-robust delta-method
standard error that the studentised bootstrap scales, free of Monte-Carlo error); the bootstrap interval's own
width is shown beside it.  The chosen K is the smallest whose width is within 5 % of ``w_inf`` (either way: noise
common to both models' errors can narrow it) for every primary comparison, on all pairs and on the pairs without line of sight.

Run from the repository root after ``make repro`` with 3 reference calls:
``.venv/bin/python benchmarks/bench_label_calls.py [--project DIR]`` (about 2 minutes: it decodes every test IR).
Writes the ``label_calls`` section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _results import machine, update_section  # noqa: E402

from anavi.acoustics.ir_codec import decode_ir  # noqa: E402
from anavi.acoustics.labels import max_db, parameter_keys  # noqa: E402
from anavi.config import load_params  # noqa: E402
from anavi.evaluation.claims import _log_ratio_se, pair_errors, scene_sums, vision_claims  # noqa: E402
from anavi.io import read_dataset, read_table, samples_dir  # noqa: E402
from anavi.schemas import PREDICTIONS, RIR, labels_schema  # noqa: E402

TOLERANCE = 0.05  # the interval may be this much wider than with infinitely clean labels


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def per_call_max_db(project: Path, labels_cfg) -> pd.DataFrame:
    """(pair sample_id, scene_id, call, max_db) of every test IR of ``project/data/rir``."""
    table = read_dataset(samples_dir(project / "data" / "rir"), RIR, partition={"split": "test"})
    meta = table.drop_columns(["ir_pcm"]).to_pandas()
    pcm = table.column("ir_pcm")
    vals = np.empty(len(meta))
    for i, row in enumerate(meta.itertuples()):
        ir = decode_ir(pcm[i].values.to_numpy(zero_copy_only=False), row.ir_scale, row.ir_length)
        vals[i] = max_db(ir, labels_cfg, where=f"sample {row.sample_id} call {row.call}")
        if i % 500 == 0:
            _log(f"  max_db of test IR {i}/{len(meta)}")
    return pd.DataFrame({"sample_id": meta.sample_id, "scene_id": meta.scene_id, "call": meta.call,
                         "max_db": vals})


def widths(claims: dict, preds: dict[str, np.ndarray], labels: np.ndarray, samples: pd.DataFrame,
           subset: str) -> dict[str, tuple[float, float, float]]:
    """primary run -> (2 * 1.96 * se(log R), bootstrap interval width, R) of one claims family."""
    mask = np.ones(len(samples), dtype=bool) if subset == "all_pairs" else ~samples.line_of_sight.to_numpy()
    ref = claims["reference"]
    sid, sc = samples.sample_id.to_numpy()[mask], samples.scene_id.to_numpy()[mask]
    t = np.clip(labels[mask], 0, 128)
    err = {r: pair_errors(sid, sc, np.abs(np.clip(preds[r][mask], 0, 128) - t)) for r in (*claims["primary"], ref)}
    _, sb, _ = scene_sums(err[ref].scene_id, err[ref].abs_err_db)
    out = {}
    for run, comp in claims[subset]["comparisons"].items():
        _, sa, _ = scene_sums(err[run].scene_id, err[run].abs_err_db)
        lo, hi = comp["ci95"]
        out[run] = (float(2 * 1.96 * _log_ratio_se(sa, sb)), float(hi - lo), float(comp["ratio"]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--project", type=Path, default=ROOT, help="built project (its data/ and params.yaml)")
    ap.add_argument("--write", action=argparse.BooleanOptionalAction, default=True, help="update RESULTS.md")
    args = ap.parse_args()
    project = args.project.resolve()
    params = load_params(project / "params.yaml")
    evaluation = json.loads((project / "data" / "evaluate" / "evaluation.json").read_text())
    claims0 = evaluation["claims"]
    calls = per_call_max_db(project, params.labels)
    n_calls = calls.groupby("sample_id").call.nunique()
    k_max = int(n_calls.min())
    if k_max < 2:
        raise SystemExit(f"{project}/data/rir: test pairs have {k_max} call(s); rebuild with "
                         "rir.fidelities.reference.calls: 3 to measure")
    labels = read_dataset(samples_dir(project / "data" / "labels"), labels_schema(parameter_keys(params.labels)), partition={"split": "test"})
    labels = labels.select(["sample_id", "bias_correction_db", "max_db"]).to_pandas().set_index("sample_id")
    pred = read_table(project / "data" / "evaluate" / "predictions.parquet", PREDICTIONS).to_pandas()
    runs = sorted(set(claims0["primary"]) | {claims0["reference"]})
    first = pred[pred.model == runs[0]].sort_values("sample_id").reset_index(drop=True)
    preds = {r: pred[pred.model == r].sort_values("sample_id").pred_db.to_numpy() for r in runs}
    pair_of = first.sample_id.str.replace(r"-swap$", "", regex=True)
    # per-call noise: the pooled within-pair sd of one call's max_db
    wide = calls.pivot(index="sample_id", columns="call", values="max_db").iloc[:, :k_max]
    call_sd = float(np.sqrt(wide.var(axis=1, ddof=1).mean()))
    rows: dict[str, dict[int, dict[str, tuple[float, float, float]]]] = {"all_pairs": {}, "no_line_of_sight": {}}
    check = None
    for k in range(1, k_max + 1):
        lab_k = wide.iloc[:, :k].mean(axis=1) + labels.bias_correction_db.reindex(wide.index)
        y = lab_k.reindex(pair_of).to_numpy()
        if k == k_max:
            check = float(np.abs(y - first.true_db.to_numpy()).max())
        claims = vision_claims(first.sample_id, first.scene_id, y, preds, first.line_of_sight,
                               claims0["primary"], [claims0["reference"]], {claims0["reference"]: 0.0},
                               seed=params.evaluate.seed, alpha=params.evaluate.alpha,
                               mc_tol=params.evaluate.mc_tol, min_boot=params.evaluate.bootstrap)
        for subset in rows:
            rows[subset][k] = widths(claims, preds, y, first, subset)
        _log(f"K={k}: {json.dumps({s: rows[s][k] for s in rows})}")
    ks = np.arange(1, k_max + 1)
    lines = ["| pairs | model vs " + claims0["reference"] + " | " +
             " | ".join(f"width K={k} (bootstrap), R" for k in ks) + " | width, clean labels (fit) | "
             + " | ".join(f"excess K={k}" for k in ks) + " |",
             "|---|---|" + "---:|" * (2 * k_max + 1)]
    ok_k = []
    for subset, per_k in rows.items():
        for run in claims0["primary"]:
            w = np.array([per_k[k][run][0] for k in ks])
            _, w2_inf = np.polyfit(1.0 / ks, w ** 2, 1)
            w_inf = float(np.sqrt(max(w2_inf, 1e-12)))
            excess = w / w_inf - 1
            within = np.abs(excess) <= TOLERANCE
            ok_k.append(int(ks[np.argmax(within)]) if within.any() else k_max + 1)
            lines.append(f"| {subset.replace('_', ' ')} | {run} | "
                         + " | ".join(f"{per_k[k][run][0]:.3f} ({per_k[k][run][1]:.3f}), {per_k[k][run][2]:.3f}" for k in ks)
                         + f" | {w_inf:.3f} | " + " | ".join(f"{100 * e:+.1f} %" for e in excess) + " |")
    chosen = max(ok_k)
    n_pairs = len(wide)
    body = "\n".join([
        f"Written by `benchmarks/bench_label_calls.py`.  Machine: {machine()}.",
        (f"Project: {project.name}, {n_pairs} test pairs in {first.scene_id.nunique()} scenes, each labelled with "
        f"{k_max} reference calls ({params.rir.fidelities['reference'].rays} rays); one call's max_db noise sd "
        f"(pooled within pairs) {call_sd:.2f} dB, so the mean of K calls has sd {call_sd:.2f} / sqrt(K) dB.  The "
        f"labels with K = {k_max} equal the labels stage's to {check:.1e} dB."),
        "",
        *lines,
        "",
        "width: 2 x 1.96 x the cluster-robust standard error of log R over scenes (no Monte-Carlo error), in "
        "parentheses the studentised bootstrap interval's width (upper - lower, ratio units); width, clean labels: "
        "the fit w(K)^2 = w_inf^2 + c / K over K = 1.." + str(k_max) + " at 1 / K = 0; excess: w(K) / w_inf - 1; "
        "R: the MAE ratio with K-call labels.  Label noise enters both models' errors alike, so it can narrow the "
        "interval as well as widen it (and draws R towards 1): the criterion is |excess| <= "
        f"{100 * TOLERANCE:.0f} %.",
        f"**Chosen: K = {chosen}** (the smallest K whose width is within {100 * TOLERANCE:.0f} % of clean labels' for every "
        "primary comparison)." if chosen <= k_max else
        f"No K up to {k_max} is within {100 * TOLERANCE:.0f} % of clean labels for every primary comparison.",
    ])
    print(body)
    if args.write:
        update_section("label_calls", "Test labels: engine calls per pair vs the claims' interval width", body)


if __name__ == "__main__":
    main()
