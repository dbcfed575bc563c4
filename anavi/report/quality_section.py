"""The report's sections on the quality of the data and the models (what they are worth): the labels' fidelity, bias and
noise; the pretrained encoder; how to read the models' numbers (their encoders, the baselines' biases, the
split's difference).  The claim itself is :mod:`anavi.report.claims_section`.

Pure functions of the pipeline's outputs (``labels/summary.json``, ``pretrain/summary.json``, the
evaluate stage's metrics and the train runs' summaries) -> report blocks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from anavi.evaluation.metrics import fmt
from anavi.report.blocks import Block, Figure, Heading, Para, table

__all__ = ["bias_sentences", "encoder_sentence", "encoders_paragraph", "labels_section", "pretrain_section",
           "split_difference"]

_TYPES = {"line_of_sight": "line of sight", "same_room": "same room, no line of sight", "other_room": "other room"}


def _f(x: Any, key: str = "_db") -> str:
    return fmt(x, key)


# ------------------------------------------------------------------------------------------- labels
def labels_section(labels: Mapping[str, Any] | None, rir: Mapping[str, Any] | None) -> list[Block]:
    """Label fidelity per split, the calibration of the cheap labels and the measured noise."""
    out: list[Block] = [Heading(2, "Labels: fidelity, bias and noise")]
    if not labels:
        return [*out, Para("not run")]
    fids = (rir or {}).get("fidelities", {})
    rows = []
    for split, s in sorted((labels.get("splits") or {}).items(), key=lambda kv: ("train", "val", "test").index(kv[0])):
        f = fids.get(s["fidelity"], {})
        rows.append({"split": split, "fidelity": s["fidelity"], "rays": f.get("rays"),
                     "ray_depth": f.get("ray_depth") or (rir or {}).get("rlr", {}).get("indirect_ray_depth"),
                     "calls": f.get("calls"), "n": s["n_samples"], "mean_db": s.get("max_db_mean")})
    out.append(table(rows, ("split", "fidelity", "rays", "ray_depth", "calls", "n", "mean_db"),
                     ("split", "fidelity", "rays", "ray depth", "calls per label", "samples", "mean label (dB)"),
                     caption="label_fidelity"))
    recip = ("every simulated pair also gives its swapped sample (robot and listener exchanged: the same IR "
             "by acoustic reciprocity, the panorama rendered at the listener's place); "
             if labels.get("reciprocity") else "")
    out.append(Para(f"{labels.get('n_pairs', '?')} simulated pairs give {labels.get('n_samples', '?')} labelled "
                    f"samples: {recip}the training labels are made cheaply and the test labels at the reference "
                    "setting, which the models are judged against. The two checks below were simulated in this "
                    "run, beside the labels."))
    cal = labels.get("calibration")
    if cal:
        brow = [{"path": _TYPES.get(t, t), "n": b["n_pairs"], "bias_db": b["mean_db"], "se_db": b["se_db"],
                 "fit_db": cal["fit_db"].get(t)} for t, b in cal["bias_db"].items() if t != "all"]
        out.append(table(brow, ("path", "n", "bias_db", "se_db", "fit_db"),
                         ("path type", "pairs", "reference - cheap (dB)", "± se (dB)", "correction fitted on half A (dB)"),
                         caption="calibration"))
        verdict = ("applied to the cheap labels" if cal["applied"] else "not applied")
        out.append(Para(f"**Calibration.** {cal['n_pairs']} train pairs were simulated at both fidelities "
                        f"(`{cal['cheap']}` and `{cal['reference']}`). The per-path-type correction, fitted on "
                        f"{cal['n_fit']} pairs, is {verdict}: it {cal['reason']} on the other {cal['n_holdout']} "
                        f"(mean |reference - cheap| {_f(cal['mae_raw_db'])} dB without it, "
                        f"{_f(cal['mae_corrected_db'])} dB with it)."))
    else:
        out.append(Para("**Calibration.** Not measured (no calibration pairs): the cheap labels are used as simulated."))
    noise = labels.get("noise") or {}
    if noise:
        nrows = []
        for fid, n in noise.items():
            lo, hi = n.get("label_sd_ci_db") or (None, None)
            nrows.append({"fidelity": fid, "calls": n["calls"], "n_pairs": n["n_pairs"], "dof": n["dof"],
                          "call_sd_db": n["call_sd_db"], "label_sd_db": n["label_sd_db"], "lo_db": lo, "hi_db": hi})
        out.append(table(nrows, ("fidelity", "calls", "n_pairs", "dof", "call_sd_db", "label_sd_db", "lo_db", "hi_db"),
                         ("fidelity", "calls per label", "pairs", "degrees of freedom", "one call: sd (dB)", "label: sd (dB)",
                          "95 % low (dB)", "95 % high (dB)"), caption="label_noise_measured"))
        test_fid = (labels.get("splits") or {}).get("test", {}).get("fidelity")
        t = noise.get(test_fid)
        if t:
            out.append(Para(f"**Measured noise.** Each noise pair got more engine calls on its context (distinct draws "
                            f"of the random rays); their pooled spread is the noise. The test labels (`{test_fid}`, "
                            f"mean of {t['calls']} calls) carry a random error of sd {_f(t['label_sd_db'])} dB (95 % "
                            f"interval {_f((t.get('label_sd_ci_db') or [None])[0])}-"
                            f"{_f((t.get('label_sd_ci_db') or [None, None])[1])} dB): no model can be scored more "
                            "precisely than that (the label-noise ceiling of the models section)."))
    return out


# ------------------------------------------------------------------------------------------ pretrain
def pretrain_section(pretrain: Mapping[str, Any] | None, picture: bytes | None) -> list[Block]:
    """What the encoder learned from the renders (RGB-only validation) against trivial predictors."""
    out: list[Block] = [Heading(2, "The pretrained encoder")]
    if not pretrain:
        return [*out, Para("not run (no model uses `weights: sim`)")]
    m = pretrain.get("metrics") or {}
    h, w = pretrain.get("image_size", ["?", "?"])
    out.append(Para(
        f"No ImageNet file is needed: the `pretrain` stage trained the models' ResNet-18 on "
        f"{pretrain.get('n_train_panoramas')} train panoramas ({h} x {w} px) to predict every pixel's depth and "
        f"category from RGB, depth or RGB-D (one checkpoint serves all three inputs). On "
        f"{pretrain.get('n_val_panoramas')} validation panoramas, from **RGB alone** it predicts depth with a mean "
        f"error of {_f(m.get('val_depth_mae_m'), 'x')} m (the training mean depth: {_f(m.get('val_depth_mae_m_trivial'), 'x')} m) "
        f"and the category of {_f(m.get('val_category_acc'), 'x')} of the pixels (the most frequent category: "
        f"{_f(m.get('val_category_acc_trivial'), 'x')}). Models with `weights: sim` start from it."))
    if picture:
        out.append(Figure("pretrain_predictions.png", "Validation panoramas: RGB input, true and predicted depth "
                          "(0-10 m), true and predicted category, predicted from RGB alone.", picture))
    return out


# ------------------------------------------------------------------------------------------- vision
def encoder_sentence(spec: Mapping[str, Any] | None) -> str:
    """How a model's image encoder was set up, in words."""
    if not spec:
        return "n/a"
    name = spec.get("name", "")
    if not (name.startswith(("pano", "look")) or name == "ego"):
        return "no image"
    weights = {"sim": "pretrained on our renders", "imagenet": "ImageNet weights",
               "none": "random initialisation"}.get(spec.get("weights", "none"), spec.get("weights"))
    mode = "frozen" if spec.get("frozen") else "trained end to end"
    return f"{weights}, {mode}"


