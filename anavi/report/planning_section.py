"""The report's noise-aware planning section: what each cost source bought against the shortest path, who
is quieter at equal time (:func:`beats_sentence`, every claim with its 95 % interval), the in-sample vs
out-of-sample gap, and the ``plan`` stage's summary as tables and figures."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from anavi.evaluation.metrics import fmt
from anavi.report.blocks import Block, Figure, Heading, Para, Table, table
from anavi.report.inputs import ReportInputs
from anavi.report.sections import NOT_RUN

__all__ = ["beats_sentence"]


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out += _flatten(v, key + ".")
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
            continue  # tables are shown separately
        elif "ci95" in key and isinstance(v, (list, tuple)) and len(v) == 2:  # an interval: its two ends
            out += [(f"{key}.low", v[0]), (f"{key}.high", v[1])]
        else:
            out.append((key, v))
    return out



PLAN_SKIP = ("params",)  # shown under Provenance

PLAN_OWN_TABLES = ("budget_comparisons",)  # shown by _plan_budget_table



def _is_table(v: Any) -> bool:
    return isinstance(v, Mapping) and bool(v) and all(isinstance(x, Mapping) for x in v.values())



def _plan_verdict(plan: Mapping[str, Any]) -> list[Block]:
    """Plain sentences: what each cost source bought at the stage's lambda, and who is quieter at equal time."""
    src = plan.get("sources") or {}
    parts = [f"`{name}` cost: {v['d_exposure_db_mean']:+.2f} dB exposure and {v['d_peak_db_mean']:+.2f} dB peak "
             f"for {v['time_overhead_pct_mean']:+.0f} % time"
             for name, v in src.items() if {"d_exposure_db_mean", "d_peak_db_mean", "time_overhead_pct_mean"} <= set(v)]
    out: list[Block] = []
    if parts:
        out.append(Para(f"At lambda {plan.get('noise_lambda', float('nan')):g}, against the shortest path (judged by "
                        "the simulator): " + "; ".join(parts) + "."))
    budget = plan.get("at_time_budget") or {}
    comps = plan.get("budget_comparisons") or {}
    if budget and "distance" in budget:
        lines = []
        for level in next(iter(budget.values())):
            vals = {name: b.get(level) for name, b in budget.items() if b.get(level) is not None}
            if len(vals) < 2:
                continue
            best = min(vals, key=vals.get)
            runner = min((n for n in vals if n != best), key=vals.get)
            c = _pair(comps, best, runner, level)
            sig = ""
            if c is not None:
                lo, hi = c["ci95_db"]
                sig = (f"; `{best}` − `{runner}` {c['d_exposure_db']:+.2f} dB, 95 % interval {_signed(lo)} to "
                       f"{_signed(hi)} dB: " + ("not significant" if c["verdict"] == "not_significant" else "significant"))
            lines.append(f"within {level} extra time, the quietest is `{best}` ("
                         + ", ".join(f"`{n}` {v:+.2f} dB" for n, v in vals.items()) + sig + ")")
        anp = [k for k in budget if k not in ("distance", "simulator")]
        if lines:
            verdict = " " + beats_sentence(budget, comps, anp[0], "distance") if anp else ""
            out.append(Para("Best exposure change over lambda at a given time budget: " + "; ".join(lines) + "."
                            + verdict))
    return out



def _signed(x: float | None) -> str:
    return "n/a" if x is None else f"{x:+.2f}"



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



def _plan_gap(plan: Mapping[str, Any]) -> list[Block]:
    """The in-sample vs out-of-sample exposure change of the ``simulator`` cost (when judged independently)."""
    sim = (plan.get("sources") or {}).get("simulator") or {}
    if not plan.get("judge_independent") or sim.get("insample_d_exposure_db_mean") is None:
        return []
    return [Para(f"In sample vs out of sample: paths planned on the simulator's maps change the exposure by "
                 f"{fmt(sim['insample_d_exposure_db_mean'], '_db')} dB judged on those very maps, and by "
                 f"{fmt(sim.get('d_exposure_db_mean'), '_db')} dB judged on the independent realisation (in sample "
                 f"minus out of sample: {fmt(sim.get('insample_gap_db_mean'), '_db')} dB; negative where a plan looks "
                 "quieter on the draw of rays it was planned on than it is).")]



