"""The report's noise-aware planning section, in sentences: the queries and their judge, the cost sources,
what *exposure* is (defined where first used), where the robot's levels come from (synthetic recordings and
their speeds said so), each cost source's trade-off along its Pareto curve with its picture, the sources
compared at a matched operating point (equal extra time, :func:`beats_sentence`: every claim with its 95 %
interval), the in-sample vs out-of-sample gap and an example path.  The long tables (the whole Pareto curve,
the stage's own lambda, the scenes, the presets) and the other example pictures go to the appendix.

Pure: the ``plan`` stage's ``summary.json`` (and the recordings' action profiles, for where the levels come
from) in, report blocks out.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

from anavi.evaluation.metrics import fmt
from anavi.report.blocks import Appendix, Block, Bullets, Figure, Heading, Para, long_table, table
from anavi.report.inputs import ReportInputs
from anavi.report.sections import NOT_RUN

__all__ = ["TRADE_OFF_PCT", "beats_sentence", "pareto_trade_off"]

#: time overheads (%) at which each source's Pareto curve is read in the text (the nearest lambda of its grid)
TRADE_OFF_PCT = (25.0, 100.0, 300.0)

#: what each cost source's levels are (by source name; any other name is a model's prediction)
SOURCE_WORDS = {"simulator": "the simulator's own map of the listener (the ground truth, planned on one draw of rays)",
                "distance": "the free-field law: the level falls by 20 log10(r) dB with the distance r to the "
                            "listener, walls ignored"}


def _signed(x: float | None) -> str:
    return "n/a" if x is None else f"{x:+.2f}"


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{x:+.0f} %"


def _pair(comps: Mapping[str, Any], a: str, b: str, level: str) -> dict[str, Any] | None:
    """The ``budget_comparisons`` entry of ``a`` − ``b`` at ``level`` (negated when stored as ``b_vs_a``)."""
    if f"{a}_vs_{b}" in comps:
        return (comps[f"{a}_vs_{b}"] or {}).get(level)
    c = (comps.get(f"{b}_vs_{a}") or {}).get(level)
    if c is None:
        return None
    lo, hi = c["ci95_db"]
    flip = {f"{a}_quieter": f"{b}_quieter", f"{b}_quieter": f"{a}_quieter"}
    return {**c, "d_exposure_db": -c["d_exposure_db"],
            "ci95_db": [None if hi is None else -hi, None if lo is None else -lo],
            "verdict": flip.get(c["verdict"], c["verdict"])}


def beats_sentence(budget: Mapping[str, Any], comps: Mapping[str, Any], a: str, b: str) -> str:
    """"``a`` beats ``b`` at k of n time budgets", each budget's difference with its 95 % interval and
    whether it is significant (the interval excludes 0)."""
    levels = [lv for lv in budget[a] if budget[a].get(lv) is not None and budget[b].get(lv) is not None]
    wins = [lv for lv in levels if budget[a][lv] < budget[b][lv]]
    text = f"The vision-informed (`{a}`) cost beats the distance cost at {len(wins)} of {len(budget[a])} time budgets"
    per, n = [], None
    for lv in levels:
        c = _pair(comps, a, b, lv)
        if c is None:
            continue
        n = c.get("n_triples")
        lo, hi = c["ci95_db"]
        word = ("not significant" if c["verdict"] == "not_significant"
                else "significant" if c["verdict"] == f"{a}_quieter" else f"significant, `{b}` quieter")
        per.append(f"{lv}: {c['d_exposure_db']:+.2f} dB [{_signed(lo)}, {_signed(hi)}] {word}")
    if not per:
        return text + " (no interval: the plan stage wrote no per-budget comparisons)."
    n_sig = sum(1 for lv in wins if (_pair(comps, a, b, lv) or {}).get("verdict") == f"{a}_quieter")
    return (text + f", significantly (95 % interval below 0) at {n_sig} of them. Exposure difference `{a}` − `{b}` with its "
            f"95 % bootstrap interval over the {n} triples (best lambda chosen again in every resample): "
            + "; ".join(per) + ".")


def _unit(plan: Mapping[str, Any]) -> str:
    return "dB(A)" if plan.get("level_unit") == "dB(A)" else "dB"


def _model_source(plan: Mapping[str, Any]) -> str | None:
    names = list(plan.get("cost_sources") or (plan.get("sources") or {}))
    return next((n for n in names if n not in SOURCE_WORDS), None)


def _intro(plan: Mapping[str, Any]) -> list[Block]:
    judge = ("the simulator on an independent realisation of its maps (other engine calls than the maps the "
             "`simulator` cost plans on), so no cost source is judged on the draw it planned on"
             if plan.get("judge_independent") else
             "the simulator's maps themselves, in sample (the maps have no independent realisation)")
    scenes = [s.get("scene_id") for s in plan.get("scenes") or [] if isinstance(s, Mapping)]
    where = f" ({', '.join(f'`{s}`' for s in scenes)})" if scenes else ""
    text = (f"{plan['n_triples']} random (start, goal, listener) queries on the test scenes of the `maps` "
            f"stage{where}. For each, the planner finds the shortest path and, with each cost source, a quiet path "
            "that minimises travel time + lambda × exposure (the sound energy the listener receives over the path: "
            "exactly as in the next paragraph) on a lattice of "
            f"{plan.get('lattice_m', float('nan')):g} m, choosing the robot's speed on every edge; every path "
            f"is judged by {judge}.")
    model = f"the levels `{plan.get('model') or 'the model'}` predicts from the panorama rendered at each map cell " \
            "(what the robot sees)"
    srcs = [f"`{n}`: {SOURCE_WORDS.get(n, model)}" for n in (plan.get("cost_sources") or list(plan.get("sources") or {}))]
    return [Para(text)] + ([Para("Cost sources: " + "; ".join(srcs) + ".")] if srcs else [])


def _exposure_paragraph(plan: Mapping[str, Any]) -> Para:
    u = _unit(plan)
    sh = plan.get("shortest") or {}
    short = (f" The shortest paths take {fmt(sh.get('time_s'), 'time_s')} s on average ({sh.get('length_m', float('nan')):.2f} m) "
             f"with an exposure of {fmt(sh.get('exposure_db'), '_db')} {u} and a peak of {fmt(sh.get('peak_db'), '_db')} "
             f"{u}." if sh else "")
    ref = plan.get("exposure_ref_db")
    return Para(
        f"**Exposure** is the listener's sound exposure level over the whole path: the robot's level at the "
        f"listener L(t), in {u}, as energy, integrated over the travel time, E = 10 log10(∫ 10^(L(t)/10) dt / 1 s) "
        f"{u} re (20 µPa)² s (on each edge: its travel time × the mean of the energies at its two ends). It grows "
        "with the level and with the time heard (+3 dB for twice the time at the same level); the **peak** is the "
        f"loudest level at any node of the path, {u}. Changes are against the shortest path, dB (negative: "
        "quieter); time overhead is the extra travel time against the shortest path, %."
        + short
        + (f" In the cost the exposure is counted in seconds at {ref:g} {u} (`plan.exposure_ref_db`): "
           f"cost = time + lambda × Σ dt · 10^((L − {ref:g})/10), so lambda is the seconds of travel the "
           f"planner gives for one second of exposure at {ref:g} {u}." if ref is not None else ""))


_FROM_RECORDING = re.compile(r"recordings \(([^)]+)\)")


def _profile(inp: ReportInputs, key: str) -> tuple[float | None, bool | None]:
    """(recorded speed in m/s, synthetic?) of the action profile ``robot/action/speed`` (None: unknown)."""
    for p in inp.action_profiles or ():
        if f"{p.get('robot')}/{p.get('action')}/{p.get('speed')}" == key:
            ids = set(str(p.get("recording_ids") or "").split(","))
            flags = [bool(r.get("synthetic")) for r in inp.recordings or () if r.get("recording_id") in ids]
            return p.get("velocity_m_s"), (all(flags) if flags else None)
    return None, None


def _levels_paragraph(plan: Mapping[str, Any], inp: ReportInputs) -> list[Block]:
    """What the levels are and where they come from: the recorded actions (synthetic ones said so) and their
    recorded speeds against the planner's, or the paper's arithmetic."""
    acts = plan.get("actions") or []
    u = _unit(plan)
    if plan.get("level_unit") != "dB(A)":
        out: list[Block] = [Para(
            "Levels follow the paper's arithmetic, source level + (max dB − 120), dB (no `plan.action` spectrum): a "
            "narrowband peak gain added to a broadband level, kept for the paper's numbers.")]
    else:
        out = [Para(f"Levels are the listener's **dB(A)** of the robot's recorded sound, `plan.action` "
                    f"`{plan.get('action')}`: each speed's A-weighted octave spectrum at 1 m plus the octave gains of "
                    "the cost source, summed over the bands.")]
    if not acts:
        return out
    rows, synthetic, mismatch = [], [], []
    for a in acts:
        m = _FROM_RECORDING.search(str(a.get("level_from", "")))
        key = m.group(1) if m else None
        rec_speed, syn = _profile(inp, key) if key else (None, None)
        spec_key = a.get("spectrum_of")
        spec_syn = _profile(inp, spec_key)[1] if spec_key else None
        origin = (f"recording `{key}`" if key else "params (`plan.actions`)")
        rows.append({"name": a["name"], "speed_m_s": a["speed_m_s"], "rec_m_s": rec_speed, "source_db": a["source_db"],
                     "level": origin + (" (synthetic)" if syn else ""),
                     "spectrum": (f"`{spec_key}`" + (" (synthetic)" if spec_syn else "")) if spec_key else "n/a"})
        if syn or spec_syn:
            synthetic.append(a["name"])
        if key and rec_speed is not None and abs(rec_speed - a["speed_m_s"]) > 1e-9:
            mismatch.append(f"`{a['name']}` is driven at {fmt(a['speed_m_s'], '_m_s')} m/s with the level of "
                            f"`{key}`, recorded at {fmt(rec_speed, '_m_s')} m/s")
    out.append(table(rows, ("name", "speed_m_s", "rec_m_s", "source_db", "level", "spectrum"),
                     ("speed", "planner's speed (m/s)", "recorded speed (m/s)", f"level at 1 m ({u})",
                      "level from", "octave spectrum from"), caption="plan: actions"))
    notes = []
    if synthetic:
        notes.append(f"**These levels come from synthetic demo recordings** (the manifest's `synthetic` column: "
                     f"`scripts/make_demo_recordings.py`, not a measured robot) for {', '.join(f'`{n}`' for n in synthetic)}: "
                     "every exposure below is that of a made-up robot sound and exercises the planner, not a real robot.")
    if mismatch:
        notes.append("**The speeds do not match:** " + "; ".join(mismatch) + ". The recorded levels are used as "
                     "they are, not rescaled to the planner's speeds, so a faster drive is assumed to sound like the "
                     "slower recording.")
    if notes:
        out.append(Para(" ".join(notes)))
    return out


def pareto_trade_off(points: Sequence[Mapping[str, Any]], targets: Sequence[float] = TRADE_OFF_PCT
                     ) -> dict[str, list[dict[str, Any]]]:
    """Per source, the Pareto point whose mean time overhead is nearest each target (%), without repeats.

    Returns
    -------
    ``{source: [pareto row, ...]}`` in the order of ``targets`` (rows with a finite overhead only)
    """
    out: dict[str, list[dict[str, Any]]] = {}
    for src in dict.fromkeys(p["source"] for p in points):
        pts = [p for p in points if p["source"] == src and p.get("time_overhead_pct") is not None
               and p.get("d_exposure_db") is not None]
        chosen: list[dict[str, Any]] = []
        for t in targets:
            if pts:
                best = min(pts, key=lambda p: (abs(p["time_overhead_pct"] - t), p["noise_lambda"]))
                if best not in chosen:
                    chosen.append(dict(best))
        out[src] = chosen
    return out


def _trade_off(plan: Mapping[str, Any]) -> list[Block]:
    pts = plan.get("pareto") or []
    if not pts:
        return []
    per = pareto_trade_off(pts)
    items = []
    for src, chosen in per.items():
        best = min((p for p in pts if p["source"] == src and p.get("d_exposure_db") is not None),
                   key=lambda p: p["d_exposure_db"], default=None)
        parts = [f"{p['d_exposure_db']:+.2f} dB at {_pct(p['time_overhead_pct'])} time (lambda "
                 f"{fmt(p['noise_lambda'], 'lambda')})" for p in chosen]
        tail = (f"; at most {best['d_exposure_db']:+.2f} dB (peak {best['d_peak_db']:+.2f} dB) for "
                f"{_pct(best['time_overhead_pct'])}" if best else "")
        items.append(f"`{src}`: " + ", ".join(parts) + tail)
    return [Para("**The trade-off along each Pareto curve** (one point per lambda of `plan.lambda_grid`, means over "
                 "the queries; each source read at the lambda whose time overhead is nearest "
                 + ", ".join(f"{t:g} %" for t in TRADE_OFF_PCT) + "): exposure change for the extra time it costs."),
            Bullets(tuple(items))]


def _matched(plan: Mapping[str, Any]) -> list[Block]:
    """The sources compared at a matched operating point: the best exposure change within each time budget."""
    budget = plan.get("at_time_budget") or {}
    comps = plan.get("budget_comparisons") or {}
    if not budget:
        return []
    levels = list(next(iter(budget.values())))
    rows = [{"budget": f"≤ +{lv} time", **{src: b.get(lv) for src, b in budget.items()}} for lv in levels]
    out: list[Block] = [
        Para("**Compared at equal extra time** (the matched operating point): for each time budget, each source's "
             "best mean exposure change over the lambdas whose mean time overhead fits in it, dB (0: no lambda "
             "fits, the shortest path)."),
        table([{**r, **{f"{s}_db": r[s] for s in budget}} for r in rows], ("budget", *[f"{s}_db" for s in budget]),
              ("time budget", *[f"`{s}`: exposure change (dB)" for s in budget]), caption="plan: at_time_budget")]
    anp = _model_source(plan)
    if anp and anp in budget and "distance" in budget:
        out.append(Para(beats_sentence(budget, comps, anp, "distance")))
    out += _budget_table(plan)
    return out


def _budget_table(plan: Mapping[str, Any]) -> list[Block]:
    """Every pair of cost sources at every time budget: exposure difference with its 95 % interval (the model
    against the distance law first)."""
    comps = plan.get("budget_comparisons") or {}
    anp = _model_source(plan)
    order = sorted(comps, key=lambda p: (p != f"{anp}_vs_distance", list(comps).index(p)))
    rows = [{"pair": pair.replace("_vs_", " − "), "budget": level, "d_exposure_db": c["d_exposure_db"],
             "lo_db": c["ci95_db"][0], "hi_db": c["ci95_db"][1], "n": c["n_triples"],
             "verdict": c["verdict"].replace("_", " ")}
            for pair in order for level, c in comps[pair].items()]
    if not rows:
        return []
    t = table(rows, ("pair", "budget", "d_exposure_db", "lo_db", "hi_db", "n", "verdict"),
              ("sources", "time budget", "difference (dB)", "95 % low (dB)", "95 % high (dB)", "triples", "verdict"),
              caption="plan: budget_comparisons")
    return [Heading(3, "cost sources compared at equal time"),
            Para("Difference of the best exposure change within each time budget (first source − second, dB; "
                 "negative: the first is quieter), with the 95 % bootstrap interval over the queries; \"not "
                 "significant\" when it holds 0."),
            *long_table(t, "Noise-aware planning: every pair of cost sources at equal time")]


def _plan_gap(plan: Mapping[str, Any]) -> list[Block]:
    """The in-sample vs out-of-sample exposure change of the ``simulator`` cost (when judged independently)."""
    sim = (plan.get("sources") or {}).get("simulator") or {}
    if not plan.get("judge_independent") or sim.get("insample_d_exposure_db_mean") is None:
        return []
    return [Para(f"In sample vs out of sample: paths planned on the simulator's maps change the exposure by "
                 f"{fmt(sim['insample_d_exposure_db_mean'], '_db')} dB judged on those very maps, and by "
                 f"{fmt(sim.get('d_exposure_db_mean'), '_db')} dB judged on the independent realisation (in sample "
                 f"minus out of sample: {fmt(sim.get('insample_gap_db_mean'), '_db')} dB; negative where a plan looks "
                 "quieter on the draw of rays it was planned on than it is), at the stage's lambda "
                 f"{fmt(plan.get('noise_lambda'), 'lambda')}.")]


def _stage_lambda(plan: Mapping[str, Any]) -> list[Block]:
    """Why the stage's own lambda is no common operating point (its numbers go to the appendix)."""
    src = plan.get("sources") or {}
    have = {n: v for n, v in src.items() if v.get("time_overhead_pct_mean") is not None}
    if not have:
        return []
    lam = fmt(plan.get("noise_lambda"), "lambda")
    over = ", ".join(f"`{n}` {_pct(v['time_overhead_pct_mean'])}" for n, v in have.items())
    err = ", ".join(f"`{n}` {v['predicted_minus_judged_exposure_db_mean']:+.2f} dB" for n, v in have.items()
                    if v.get("predicted_minus_judged_exposure_db_mean") is not None)
    text = (f"**Not compared at one lambda.** At the stage's lambda {lam} the sources take different detours "
            f"(time overhead {over}): the same lambda weighs a different noise in each source, because each source "
            "plans on its own levels" + (f" (its predicted exposure minus the judged one, on average: {err})" if err
                                         else "")
            + ". Their numbers at that lambda are in the appendix, not compared here.")
    return [Para(text)]