def _names(runs: list[str]) -> str:
    return ", ".join(f"`{r}`" for r in runs)


def _image_model(network: str) -> bool:
    return network.startswith(("pano", "look")) or network == "ego"


def encoders_paragraph(metrics: Mapping[str, Any], specs: Mapping[str, Mapping[str, Any] | None]) -> str | None:
    """One plain sentence per encoder setup of the evaluated image models (weights and training mode, read
    from each run's spec: ``specs`` run -> the train summary's ``spec``); None when no image model was evaluated."""
    groups: dict[str, list[str]] = {}
    for run, m in metrics["models"].items():
        if _image_model(m.get("network", "")):
            spec = specs.get(run)
            groups.setdefault(encoder_sentence(spec) if spec else "unknown (no train summary)", []).append(run)
    if not groups:
        return None
    parts = [f"{_names(runs)}: {how}" for how, runs in groups.items()]
    text = ("**Image encoders** (each model's ResNet-18, from its spec): " + "; ".join(parts) + ". Frozen: "
            "the encoder's weights stay as loaded and only the layers after it are trained; trained end to end: "
            "the encoder is fine-tuned with them.")
    random_frozen = groups.get("random initialisation, frozen", [])
    if random_frozen:
        text += (f" {_names(random_frozen)} see the images through fixed random features, so how they compare "
                 "with the distance baselines says nothing about what vision is worth.")
    return text


