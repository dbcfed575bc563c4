"""The report's claim: do the models that see beat the best model that only knows the distance?

The paper's claim is that visual features beat distance-based baselines.  This section states this run's
evidence for it as ``evaluation.json``'s ``claims`` hold it (:func:`anavi.evaluation.claims.vision_claims`):
the reference chosen on the validation split, the pre-registered primary models (``evaluate.primary``), the
MAE ratio over independent test pairs with its scene-bootstrap interval, Holm's adjustment, the sign-flip
test over scenes and "k of N scenes"; the same on pairs without line of sight; every other model with the
same numbers and no verdict.  Then every model's MAE, seed spread, the share of the map's geometry it
recovers and the 0/360-degree seam.  Pure: metrics in, report blocks out.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from anavi.evaluation.metrics import fmt
from anavi.report.blocks import Block, Bullets, Heading, Para, table

__all__ = ["REFERENCE_MODELS", "VERDICT_WORDS", "claim_sentence", "claim_summary", "claims_section", "lead_summary",
           "sees"]

#: models that are references, not models of what the robot sees (by network), and why
REFERENCE_MODELS = {
    "oracle_geometry": "reads the building's map (line of sight, same room, geodesic distance): what a robot with a "
                       "map would know, an upper reference",
    "heuristic": "the free-field law 120 − 20 log10(r) dB with a fixed 120 dB source, fitted to nothing: a lower "
                 "reference",
}

#: the verdict of a pre-registered comparison in words (``{ref}``: the reference's run name)
VERDICT_WORDS = {"better": "more accurate than `{ref}`", "worse": "less accurate than `{ref}`",
                 "no_clear_difference": "no clear difference from `{ref}`", "not_tested": "not tested"}

CLAIM_COLUMNS = ("model", "ratio", "ci95", "adjusted", "p_sign", "scenes", "mae_db", "verdict")
CLAIM_HEADERS = ("model", "R = MAE / MAE(reference)", "95 % interval", "Holm-adjusted interval", "sign-flip p (Holm)",
                 "scenes better", "MAE (dB)", "verdict")


def _interval(ci: Any, key: str = "ratio") -> str:
    if not ci or ci[0] is None:
        return "n/a"
    return f"{fmt(ci[0], key)}–{fmt(ci[1], key)}"


def _p(p: float | None) -> str:
    if p is None:
        return "n/a"
    return f"{p:.2g}" if p < 0.001 else f"{p:.3f}"


def _row(run: str, c: Mapping[str, Any], ref: str) -> dict[str, Any]:
    adj = (f"{_interval(c['adjusted_ci'])} ({100 * c['adjusted_level']:.1f} %)"
           if c.get("adjusted_ci") is not None else "—")
    p = _p(c["p_sign"]) + (f" ({_p(c['p_sign_holm'])})" if c.get("p_sign_holm") is not None else "")
    return {"model": run, "ratio": c["ratio"], "ci95": _interval(c["ci95"]), "adjusted": adj, "p_sign": p,
            "scenes": f"{c['scenes_better']} of {c['n_scenes']}", "mae_db": c["mae_db"],
            "verdict": VERDICT_WORDS[c["verdict"]].format(ref=ref)}


def claim_sentence(run: str, c: Mapping[str, Any], ref: str) -> str:
    """One comparison in one sentence: R with both intervals, k of N scenes, the sign-flip p and the verdict."""
    text = (f"`{run}`: MAE {fmt(c['mae_db'], '_db')} dB = {fmt(c['ratio'], 'ratio')} × `{ref}`'s "
            f"({fmt(c['ref_mae_db'], '_db')} dB), 95 % interval {_interval(c['ci95'])}")
    if c.get("adjusted_ci") is not None:
        text += f", Holm-adjusted {100 * c['adjusted_level']:.1f} % interval {_interval(c['adjusted_ci'])}"
    text += (f"; lower MAE on {c['scenes_better']} of {c['n_scenes']} scenes, sign-flip p = {_p(c['p_sign'])}"
             + (f" (Holm {_p(c['p_sign_holm'])})" if c.get("p_sign_holm") is not None else "") + ": ")
    return text + VERDICT_WORDS[c["verdict"]].format(ref=ref) + "."


def sees(network: str) -> bool:
    """Whether a network reads what the robot sees (a panorama or an ego view): ``pano*``, ``look*``, ``ego``."""
    return network.startswith(("pano", "look")) or network == "ego"


def _short_claim(c: Mapping[str, Any], ref: str, registered: bool) -> str:
    """R with its scene-level interval (and Holm's), k of N scenes, and the verdict or "no verdict"."""
    text = (f"{fmt(c['ratio'], 'ratio')} × `{ref}`'s MAE (95 % scene-level interval {_interval(c['ci95'])}")
    if c.get("adjusted_ci") is not None:
        text += f", Holm-adjusted {100 * c['adjusted_level']:.1f} % interval {_interval(c['adjusted_ci'])}"
    text += f"; lower MAE on {c['scenes_better']} of {c['n_scenes']} scenes)"
    return text + (": " + VERDICT_WORDS[c["verdict"]].format(ref=ref) if registered
                   else ": not pre-registered, no verdict")


def lead_summary(metrics: Mapping[str, Any]) -> list[Block]:
    """The summary's first lines: the most accurate model of what the robot sees (lowest *validation* MAE among
    the image models, ``metrics["val_mae_db"]``, so that the headline is not picked on the test split) against the
    claims' reference, with the claim statistics (its pre-registered verdict, or none), and
    the references (``oracle_geometry``, ``heuristic``: :data:`REFERENCE_MODELS`) on a line of their own."""
    models = metrics["models"]
    cl = metrics.get("claims") or {}
    ref = cl.get("reference")
    val = metrics.get("val_mae_db") or {}
    seeing = [r for r, m in models.items()
              if sees(m.get("network", "")) and m.get("mae_db") is not None and val.get(r) is not None]
    out: list[Block] = []
    if seeing:
        best = min(seeing, key=lambda r: val[r])  # chosen on validation, as the reference is: never on test
        text = (f"**Best model of what the robot sees: `{best}`**, the lowest validation MAE "
                f"({fmt(val[best], 'mae_db')} dB) of the {len(seeing)} models that read the robot's images "
                f"({', '.join(f'`{r}`' for r in seeing)}), chosen before the test split was read: test MAE "
                f"{fmt(models[best]['mae_db'], 'mae_db')} dB")
        allp = ((cl.get("all_pairs") or {}).get("comparisons") or {})
        nlos = ((cl.get("no_line_of_sight") or {}).get("comparisons") or {})
        c = allp.get(best) or (cl.get("others") or {}).get(best)
        if ref and c:
            text += f", {_short_claim(c, ref, best in allp)}"
            if best in nlos:
                text += (f". On the {cl['no_line_of_sight']['n_pairs']} pairs without line of sight: "
                         f"{_short_claim(nlos[best], ref, True)}")
            text += (f". The reference `{ref}` ({fmt(models[ref]['mae_db'], 'mae_db')} dB) is the distance-only model "
                     "of lowest validation MAE")
        out.append(Para(text + "."))
    refs = [(r, REFERENCE_MODELS[m["network"]]) for r, m in models.items() if m.get("network") in REFERENCE_MODELS]
    if refs:
        parts = []
        for r, why in refs:
            ratio = models[r]["mae_db"] / models[ref]["mae_db"] if ref and models.get(ref, {}).get("mae_db") else None
            parts.append(f"`{r}` {fmt(models[r]['mae_db'], 'mae_db')} dB"
                         + (f" ({fmt(ratio, 'ratio')} × `{ref}`)" if ratio is not None else "") + f": {why}")
        out.append(Para("**References, not models of what the robot sees** (test MAE): " + "; ".join(parts) + "."))
    return out


def claim_summary(metrics: Mapping[str, Any]) -> list[Block]:
    """The summary's paragraph on the claim (empty when no comparison was pre-registered)."""
    cl = metrics.get("claims")
    if not cl:
        return [Para("No comparison was pre-registered (`evaluate.primary` is empty): this run makes no claim.")]
    ref, allp, nlos = cl["reference"], cl["all_pairs"], cl["no_line_of_sight"]
    better = [r for r, c in allp["comparisons"].items() if c["verdict"] == "better"]
    nl_better = [r for r, c in nlos["comparisons"].items() if c["verdict"] == "better"]
    names = lambda rs: ", ".join(f"`{r}`" for r in rs) or "none"
    return [Para(
        f"**The claim.** Do the models that see the panorama predict the level at the listener more accurately "
        f"than the best model that knows only the distance (and bearing)? The reference, chosen on the validation "
        f"split before the test split was read, is `{ref}`. Of the {len(allp['comparisons'])} pre-registered models, "
        f"{len(better)} {'is' if len(better) == 1 else 'are'} more accurate than it after Holm's correction on "
        f"{allp['n_pairs']} independent test pairs in {allp['n_scenes']} scenes: {names(better)}; on the "
        f"{nlos['n_pairs']} pairs without line of sight ({nlos['n_scenes']} scenes): {names(nl_better)}."),
        Bullets(tuple(claim_sentence(r, c, ref) for r, c in allp["comparisons"].items()))]


def claims_section(metrics: Mapping[str, Any], train: Mapping[str, Mapping[str, Any]],
                   encoder_sentence: Any = None) -> list[Block]:
    """The claim's evidence (tables ``claims``, ``claims_nlos``, ``claims_others``) and every model against the
    reference with its seeds, the geometry it recovers and the seam (table ``vision``)."""
    out: list[Block] = [Heading(2, "The claim: vision against the best distance-only model")]
    cl = metrics.get("claims")
    if not cl:
        return [*out, Para("No comparison was pre-registered (`evaluate.primary` is empty).")]
    ref = cl["reference"]
    val = ", ".join(f"`{k}` {fmt(v, '_db')} dB" for k, v in cl["candidates_val_mae_db"].items())
    out.append(Para(
        f"**Reference: `{ref}`**, the distance-only model of lowest validation MAE ({val}). `distance_law` is the "
        "direction-aware models' own distance law a + b r/10 + c log10 r fitted alone on the training split, so a "
        "model that beats it beats what its images add, not a better distance law. **Pre-registered** in "
        f"`params.yaml` (`evaluate.primary`) before the test split is read: {', '.join(f'`{r}`' for r in cl['primary'])}, "
        f"one family judged at α = {cl['alpha']} with Holm's step-down correction."))
    out.append(Para(
        "**Units.** A pair and its reciprocal copy (robot and listener swapped: the same label from the other end) "
        "are one unit, their mean absolute error; pairs of one scene share its walls, so every interval is over "
        "**scenes**. R = Σ|error of the model| / Σ|error of the reference| over the pairs (below 1: the model is "
        "more accurate); its interval is a symmetric studentised bootstrap of log R over scenes (both sums "
        "recomputed on every resample, resamples added until each bound is stable; the largest Monte-Carlo "
        f"standard error of a bound below is {fmt(_max_mc(cl))}). "
        "The sign-flip test is exact over the scenes' MAE differences. \"More accurate\" only where the Holm-adjusted "
        "interval lies below 1."))
    for key, title, cap in (("all_pairs", "All test pairs", "claims"),
                            ("no_line_of_sight", "Pairs without line of sight", "claims_nlos")):
        part = cl[key]
        rows = [_row(r, c, ref) for r, c in part["comparisons"].items()]
        out.append(Heading(3, f"{title}: {part['n_pairs']} pairs in {part['n_scenes']} scenes"))
        out.append(table(rows, CLAIM_COLUMNS, CLAIM_HEADERS, caption=cap))
    others = cl.get("others") or {}
    if others:
        out.append(Heading(3, "Every other model against the reference (not pre-registered: no verdict)"))
        out.append(table([_row(r, c, ref) for r, c in others.items()], CLAIM_COLUMNS[:-1], CLAIM_HEADERS[:-1],
                         caption="claims_others"))
    out += _vision_table(metrics, train, ref, encoder_sentence)
    return out


def _max_mc(cl: Mapping[str, Any]) -> float | None:
    errs = [c.get("ci95_mc_error") for part in ("all_pairs", "no_line_of_sight") for c in cl[part]["comparisons"].values()]
    errs += [c.get("ci95_mc_error") for c in (cl.get("others") or {}).values()]
    errs = [e for e in errs if e is not None]
    return max(errs) if errs else None


def _vision_table(metrics: Mapping[str, Any], train: Mapping[str, Mapping[str, Any]], ref: str,
                  encoder_sentence: Any) -> list[Block]:
    models = metrics["models"]
    seeds = metrics.get("seeds") or {}
    seam = metrics.get("seam_jump_db") or {}
    geo = metrics.get("geometry_recovered") or {}
    val = metrics.get("val_mae_db") or {}
    ref_mae = models[ref]["mae_db"]
    rows = []
    for run, m in models.items():
        s = seeds.get(run) or {}
        nl = ((m.get("by_line_of_sight") or {}).get("no_line_of_sight") or {}).get("mae_db")
        spec = (train.get(run) or {}).get("spec")
        rows.append({"model": run, "encoder": encoder_sentence(spec) if encoder_sentence else "",
                     "val_mae_db": val.get(run), "mae_db": m["mae_db"],
                     "seeds_db": (f"{fmt(s.get('mae_db_mean'), '_db')} ± {fmt(s.get('mae_db_sd'), '_db')}" if s else "1 fit"),
                     "x_ref": m["mae_db"] / ref_mae if ref_mae else None, "nlos_db": nl, "geo": geo.get(run),
                     "acc_3db": m.get("acc_3db"), "seam_db": seam.get(run)})
    return [Heading(3, "Every model"),
            table(rows, ("model", "encoder", "val_mae_db", "mae_db", "seeds_db", "x_ref", "nlos_db", "geo", "acc_3db",
                         "seam_db"),
                  ("model", "image encoder", "validation MAE (dB)", "test MAE (dB)", "test MAE over seeds (dB)",
                   f"× {ref}", "test MAE, no line of sight (dB)", "share of the geometry recovered", "acc ≤3 dB",
                   "seam jump (dB)"), caption="vision"),
            Para("Validation MAE is the train stage's, of the seed chosen by validation loss (what \"best\" means "
                 "anywhere in this report); the test spread is mean ± sd of the seeds' test MAE. The share of the "
                 "geometry recovered is (MAE of DisLinReg − MAE of the model) / (MAE of DisLinReg − MAE of "
                 "`oracle_geometry`): 0 is the straight-line distance fit, 1 what a robot with a map of the building "
                 "(line of sight, same room, geodesic distance) would know; `oracle_geometry` reads the map, so it is "
                 "a reference, not a model of what the robot sees. The seam jump is the mean |prediction at 359.9° − "
                 "at 0.1°|: the paper's `direction / 360` input jumps there, the direction-aware models read the "
                 "bearing as an angle.")]