def _appendix(plan: Mapping[str, Any]) -> list[Block]:
    """The long tables of the plan summary, with headers in words (one appendix entry each)."""
    u = _unit(plan)
    out: list[Block] = []
    pts = plan.get("pareto") or []
    if pts:
        out.append(Appendix("Noise-aware planning: the Pareto curves", (table(
            pts, ("source", "noise_lambda", "n", "time_overhead_pct", "d_exposure_db", "d_peak_db", "time_s",
                  "exposure_db", "path_changed_fraction"),
            ("cost source", "lambda", "queries", "time overhead (%)", "exposure change (dB)", "peak change (dB)",
             "travel time (s)", f"exposure ({u})", "share of paths changed"), caption="plan: pareto"),)))
    src = plan.get("sources") or {}
    if src:
        rows = [{"source": n, **v} for n, v in src.items()]
        blocks: list[Block] = [
            Para(f"Means over the queries at the stage's lambda {fmt(plan.get('noise_lambda'), 'lambda')} (not a "
                 "matched operating point: the time overheads differ)."),
            table(rows, ("source", "n", "n_feasible", "time_overhead_pct_mean", "d_exposure_db_mean", "d_peak_db_mean",
                         "exposure_db_mean", "peak_db_mean", "time_s_mean", "d_exposure_db_sd", "path_changed_fraction",
                         "predicted_minus_judged_exposure_db_mean", "insample_d_exposure_db_mean"),
                  ("cost source", "queries", "feasible", "time overhead (%)", "exposure change (dB)",
                   "peak change (dB)", f"exposure ({u})", f"peak ({u})", "travel time (s)",
                   "sd of exposure change (dB)", "share of paths changed", "predicted − judged exposure (dB)",
                   "exposure change judged in sample (dB)"), caption="plan: sources")]
        comps = plan.get("comparisons") or {}
        if comps:
            crow = []
            for pair, c in comps.items():
                lo, hi = (c.get("d_exposure_ci95_db") or [None, None])
                crow.append({"pair": pair.replace("_vs_", " − "), "n": c.get("n"), "d_db": c.get("d_exposure_db_mean"),
                             "lo_db": lo, "hi_db": hi, "verdict": str(c.get("verdict", "")).replace("_", " "),
                             "d_time_pct": c.get("d_time_overhead_pct_mean"),
                             "same": c.get("same_exposure_fraction")})
            blocks.append(table(crow, ("pair", "n", "d_db", "lo_db", "hi_db", "verdict", "d_time_pct", "same"),
                                ("sources", "queries", "exposure difference (dB)", "95 % low (dB)", "95 % high (dB)",
                                 "verdict", "time overhead difference (percentage points)",
                                 "share of queries with the same exposure"), caption="plan: comparisons"))
        out.append(Appendix(f"Noise-aware planning: at the stage's lambda {fmt(plan.get('noise_lambda'), 'lambda')}",
                            tuple(blocks)))
    scenes = [s for s in plan.get("scenes") or [] if isinstance(s, Mapping)]
    presets = plan.get("presets") or {}
    more: list[Block] = []
    if scenes:
        more.append(table(scenes, ("scene_id", "n_triples", "n_listeners", "n_nodes", "n_edges", "spectral", "judge"),
                          ("scene", "queries", "listeners", "graph nodes", "graph edges", "octave spectra",
                           "judge's maps"), caption="plan: scenes"))
    if presets:
        more.append(table([{"name": k, **v} for k, v in presets.items()],
                          ("name", "noise_lambda", "limit_db", "description"),
                          ("situation (`plan.preset`)", "lambda", f"hard limit at the listener ({u})", "description"),
                          caption="plan: presets"))
    if more:
        out.append(Appendix("Noise-aware planning: scenes and presets", tuple(more)))
    return out


