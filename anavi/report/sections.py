"""The report's sections on the models and what they were trained on: the models on the held-out test
scenes (with the label-noise ceiling), against the distance baselines, where the errors are, ablations,
simulated labels vs the paper, acoustic maps, training and provenance.  Each takes the
:class:`~anavi.report.inputs.ReportInputs` and returns its blocks; a section whose stage has not run says
:data:`NOT_RUN`.  The recordings and planning sections are in :mod:`anavi.report.recordings_section` and
:mod:`anavi.report.planning_section`; the summary and the order of the sections in :mod:`anavi.report.build`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

import yaml

from anavi.evaluation.metrics import EPS_DB_KEYS, PAPER_MODES_DB, eps_key, fmt, label_noise_ceiling
from anavi.evaluation.plots import ablation_groups
from anavi.report.blocks import Block, Bullets, Code, Figure, Heading, Para, Table, long_table, table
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
    out += long_table(table(rows, BASE_COLUMNS, BASE_HEADERS, caption="vs_baselines"),
                      "Against the distance baselines: every model and baseline")
    return out



_GROUP_WORDS = {"line_of_sight": "line of sight", "no_line_of_sight": "no line of sight", "same_room": "same room",
                "other_room": "other room"}


def _group_words(g: str) -> str:
    """A breakdown group's key in words: ``0_2m`` -> ``0–2 m``, ``10m_up`` -> ``≥ 10 m``, ``line_of_sight`` -> ..."""
    if g in _GROUP_WORDS:
        return _GROUP_WORDS[g]
    if (hit := re.fullmatch(r"(\d+(?:\.\d+)?)_(\d+(?:\.\d+)?)m", g)):
        return f"{hit.group(1)}–{hit.group(2)} m"
    if (hit := re.fullmatch(r"(\d+(?:\.\d+)?)m_up", g)):
        return f"≥ {hit.group(1)} m"
    return g


def _pivot(m: Mapping[str, Any], name: str, key: str = "mae_db") -> Table:
    groups = list(next(iter(m["models"].values()))[name])
    n = next(iter(m["models"].values()))[name]
    heads = ("model", *[f"{_group_words(g)} (N={n[g]['n']})" for g in groups])
    rows = tuple((r, *[fmt(e[name][g][key], key) for g in groups]) for r, e in m["models"].items())
    return Table(heads, rows, (False, *[True] * len(groups)), caption=name)



def _by_group(m: Mapping[str, Any], name: str, key: str = "mae_db") -> Table:
    """:func:`_pivot` transposed: one row per group (e.g. per scene, a long list), one column per model (dB)."""
    first = next(iter(m["models"].values()))[name]
    heads = ({"by_scene": "scene"}.get(name, "group"), "samples", *[f"{r}: MAE (dB)" for r in m["models"]])
    rows = tuple((g, str(first[g]["n"]), *[fmt(e[name][g][key], key) for e in m["models"].values()]) for g in first)
    return Table(heads, rows, (False, True, *[True] * len(m["models"])), caption=name)


def _breakdown_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    out: list[Block] = [Heading(2, "Where the errors are"),
                        Para("MAE (dB) per group of test samples; N is the group's size.")]
    titles = {"by_distance": "By distance (m)", "by_line_of_sight": "Line of sight vs not",
              "by_same_room": "Same room vs not", "by_scene": "Per test scene"}
    for name, title in titles.items():
        out.append(Heading(3, title))
        out += (long_table(_by_group(m, name), f"Where the errors are: {title.lower()}") if name == "by_scene"
                else [_pivot(m, name)])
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



MAP_MODEL_COLUMNS = ("model", "n_maps", "n_cells", "mae_db", "rmse_db", "bias_db", "loud_cells_true", "loud_cells_pred",
                     "loud_cells_both", "loud_precision", "loud_recall")
MAP_MODEL_HEADERS = ("model", "maps", "cells", "MAE (dB)", "RMSE (dB)", "bias, model − simulator (dB)",
                     "loud cells, simulator", "loud cells, model", "loud cells, both", "precision of loud cells",
                     "recall of loud cells")
MAP_ROW_COLUMNS = ("map_id", "kind", "model", "spacing_m", "n_cells", "mae_db", "rmse_db", "bias_db", "loud_cells_true",
                   "loud_cells_pred", "loud_cells_both", "loud_precision", "loud_recall")
MAP_ROW_HEADERS = ("map", "kind", "model", "cell spacing (m)", "cells", "MAE (dB)", "RMSE (dB)",
                   "bias, model − simulator (dB)", "loud cells, simulator", "loud cells, model", "loud cells, both",
                   "precision of loud cells", "recall of loud cells")


