"""The report's sections on the models and what they were trained on: the models on the held-out test
scenes (with the label-noise ceiling), against the distance baselines, where the errors are, ablations,
simulated labels vs the paper, acoustic maps, training and provenance.  Each takes the
:class:`~anavi.report.inputs.ReportInputs` and returns its blocks; a section whose stage has not run says
:data:`NOT_RUN`.  The recordings and planning sections are in :mod:`anavi.report.recordings_section` and
:mod:`anavi.report.planning_section`; the summary and the order of the sections in :mod:`anavi.report.build`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import yaml

from anavi.evaluation.metrics import EPS_DB_KEYS, PAPER_MODES_DB, eps_key, fmt, label_noise_ceiling
from anavi.evaluation.plots import ablation_groups
from anavi.report.blocks import Block, Code, Figure, Heading, Para, Table, table
from anavi.report.inputs import ReportInputs

__all__ = ["MODEL_HEADERS", "MODEL_TABLE", "NOT_RUN"]


NOT_RUN = "not run"



MODEL_TABLE = ("model", "network", "n", "mae_db", "rmse_db", "bias_db", "r2", "acc_1db", "acc_3db", "acc_5db")

MODEL_HEADERS = ("model", "network", "N", "MAE (dB)", "RMSE (dB)", "bias (dB)", "R²", "acc ≤1 dB", "acc ≤3 dB",
                 "acc ≤5 dB")



def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"



def _baseline_runs(metrics: Mapping[str, Any]) -> list[str]:
    return [b for b in metrics.get("baselines", []) if b in metrics["models"]]



def _strongest_baseline(metrics: Mapping[str, Any]) -> str | None:
    runs = _baseline_runs(metrics)
    return min(runs, key=lambda r: metrics["models"][r]["mae_db"]) if runs else None



def _noise_sentence(m: Mapping[str, Any]) -> tuple[str, dict[str, float]]:
    noise = m["label_noise"]
    if not noise.get("measured"):
        text = "**Label noise.** Not measured in this run (`rir.checks.noise_pairs` is 0): no ceiling is shown."
        return text, {k: float("nan") for k in EPS_DB_KEYS}
    sd = noise["sd_db"]
    lo, hi = noise["label_sd_ci_db"]
    acc = {}
    for k, e in EPS_DB_KEYS.items():
        key = eps_key(e)
        acc[k] = noise["perfect"][key] if key in noise["perfect"] else float(label_noise_ceiling([e], sd)["perfect"][0])
    res1 = noise["resimulation"].get(eps_key(1 / 128))
    per_pair = float(noise["n_calls_per_pair"])  # a mean over pairs: whole unless pairs differ
    per_pair_text = f"{per_pair:.0f}" if per_pair.is_integer() else f"{per_pair:.1f} (on average)"
    text = (f"**Label noise (measured).** {noise['n_pairs']} test pairs were simulated with "
            f"{per_pair_text} engine calls each at the test fidelity "
            f"(`{noise['fidelity']}`): one call's label spreads by sd {fmt(noise['call_sd_db'], '_db')} dB, so these "
            f"labels (the mean of {noise['calls']} calls) carry a random error of sd {fmt(sd, '_db')} dB "
            f"(95 % interval {fmt(lo, '_db')}-{fmt(hi, '_db')} dB). A predictor that knew the noise-free label "
            f"exactly would still score only P(|N(0, {fmt(sd, '_db')})| ≤ ε): **{fmt(acc['acc_1db'])} within 1 dB**, "
            f"{fmt(acc['acc_3db'])} within 3 dB, {fmt(acc['acc_5db'])} within 5 dB (the dashed curve in the figures)"
            + (f"; two simulations of the same pair agree within 1 dB in {fmt(res1)} of cases "
               f"(sd √2 × {fmt(sd, '_db')} dB)." if res1 is not None else "."))
    return text, acc



def _models_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    rows = [{"model": r, **e} for r, e in m["models"].items()]
    text, ceiling = _noise_sentence(m)
    out: list[Block] = [
        Heading(2, "Models on the held-out test scenes"),
        table(rows, MODEL_TABLE, MODEL_HEADERS, caption="models"),
        Para("MAE, RMSE and bias (prediction − label) in dB; R² = 1 − SS_res / SS_tot; acc ≤ x dB is the "
             "ε-accuracy |y − ŷ| ≤ x/128 (inclusive)."),
        Para(text),
        table([{"model": "label-noise ceiling (perfect predictor)", **ceiling}], ("model", *EPS_DB_KEYS),
              ("", "acc ≤1 dB", "acc ≤3 dB", "acc ≤5 dB"), caption="label_noise"),
    ]
    if "eps_accuracy" in inp.figures:
        out.append(Figure("eps_accuracy.png", "ε-accuracy of every model over the paper's ε grid plus 1, 3 and 5 dB "
                          "(log scale in dB); dashed: the label-noise ceiling.", inp.figures["eps_accuracy"]))
    grid_rows = [{"model": r, **e["eps_accuracy"]} for r, e in m["models"].items()]
    heads = ["model"] + [f"{e * 128:.3g} dB" for e in m["eps_grid"]]
    out.append(Heading(3, "ε-accuracy over the whole grid"))
    out.append(Para("Columns are ε in dB (the paper's normalised ε × 128): "
                    + ", ".join(f"{e:g}" for e in m["eps_grid"]) + " in normalised units."))
    out.append(table(grid_rows, ["model", *m["eps_keys"]], heads, caption="eps_accuracy"))
    if "distance_vs_db" in inp.figures:
        out.append(Figure("distance_vs_db.png", "Distance vs max dB: simulated labels (blue) and each model's "
                          "predictions (red), the paper's main figure.", inp.figures["distance_vs_db"]))
    return out



BASE_COLUMNS = ("model", "baseline", "ratio", "ci95", "mae_gain_db", "p_sign", "acc_1db_gain", "acc_3db_gain",
                "acc_5db_gain", "scenes")

BASE_HEADERS = ("model", "baseline", "MAE ratio", "95 % interval", "MAE difference (dB)", "sign-flip p",
                "Δacc ≤1 dB", "Δacc ≤3 dB", "Δacc ≤5 dB", "scenes better")



def _baselines_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    out: list[Block] = [Heading(2, "Against the distance baselines")]
    if not _baseline_runs(m):
        return out + [Para(f"Distance baselines: {NOT_RUN}.")]
    rows = []
    for r, e in m["models"].items():
        for b, c in e["vs_baselines"].items():
            lo, hi = c["ratio_ci95"]
            rows.append({"model": r, "baseline": b, "ratio": c["ratio"],
                         "ci95": "n/a" if lo is None else f"{fmt(lo)}–{fmt(hi)}", "mae_gain_db": c["mae_gain_db"],
                         "p_sign": c["p_sign"], "acc_1db_gain": c["acc_1db_gain"], "acc_3db_gain": c["acc_3db_gain"],
                         "acc_5db_gain": c["acc_5db_gain"], "scenes": f"{c['scenes_better']} of {c['n_scenes']}"})
    out.append(Para(f"Descriptive, no verdicts (those are the pre-registered claims'): MAE ratio = MAE(model) / "
                    f"MAE(baseline) over the {m.get('n_pairs', 'n/a')} independent test pairs (below 1: the model is "
                    f"more accurate), its 95 % interval a studentised bootstrap over the {m['n_scenes']} test scenes "
                    "(pairs of one scene are correlated); MAE difference = MAE(baseline) − MAE(model), dB; sign-flip p: "
                    "the exact randomisation test over scenes; Δacc: accuracy(model) − accuracy(baseline)."))
    out.append(table(rows, BASE_COLUMNS, BASE_HEADERS, caption="vs_baselines"))
    return out



def _pivot(m: Mapping[str, Any], name: str, key: str = "mae_db") -> Table:
    groups = list(next(iter(m["models"].values()))[name])
    n = next(iter(m["models"].values()))[name]
    heads = ("model", *[f"{g} (N={n[g]['n']})" for g in groups])
    rows = tuple((r, *[fmt(e[name][g][key], key) for g in groups]) for r, e in m["models"].items())
    return Table(heads, rows, (False, *[True] * len(groups)), caption=name)



def _breakdown_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    out: list[Block] = [Heading(2, "Where the errors are"),
                        Para("MAE (dB) per group of test samples; N is the group's size.")]
    titles = {"by_distance": "By distance (m)", "by_line_of_sight": "Line of sight vs not",
              "by_same_room": "Same room vs not", "by_scene": "Per test scene"}
    for name, title in titles.items():
        out += [Heading(3, title), _pivot(m, name)]
    out.append(Heading(3, "Accuracy within 3 dB, line of sight vs not"))
    out.append(_pivot(m, "by_line_of_sight", "acc_3db"))
    return out



def _ablations_section(inp: ReportInputs) -> list[Block]:
    """The ablations of ``make ablations`` (``params/ablations.yaml``) against the claims' reference, and any
    ablation group among the default's own models."""
    out: list[Block] = [Heading(2, "Ablations")]
    ab = inp.ablations
    if ab and (ab.get("claims") or {}).get("others"):
        cl = ab["claims"]
        ref, others = cl["reference"], cl["others"]
        rows = [{"model": r, "network": ab["models"][r]["network"], "val_mae_db": (ab.get("val_mae_db") or {}).get(r),
                 "mae_db": c["mae_db"], "ratio": c["ratio"],
                 "ci95": "n/a" if c["ci95"][0] is None else f"{fmt(c['ci95'][0])}–{fmt(c['ci95'][1])}",
                 "p_sign": c["p_sign"], "scenes": f"{c['scenes_better']} of {c['n_scenes']}"} for r, c in others.items()]
        out.append(Para(f"`make ablations` (`params/ablations.yaml`): each model trained like the default's (same "
                        f"data, encoder and seeds) and judged against the claims' reference `{ref}` on the same "
                        f"{cl['all_pairs']['n_pairs']} test pairs in {cl['all_pairs']['n_scenes']} scenes, with the "
                        "same statistics. Not pre-registered: intervals, no verdicts."))
        out.append(table(rows, ("model", "network", "val_mae_db", "mae_db", "ratio", "ci95", "p_sign", "scenes"),
                         ("model", "network", "validation MAE (dB)", "test MAE (dB)", f"R vs {ref}", "95 % interval",
                          "sign-flip p", "scenes better"), caption="ablations"))
    else:
        out.append(Para(f"The ablations of `params/ablations.yaml` (16/64/128-bin classifiers, depth and RGB-D "
                        f"variants of the paper's model, the direction-aware model without its auxiliary targets): "
                        f"{NOT_RUN} (`make ablations` runs them and adds them here)."))
    m = inp.metrics
    for title, runs in ablation_groups({r: e["network"] for r, e in m["models"].items()}).items():
        rows = [{"model": r, **m["models"][r]} for r in runs]
        out += [Heading(3, title), table(rows, MODEL_TABLE, MODEL_HEADERS, caption=f"ablation: {title}")]
    if "ablations" in inp.figures:
        out.append(Figure("ablations.png", "ε-accuracy of the ablation groups among the default's models.",
                          inp.figures["ablations"]))
    return out