def _plan_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Noise-aware planning")]
    if inp.plan is None:
        return out + [Para(f"Planning (`plan` stage): {NOT_RUN}.")]
    plan = {k: v for k, v in inp.plan.items() if k not in PLAN_SKIP}
    if isinstance(plan.get("actions"), list):  # the spectra are in the levels paragraph, not a table cell
        plan["actions"] = [{k: v for k, v in a.items() if k != "band_db"} for a in plan["actions"]]
    if "n_triples" in plan and "sources" in plan:
        judge = ("the simulator on an independent realisation of its maps (other engine calls than the maps the "
                 "`simulator` cost plans on), so no cost source is judged on the draw it planned on"
                 if plan.get("judge_independent") else
                 "the simulator's maps themselves, in sample (the maps have no independent realisation)")
        out.append(Para(f"{plan['n_triples']} random (start, goal, listener) queries on the test scenes; every "
                        f"path planned with each cost source is judged by {judge}. d_exposure / d_peak: change of "
                        "the listener's sound exposure / peak level against the shortest path (negative: quieter), "
                        "dB; time overhead against the shortest path, %."))
        out += _levels_paragraph(plan)
        out += _plan_verdict(plan)
        out += _plan_gap(plan)
    scalars = [(k, v) for k, v in _flatten({k: v for k, v in plan.items() if not _is_table(v)})
               if not isinstance(v, (list, tuple))]
    if scalars:
        out.append(Table(("quantity", "value"), tuple((k, _cell(k, v)) for k, v in scalars), (False, True),
                         caption="plan"))
    out += _plan_budget_table(plan)
    for k, v in plan.items():
        rows = None
        if k in PLAN_OWN_TABLES:
            continue
        if _is_table(v):
            rows = [{k: name, **dict(_flatten(d))} for name, d in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
            rows = [dict(_flatten(x)) for x in v]
        if rows:
            cols = list(dict.fromkeys(c for r in rows for c in r))
            out += [Heading(3, k.replace("_", " ")), table(rows, cols, caption=f"plan: {k}")]
    for name, png in inp.plan_figures.items():
        out.append(Figure(f"plan_{name.replace('/', '_')}", f"Planning: `{name.removesuffix('.png')}`.", png))
    return out



def _levels_paragraph(plan: Mapping[str, Any]) -> list[Block]:
    """What the levels are: the listener's dB(A) of ``plan.action``'s recorded spectrum, or the paper's arithmetic."""
    acts = plan.get("actions") or []
    if plan.get("level_unit") == "dB(A)":
        per = "; ".join(f"`{a['name']}` {a['speed_m_s']:g} m/s: {fmt(a['source_db'], 'laeq_db')} dB(A) at 1 m "
                        f"({a.get('level_from', '')})" for a in acts)
        return [Para(f"Levels are the listener's **dB(A)** of the robot's recorded sound, `plan.action` "
                     f"`{plan.get('action')}`: each speed's A-weighted octave spectrum at 1 m plus the octave gains "
                     f"of the cost source (the simulator's map, the model's gain head, or the free field), summed over "
                     f"the bands. {per}. Exposure differences are level differences, dB.")]
    return [Para("Levels follow the paper's arithmetic, source level + (max dB − 120), dB (no `plan.action` "
                 "spectrum): a narrowband peak gain added to a broadband level, kept for the paper's numbers.")]


def _plan_budget_table(plan: Mapping[str, Any]) -> list[Block]:
    """Every pair of cost sources at every time budget: exposure difference with its 95 % interval."""
    comps = plan.get("budget_comparisons") or {}
    rows = [{"pair": pair.replace("_vs_", " − "), "budget": level, "d_exposure_db": c["d_exposure_db"],
             "lo_db": c["ci95_db"][0], "hi_db": c["ci95_db"][1], "n": c["n_triples"],
             "verdict": c["verdict"].replace("_", " ")}
            for pair, levels in comps.items() for level, c in levels.items()]
    if not rows:
        return []
    return [Heading(3, "cost sources compared at equal time"),
            Para("Difference of the best exposure change within each time budget (first source − second, dB; "
                 "negative: the first is quieter), with the 95 % bootstrap interval over the triples; \"not "
                 "significant\" when it holds 0."),
            table(rows, ("pair", "budget", "d_exposure_db", "lo_db", "hi_db", "n", "verdict"),
                  ("sources", "time budget", "difference (dB)", "95 % low (dB)", "95 % high (dB)", "triples",
                   "verdict"), caption="plan: budget_comparisons")]



def _cell(key: str, v: Any) -> str:
    return str(v) if isinstance(v, str) else fmt(v, key)
