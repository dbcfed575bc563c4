"""The report's section "What the listener hears": the dB(A) of each recorded action at the held-out listeners.

Reads ``evaluation.json``'s ``listener`` entry (:func:`anavi.stages.listener.evaluate_listener`): per action the
exact simulated level (the source take convolved with the pair's IR), the octave shortcut's error against it,
every model's error with its scene-level interval, and the claim family against the reference chosen on the
validation gains; the per-band gain errors; the figures ``listener``, ``action_spectra`` and ``listener_maps``.
Pure: inputs in, blocks out.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from anavi.evaluation.metrics import fmt
from anavi.report.blocks import Block, Bullets, Figure, Heading, Para, table
from anavi.report.claims_section import VERDICT_WORDS
from anavi.report.inputs import ReportInputs

__all__ = ["listener_section"]

SHORTCUT = "octave_shortcut"
_COLUMNS = ("model", "mae", "ci", "bias_laeq_db", "mae_lafmax_db", "n_pairs", "n_scenes")
_HEADERS = ("model", "LAeq MAE (dB)", "95 % interval (scenes)", "LAeq bias, predicted - exact (dB)",
            "LAFmax MAE (dB)", "pairs", "scenes")


def _rows(entry: Mapping[str, Any], order: list[str]) -> list[dict]:
    out = []
    for m in order:
        v = entry["models"].get(m)
        if v is None:
            continue
        ci = v.get("mae_laeq_ci95") or [None, None]
        label = "octave shortcut (the simulated gains)" if m == SHORTCUT else m
        out.append({"model": label, "mae": fmt(v["mae_laeq_db"], "mae_db"),
                    "ci": "n/a" if ci[0] is None else f"{fmt(ci[0], 'mae_db')}–{fmt(ci[1], 'mae_db')}",
                    "bias_laeq_db": v["bias_laeq_db"], "mae_lafmax_db": v["mae_lafmax_db"], "n_pairs": v["n_pairs"],
                    "n_scenes": v["n_scenes"]})
    return out


def _claim(model: str, c: Mapping[str, Any]) -> str:
    ref = c["reference"]
    adj = c.get("adjusted_ci") or [None, None]
    verdict = VERDICT_WORDS.get(c.get("verdict", "not_tested"), c.get("verdict", "")).format(ref=ref)
    lo, hi = c["ci95"] if c.get("ci95") else (None, None)
    span = f"[{fmt(lo, 'ratio')}, {fmt(hi, 'ratio')}]" if lo is not None else "n/a"
    hs = f", Holm [{fmt(adj[0], 'ratio')}, {fmt(adj[1], 'ratio')}]" if adj[0] is not None else ""
    return (f"`{model}`: MAE ratio {fmt(c['ratio'], 'ratio')} {span}{hs} against `{ref}`, better in "
            f"{c['scenes_better']} of {c['n_scenes']} scenes: {verdict}")


def listener_section(inp: ReportInputs) -> list[Block]:
    """The section's blocks (a "not run" paragraph without the evaluate stage's listener part)."""
    out: list[Block] = [Heading(2, "What the listener hears")]
    li = inp.metrics.get("listener")
    if not li:
        out.append(Para("The listener's dB(A) was not evaluated (the evaluate stage found no calibrated action "
                        "profiles in `data/recordings`, no `data/rir/free_field.json`, or no model with a gain head)."))
        return out
    synthetic = bool(inp.recordings) and all(bool(r.get("synthetic")) for r in inp.recordings)
    out.append(Para(
        "How loud, in dB(A), is a robot doing a recorded action where a person sits? For every held-out pair "
        f"({li['n_pairs']} simulated pairs, reciprocal copies dropped) the **exact** level is the action's "
        "calibrated source take, brought to 1 m, convolved with the pair's simulated IR in units of the engine's "
        "free field at 1 m, then A-weighted and measured with the recordings' IEC 61672 code (LAeq over the "
        "action's duration with its reverberant tail; LAFmax). A model's **prediction** is the octave-band "
        "shortcut: the action's A-weighted octave levels at 1 m plus the model's predicted octave gains re free "
        "field at 1 m, summed over the bands. It is a steady-state, band-averaged estimate of the room's effect "
        "on a recorded action, not a simulation of the action's time course."
        + (" **The actions are the synthetic demo session's** (`scripts/make_demo_recordings.py`): the numbers "
           "exercise the method, not a real robot." if synthetic else "")))
    srcs = li.get("sources") or {}
    syn = " (synthetic take)" if synthetic else ""
    if srcs:
        out.append(Bullets(tuple(f"`{n}`{syn}: {fmt(s['laeq_1m_db'], 'laeq_db')} dB(A) LAeq, "
                                 f"{fmt(s['lafmax_1m_db'], 'laeq_db')} dB(A) LAFmax at 1 m, take of "
                                 f"{fmt(s['duration_s'], 'duration_s')} s" for n, s in srcs.items())))
    if "action_spectra" in inp.figures:
        out.append(Figure("action_spectra.png", "The actions' A-weighted octave spectra at 1 m (what the room acts "
                          "on).", inp.figures["action_spectra"]))
    shortcut = [f"`{a}`: {fmt(e['shortcut']['mae_db'], 'mae_db')} dB MAE (95th percentile "
                f"{fmt(e['shortcut']['p95_db'], 'mae_db')}, max {fmt(e['shortcut']['max_db'], 'mae_db')} dB): "
                f"{'within' if e['shortcut']['met'] else '**above**'} the {fmt(e['shortcut']['target_db'], 'mae_db')} dB "
                "target" for a, e in li["actions"].items() if "shortcut" in e]
    if shortcut:
        out.append(Para("**The price of octaves** (the shortcut with the simulated gains against exact convolution, "
                        "LAeq): a broadband action's level is set by band energies the gains capture; a tonal one "
                        "hears the room's response at its tones, which an octave's mean can miss."))
        out.append(Bullets(tuple(shortcut)))
    ref, best = li.get("reference"), li.get("best")
    if ref:
        out.append(Para(f"Reference: `{ref}`'s per-band gain head ({li.get('reference_reason', '')}). The "
                        "pre-registered models (`evaluate.primary`) are compared with it per action, one Holm "
                        "family per action, the interval at the level of scenes."))
    order = [m for m in (best, *li.get("primary", []), ref, "distance_law", "dislinreg", "dirdismlp", "heuristic",
                         "oracle_geometry", SHORTCUT) if m]
    order = list(dict.fromkeys(order))
    for action, entry in li["actions"].items():
        out.append(Heading(3, f"`{action}`"))
        if synthetic:
            out.append(Para(f"Exact and predicted levels of the synthetic take of `{action}` (a made-up robot sound)."))
        out.append(table(_rows(entry, order), _COLUMNS, _HEADERS,
                         caption=f"listener dB(A) of {action}: predicted vs exact (distance_law: the per-band distance "
                                 "law; heuristic: the free field; oracle_geometry reads the map: a reference, not a "
                                 "model of what the robot sees)"))
        comps = entry.get("comparisons") or {}
        if comps:
            out.append(Bullets(tuple(_claim(m, c) for m, c in comps.items())))
    if "listener" in inp.figures:
        out.append(Figure("listener.png", "Predicted vs exact LAeq at the held-out listeners, per action (the best "
                          "pre-registered model, the reference and the octave shortcut).", inp.figures["listener"]))
    if "listener_maps" in inp.figures:
        out.append(Figure("listener_maps.png", f"The simulator's dB(A) map of each action on `{li.get('map_id')}`: "
                          "the listener (star) and the robot at every cell.", inp.figures["listener_maps"]))
    gains = li.get("gains_mae_db") or {}
    keys = li.get("gain_keys") or []
    if gains and keys:
        rows = [{"model": m, **v} for m, v in gains.items()]
        heads = ("model", *(f"{k.removeprefix('gain_db_')} Hz" for k in keys), "mean")
        out.append(Heading(3, "Octave gains: error per band"))
        out.append(table(rows, ("model", *keys, "mean"), heads,
                         caption="MAE of the predicted octave gains re free field at 1 m over the test pairs, dB"))
    return out