LABEL_COLUMNS = ("series", "n", "mean_db", "sd_db", "p05_db", "p50_db", "p95_db", "min_db", "max_db", "modes",
                 "frac_ge_96db")

LABEL_HEADERS = ("labels", "N", "mean (dB)", "sd (dB)", "5 % (dB)", "median (dB)", "95 % (dB)", "min (dB)",
                 "max (dB)", "modes (dB)", "≥ 96 dB")



def _labels_section(inp: ReportInputs) -> list[Block]:
    labels = inp.metrics.get("labels") or {}
    out: list[Block] = [Heading(2, "Simulated labels vs the paper")]
    if not labels:
        return out + [Para(f"Label distribution: {NOT_RUN}.")]
    rows = []
    for s, d in labels.items():
        modes = " and ".join(fmt(x, "_db") for x in (d["mode1_db"], d["mode2_db"]) if x is not None) or "n/a"
        rows.append({"series": f"simulated, {s}", **d, "modes": modes})
    rows.append({"series": "paper (Matterport3D, 7,500 test samples)", "n": None, "mean_db": None, "sd_db": None,
                 "p05_db": None, "p50_db": None, "p95_db": None, "min_db": None, "max_db": None,
                 "modes": " and ".join(f"{x:g}" for x in PAPER_MODES_DB), "frac_ge_96db": None})
    out.append(table(rows, LABEL_COLUMNS, LABEL_HEADERS, caption="labels"))
    a = labels.get("all", next(iter(labels.values())))
    n_modes = sum(x is not None for x in (a["mode1_db"], a["mode2_db"]))
    out.append(Para(f"The paper's label histogram is bimodal, with modes near {PAPER_MODES_DB[0]:g} and "
                    f"{PAPER_MODES_DB[1]:g} dB (only the modes are published; n/a: not reported). The simulated labels "
                    f"here have {n_modes} mode(s) and {_pct(a['frac_ge_96db'])} of them reach 96 dB, the paper's "
                    f"loudness mark."))
    if "label_histogram" in inp.figures:
        out.append(Figure("label_histogram.png", "Simulated label distribution per split; dashed: the paper's modes.",
                          inp.figures["label_histogram"]))
    return out