def _maps_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Acoustic maps")]
    if not inp.maps:
        return out + [Para(f"Acoustic maps: {NOT_RUN}.")]
    mark = fmt(inp.maps.get("mark_db", 96.0), "_db")
    rows = [_loud_na(r) for r in inp.maps.get("maps", [])]
    out.append(Para("Each simulator map of the `maps` stage (fixed listener: the robot at every coarse cell, each "
                    "with its own panorama; fixed robot: one panorama, the listener at every cell) beside the maps "
                    f"of {', '.join(f'`{m}`' for m in inp.maps.get('models', [])) or 'no model'} on the same cells. "
                    "Error = model − simulator (dB) over the cells where both have a value."))
    spacing = _spacing_sentence(rows, inp.params.get("maps") or {})
    if spacing:
        out.append(Para(spacing))
    out.append(Para(f"**Loud cells** are cells at or above {mark} dB (the paper's mark). Precision: of the cells the "
                    "model calls loud, the share the simulator also finds loud (n/a when the model calls none loud); "
                    "recall: of the simulator's loud cells, the share the model also calls loud (n/a when the "
                    "simulator has none). Both come with their counts."))
    by_model = []
    for k, v in inp.maps.get("by_model", {}).items():
        mine = [r for r in rows if r.get("model") == k]
        loud = {c: v.get(c, sum(r.get(c) or 0 for r in mine)) for c in ("loud_cells_true", "loud_cells_pred",
                                                                         "loud_cells_both")}
        by_model.append(_loud_na({"model": k, **v, **loud}))
    if by_model:
        out.append(table(by_model, MAP_MODEL_COLUMNS, MAP_MODEL_HEADERS, caption="maps_by_model"))
        out.append(Bullets(tuple(_loud_sentence(r, mark) for r in by_model)))
    if rows:
        out += long_table(table(rows, MAP_ROW_COLUMNS, MAP_ROW_HEADERS, caption="maps"), "Acoustic maps: every map")
    for name, png in sorted(inp.map_figures.items()):
        out.append(Figure(f"maps_{name}", f"Acoustic map `{name.removesuffix('.png')}`: simulator and models "
                          f"(cells ≥ {mark} dB outlined), error maps below.", png))
    return out


def _spacing_sentence(rows: list[dict[str, Any]], cfg: Mapping[str, Any]) -> str | None:
    """The cell spacing actually used per scene (m) against ``maps.spacing_m`` and why they differ."""
    per = {}
    for r in rows:
        if _finite(r.get("spacing_m")):
            per.setdefault(r.get("scene_id") or r.get("map_id", "").split("-")[0], r["spacing_m"])
    asked, cap = cfg.get("spacing_m"), cfg.get("max_cells_per_scene")
    if not per:
        return None
    used = "; ".join(f"`{sid}` {v:.2f} m" for sid, v in per.items())
    if asked is None:
        return f"**Cell spacing actually used** (m between neighbouring cells): {used}."
    text = (f"**Cell spacing.** `maps.spacing_m` asks for {asked:.2f} m between cells; the lattice is "
            f"widened one navigability cell at a time until at most `maps.max_cells_per_scene` = {cap} cells "
            f"remain per scene (the stage's time budget: one simulation and one panorama per cell), so the spacing "
            f"actually used is {used}.")
    if all(abs(v - asked) < 1e-9 for v in per.values()):
        text = f"**Cell spacing.** {used}: `maps.spacing_m` as asked (at most {cap} cells per scene)."
    return text


def _loud_sentence(r: Mapping[str, Any], mark: str) -> str:
    """Why a model's loud-cell precision and recall are what they are, with their counts."""
    t, p, b = (int(r.get(k) or 0) for k in ("loud_cells_true", "loud_cells_pred", "loud_cells_both"))
    name = f"`{r['model']}`"
    if not t and not p:
        return (f"{name}: precision and recall n/a: neither the simulator nor the model has a cell ≥ {mark} dB on "
                "these maps, so there is no loud cell to find or to miss.")
    prec = (f"precision {fmt(r.get('loud_precision'))} ({b} of the {p} cells it calls loud are loud in the simulator)"
            if p else "precision n/a (it calls no cell loud)")
    rec = (f"recall {fmt(r.get('loud_recall'))} ({b} of the simulator's {t} loud cells)" if t
           else "recall n/a (the simulator has no loud cell on these maps)")
    return f"{name}: {prec}; {rec}."


def _loud_na(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` with precision None (n/a) without loud model cells and recall None without loud simulator cells."""
    r = dict(row)
    if not r.get("loud_cells_pred") or not _finite(r.get("loud_precision")):
        r["loud_precision"] = None
    if not r.get("loud_cells_true") or not _finite(r.get("loud_recall")):
        r["loud_recall"] = None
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