#: what each distance baseline is, and so why it is biased where it is (by network name)
BASELINE_CAUSES = {
    "heuristic": ("it is the free-field 1/r law 120 − 20 log10(r) dB with a fixed source level (120 dB at 1 m): it "
                  "ignores the room's reverberant field and walls and knows nothing of the simulated source's level"),
    "dislinreg": ("it is a straight line in distance fitted to the training labels, so it is unbiased on the "
                  "training scenes and its test bias is the difference between the training and test scenes' "
                  "levels at equal distance"),
    "dirdismlp": ("it is a small network on direction and distance fitted to the training labels, so its test bias "
                  "is mostly the difference between the training and test scenes' levels"),
}


#: |bias| / MAE from which a baseline's error is called mostly a constant offset
OFFSET_SHARE = 0.8


def bias_sentences(metrics: Mapping[str, Any]) -> list[str]:
    """The test bias (mean prediction − label, dB) of each distance baseline, its sign in words and its cause."""
    out = []
    split = metrics.get("split", "test")
    for run, m in metrics["models"].items():
        cause = BASELINE_CAUSES.get(m.get("network", ""))
        b = m.get("bias_db")
        if cause is None or b is None:
            continue
        way = "too loud" if b > 0 else "too quiet" if b < 0 else "neither too loud nor too quiet"
        share = abs(b) / m["mae_db"] if m.get("mae_db") else None
        offset = (f"; |bias| is {fmt(share)} of its MAE, so its error is mostly this constant offset"
                  if share is not None and share >= OFFSET_SHARE else "")
        out.append(f"`{run}` predicts {way} on the `{split}` split: bias {b:+.2f} dB (mean prediction − label over "
                   f"{m['n']} samples), MAE {fmt(m['mae_db'], '_db')} dB; {cause}{offset}.")
    return out


def split_difference(metrics: Mapping[str, Any]) -> dict[str, Any] | None:
    """The test bias of every fitted model (all but the heuristic) and the mean labels per split.

    Returns
    -------
    ``{"runs", "sign" (+1, -1 or 0: mixed), "low_db", "high_db", "mean_db": {split: mean label}, "test_minus_val_db"}``,
    or None without fitted models or label means.
    """
    split = metrics.get("split", "test")
    bias = {r: m["bias_db"] for r, m in metrics["models"].items()
            if m.get("network") != "heuristic" and m.get("bias_db") is not None}
    means = {k: v.get("mean_db") for k, v in (metrics.get("labels") or {}).items() if k != "all"}
    if not bias or means.get(split) is None or means.get("val") is None:
        return None
    signs = {math.copysign(1, b) if b else 0 for b in bias.values()}
    return {"runs": list(bias), "sign": int(signs.pop()) if len(signs) == 1 else 0, "low_db": min(bias.values()),
            "high_db": max(bias.values()), "mean_db": means, "test_minus_val_db": means[split] - means["val"],
            "split": split}


def split_sentence(metrics: Mapping[str, Any]) -> str | None:
    """In words: whether every fitted model is biased the same way on test, and the val / test label means."""
    d = split_difference(metrics)
    if d is None:
        return None
    split, mean = d["split"], d["mean_db"]
    diff = d["test_minus_val_db"]
    quieter = "quieter" if diff < 0 else "louder"
    means = (f"the `{split}` labels average {fmt(mean[split], '_db')} dB against {fmt(mean['val'], '_db')} dB on "
             f"`val` ({split} − val {diff:+.2f} dB"
             + (f"; `train` {fmt(mean['train'], '_db')} dB" if mean.get("train") is not None else "") + ")")
    if d["sign"]:
        way = "too loud" if d["sign"] > 0 else "too quiet"
        if diff * d["sign"] < 0:  # quieter test scenes and too loud predictions, or the reverse
            why = (f"in line with the split: the `{split}` scenes are {quieter} than the ones the models were fitted "
                   f"and selected on ({means}). A shared bias is a property of the split, not of one model.")
        else:
            why = f"which the split's mean labels do not explain ({means})."
        return (f"**Every fitted model is biased the same way on `{split}`:** all {len(d['runs'])} predict {way} "
                f"(bias {d['low_db']:+.2f} to {d['high_db']:+.2f} dB), {why}")
    n_up = sum(1 for r in d["runs"] if metrics["models"][r]["bias_db"] > 0)
    return (f"**Bias on `{split}`.** The fitted models' biases range from {d['low_db']:+.2f} to {d['high_db']:+.2f} dB "
            f"({n_up} of {len(d['runs'])} too loud): not one shared direction. For scale, {means}.")