def _maps_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Acoustic maps")]
    if not inp.maps:
        return out + [Para(f"Acoustic maps: {NOT_RUN}.")]
    mark = fmt(inp.maps.get("mark_db", 96.0), "_db")
    out.append(Para("Each simulator map of the `maps` stage (fixed listener: the robot at every coarse cell, each "
                    "with its own panorama; fixed robot: one panorama, the listener at every cell) beside the maps "
                    f"of {', '.join(f'`{m}`' for m in inp.maps.get('models', [])) or 'no model'} on the same cells. "
                    f"Error = model − simulator (dB) over the cells where both have a value; loud cells: ≥ {mark} dB; "
                    "agreement: share of cells where model and simulator agree on being loud (n/a where neither "
                    "has a loud cell: there is nothing to agree on)."))
    rows = [_loud_na(r) for r in inp.maps.get("maps", [])]
    by_model = []
    for k, v in inp.maps.get("by_model", {}).items():
        mine = [r for r in rows if r.get("model") == k]
        loud = {c: v.get(c, sum(r.get(c) or 0 for r in mine)) for c in ("loud_cells_true", "loud_cells_pred")}
        by_model.append(_loud_na({"model": k, **v, **loud}))
    if by_model:
        out.append(table(by_model, ("model", "n_maps", "n_cells", "mae_db", "rmse_db", "bias_db", "loud_cells_true",
                                    "loud_cells_pred", "loud_agreement"),
                         ("model", "maps", "cells", "MAE (dB)", "RMSE (dB)", "bias (dB)", "loud cells (sim)", "loud cells (model)",
                          "loud agreement"), caption="maps_by_model"))
        none = [r["model"] for r in by_model if r["loud_agreement"] is None]
        if none:
            out.append(Para(f"Loud agreement of {', '.join(f'`{x}`' for x in none)}: n/a, because neither the "
                            f"simulator nor the model has any cell ≥ {mark} dB on these maps."))
    if rows:
        out.append(table(rows, ("map_id", "kind", "model", "n_cells", "mae_db", "rmse_db", "bias_db",
                                "loud_cells_true", "loud_cells_pred", "loud_agreement"),
                         ("map", "kind", "model", "cells", "MAE (dB)", "RMSE (dB)", "bias (dB)", "loud (sim)",
                          "loud (model)", "agreement"), caption="maps"))
    for name, png in sorted(inp.map_figures.items()):
        out.append(Figure(f"maps_{name}", f"Acoustic map `{name.removesuffix('.png')}`: simulator and models "
                          f"(cells ≥ {mark} dB outlined), error maps below.", png))
    return out