def _figures(inp: ReportInputs) -> tuple[list[Block], list[Block]]:
    """(figures in the text: the Pareto curve and the first example; the other examples, for the appendix)."""
    text: list[Block] = []
    rest: list[Block] = []
    examples = [n for n in inp.plan_figures if n != "pareto.png"]
    for name, png in inp.plan_figures.items():
        fig_name = f"plan_{name.replace('/', '_')}"
        if name == "pareto.png":
            text.append(Figure(fig_name, "Pareto curves: mean exposure change against mean time overhead, one point "
                               "per lambda, per cost source, judged by the simulator (circled: the stage's lambda).",
                               png))
        else:
            fig = Figure(fig_name, f"Example query `{name.removesuffix('.png').removeprefix('examples/')}`: the "
                         "shortest path and each cost source's quiet path over the simulator's level map at the "
                         "listener (star).", png)
            (text if name == examples[0] else rest).append(fig)
    return text, rest


def _plan_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Noise-aware planning")]
    if inp.plan is None:
        return out + [Para(f"Planning (`plan` stage): {NOT_RUN}.")]
    plan = inp.plan
    figs, more_figs = _figures(inp)
    pareto_fig = [f for f in figs if f.name == "plan_pareto.png"]
    example = [f for f in figs if f.name != "plan_pareto.png"]
    if "n_triples" in plan:
        out += _intro(plan)
        out.append(_exposure_paragraph(plan))
        out += _levels_paragraph(plan, inp)
    out += _trade_off(plan)
    out += pareto_fig
    out += _matched(plan)
    out += _plan_gap(plan)
    out += _stage_lambda(plan)
    out += example
    out += _appendix(plan)
    if more_figs:
        out.append(Appendix("Noise-aware planning: more example queries", tuple(more_figs)))
    return out