def _loud_na(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` with its loud agreement None (n/a) when neither simulator nor model has a loud cell."""
    r = dict(row)
    if not (r.get("loud_cells_true") or r.get("loud_cells_pred")) or not _finite(r.get("loud_agreement")):
        r["loud_agreement"] = None
    return r



def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)



def _training_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Training")]
    if not inp.train:
        return out + [Para(f"Training summaries: {NOT_RUN}.")]
    rows = []
    for run, s in inp.train.items():
        spec = s.get("spec", {})
        rows.append({"model": run, "network": s.get("model", spec.get("name")), "weights": spec.get("weights"),
                     "frozen": str(spec.get("frozen")), "image": f"{spec.get('image_height')}x{spec.get('image_width')}",
                     "n_train": s.get("n_train"), "last_epoch": s.get("last_epoch"), "best_epoch": s.get("best_epoch"),
                     "best_val_mae_db": s.get("best_val_mae_db"), "device": s.get("device")})
    out.append(table(rows, ("model", "network", "weights", "frozen", "image", "n_train", "last_epoch", "best_epoch",
                            "best_val_mae_db", "device"),
                     ("model", "network", "weights", "frozen", "image (px)", "N train", "last epoch", "best epoch",
                      "val MAE (dB)", "device"), caption="train"))
    if inp.training_curves is not None:
        out.append(Figure("training_curves.png", "Validation MAE per epoch (from data/train/*/metrics.csv).",
                          inp.training_curves))
    return out



def _provenance_section(inp: ReportInputs) -> list[Block]:
    c = inp.code
    out: list[Block] = [Heading(2, "Provenance")]
    out.append(Para(f"Code: anavi {c.get('anavi', 'unknown')}, source files `{c.get('source_sha256', 'unknown')}` "
                    "(SHA-256 of the package's files; `dvc.lock` names the code of every stage). Generated by "
                    "`anavi report` from the outputs of the pipeline's stages only (data/evaluate, data/train, "
                    "data/labels, data/recordings, data/plan); the time and host of each stage's run are in its "
                    "run record (`data/<stage>.run.json`), not here."))
    lock = c.get("lock_sha256")
    out.append(Para(f"Environment: `requirements.lock` `{lock}` (SHA-256; `make install` installs exactly its versions "
                    "and hashes, for CPython 3.11 on Linux x86-64)." if lock else
                    "Environment: no `requirements.lock` beside the params (an environment not installed by "
                    "`make install`; its versions are not recorded)."))
    if inp.params:
        out.append(Para("The params that produced them (`params.yaml`, validated):"))
        out.append(Code(yaml.safe_dump(inp.params, sort_keys=False, default_flow_style=None, width=100), "yaml"))
    return out
