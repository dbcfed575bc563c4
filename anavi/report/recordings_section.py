"""The report's recordings section: the manifest's recordings (real, synthetic or mixed: the section says
which), their levels, the source level per robot action, measured vs predicted at the listener in words
(:func:`comparison_sentence`) and the paper's real-world table recomputed."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from anavi.evaluation.metrics import fmt
from anavi.report.blocks import Block, Bullets, Heading, Para, Table, long_table, table
from anavi.report.inputs import ReportInputs
from anavi.report.sections import NOT_RUN, _finite

__all__ = ["HEADERS", "RECORDINGS_TITLES", "comparison_errors", "comparison_sentence", "recordings_kind"]


#: the recordings tables' columns in words, with units
HEADERS = {
    "recording_id": "recording", "synthetic": "synthetic (made up)", "session": "session", "role": "role",
    "robot": "robot", "action": "action", "speed": "speed", "distance_m": "distance (m)", "direction": "direction",
    "line_of_sight": "line of sight", "outside_room": "outside the room", "level_unit": "level unit",
    "laeq_db": "LAeq (dB, level unit)", "lafmax_db": "LAFmax (dB, level unit)", "lzfmax_db": "LZFmax (dB, level unit)",
    "flags": "flags", "velocity_m_s": "recorded speed (m/s)", "n": "takes",
    "model": "model", "level": "level compared", "measured_db": "measured (dB)",
    "spectral_db": "predicted, spectral (dB(A))", "error_spectral_db": "error, spectral (dB)",
    "source_db": "source level (dB)", "predicted_max_db": "predicted max dB (dB)",
    "predicted_normalised": "predicted, normalised (max dB / 128)", "paper_linear_db": "predicted, paper's linear (dB)",
    "error_linear_db": "error, paper's linear (dB)", "physical_db": "predicted, physical (dB)",
    "error_physical_db": "error, physical (dB)", "error": "why no prediction",
    "position": "position", "predicted_max_db_ir": "predicted max dB of the IR (dB)",
    "normalised_untruncated": "normalised, not truncated", "stretch_real_db": "Stretch, measured (dB)",
    "stretch_pred_db_printed": "Stretch, predicted as printed (dB)", "stretch_pred_db": "Stretch, predicted (dB)",
    "stretch_error_db": "Stretch, error (dB)", "go2_real_db": "Go2, measured (dB)",
    "go2_pred_db_printed": "Go2, predicted as printed (dB)", "go2_pred_db": "Go2, predicted (dB)",
    "go2_error_db": "Go2, error (dB)", "stretch_physical_db": "Stretch, physical (dB)",
    "go2_physical_db": "Go2, physical (dB)",
}


def _records_table(rows: Sequence[Mapping[str, Any]], prefer: Sequence[str], caption: str) -> Table:
    cols = [c for c in prefer if any(c in r for r in rows)]
    return table(rows, cols, [HEADERS.get(c, c.replace("_", " ")) for c in cols], caption=caption)



def recordings_kind(rows: Sequence[Mapping[str, Any]] | None) -> str:
    """``real``, ``synthetic`` or ``mixed``: what the manifest's rows are (its ``synthetic`` column)."""
    flags = {bool(r.get("synthetic")) for r in rows or ()}
    return "mixed" if len(flags) > 1 else "synthetic" if flags == {True} else "real"



#: Section title per :func:`recordings_kind`.
RECORDINGS_TITLES = {"real": "Real recordings", "synthetic": "Synthetic recordings (not measurements)",
                     "mixed": "Recordings: real and synthetic"}



def _recordings_section(inp: ReportInputs) -> list[Block]:
    if inp.recordings is None:
        return [Heading(2, "Recordings"), Para(f"Recordings (`recordings` stage): {NOT_RUN}.")]
    kind = recordings_kind(inp.recordings)
    out: list[Block] = [Heading(2, RECORDINGS_TITLES[kind])]
    ok = [r for r in inp.recordings if r.get("status") == "ok"]
    bad = [r for r in inp.recordings if r.get("status") != "ok"]
    n_syn = sum(bool(r.get("synthetic")) for r in inp.recordings)
    out.append(Para(f"{len(inp.recordings)} recordings in the manifest: {len(ok)} processed, {len(bad)} with errors."
                    + (f" **{n_syn} of them are synthetic** (the manifest's `synthetic` column: made up, e.g. the "
                       "demo session of `scripts/make_demo_recordings.py`, not measured): their levels, action "
                       "profiles and comparisons exercise the stage and say nothing about a real robot."
                       if n_syn else "")))
    tag = {"real": "", "synthetic": " (synthetic)", "mixed": " (real and synthetic)"}[kind]
    if ok:
        cols = ("recording_id", *(("synthetic",) if kind != "real" else ()), "session", "role", "robot", "action",
                "speed", "distance_m", "direction", "line_of_sight", "outside_room", "level_unit", "laeq_db",
                "lafmax_db", "lzfmax_db", "flags")
        out += long_table(_records_table(ok, cols, f"recordings{tag}"), f"Recordings{tag}: every processed recording")
    if bad:
        out.append(Bullets(tuple(f"`{r.get('recording_id')}`: {r.get('error')}" for r in bad)))
    if inp.action_profiles:
        out += [Heading(3, f"Source level per robot action{tag}"),
                *([Para("Every level below is derived from the synthetic recordings: the levels of a made-up "
                        "robot sound, which the listener and planning sections reuse (and say so).")]
                  if kind == "synthetic" else []),
                _records_table(inp.action_profiles, ("robot", "action", "speed", "velocity_m_s", "level_unit", "n",
                                                     "laeq_db", "lafmax_db", "lzfmax_db"), f"action_profiles{tag}")]
    if inp.recordings_comparison:
        out += [Heading(3, f"{'Recorded' if kind != 'real' else 'Measured'} vs predicted at the listener{tag}"),
                Para("Predicted level by the spectral way (the action's octave spectrum at 1 m + the model's predicted "
                     "octave gains, dB(A): what the rest of anavi computes), and, for the paper's arithmetic, by its "
                     "linear approximation (normalised prediction × source level) and by the physical one (source "
                     "level + predicted max dB − 120 dB); errors are measured − predicted."),
                _records_table(inp.recordings_comparison,
                               ("recording_id", "robot", "direction", "distance_m", "model", "level", "measured_db",
                                "spectral_db", "error_spectral_db", "source_db", "predicted_max_db",
                                "predicted_normalised", "paper_linear_db", "error_linear_db", "physical_db",
                                "error_physical_db", "error"),
                               f"recordings_comparison{tag}")]
        sentence = comparison_sentence(inp.recordings_comparison, inp.recordings)
        if sentence:
            out.append(Para(sentence))
    if inp.reference_table:
        out += [Heading(3, "The paper's real-world table, recomputed"),
                Para("The paper's apartment table (predicted dB = printed normalised value × the origin's real dB) "
                     "recomputed from its own numbers, beside the printed values."),
                _records_table(inp.reference_table,
                               ("position", "predicted_max_db_ir", "predicted_normalised", "normalised_untruncated",
                                "stretch_real_db", "stretch_pred_db_printed", "stretch_pred_db", "stretch_error_db",
                                "go2_real_db", "go2_pred_db_printed", "go2_pred_db", "go2_error_db",
                                "stretch_physical_db", "go2_physical_db"), "reference_table")]
    return out



def comparison_errors(rows: Sequence[Mapping[str, Any]], key: str) -> dict[str, Any] | None:
    """The finite measured − predicted errors ``key`` (dB) of the comparison rows: n, min, max, mean, mean |e|."""
    e = [float(r[key]) for r in rows if _finite(r.get(key))]
    if not e:
        return None
    return {"n": len(e), "min": min(e), "max": max(e), "mean": sum(e) / len(e), "mae": sum(map(abs, e)) / len(e)}



def comparison_sentence(rows: Sequence[Mapping[str, Any]], recordings: Sequence[Mapping[str, Any]] | None) -> str | None:
    """In words: how large the measured − predicted errors are, which way they go, and what they can mean
    (synthetic recordings: nothing about a real robot)."""
    lin, phy = comparison_errors(rows, "error_linear_db"), comparison_errors(rows, "error_physical_db")
    spec = comparison_errors(rows, "error_spectral_db")
    if lin is None and phy is None and spec is None:
        return None
    parts = []
    for name, e in (("the spectral prediction", spec), ("the paper's linear approximation", lin),
                    ("the physical one", phy)):
        if e is not None:
            way = "louder" if e["mean"] > 0 else "quieter"
            parts.append(f"{name} errs by {e['min']:+.2f} to {e['max']:+.2f} dB (mean {e['mean']:+.2f} dB, mean |error| "
                         f"{fmt(e['mae'], '_db')} dB over {e['n']} recordings: measured {way} than predicted)")
    syn = {r.get("recording_id") for r in recordings or () if r.get("synthetic")}
    ids = {r.get("recording_id") for r in rows if _finite(r.get("error_linear_db")) or _finite(r.get("error_physical_db"))}
    n_syn = len(ids & syn)
    text = "**Measured − predicted.** " + "; ".join(parts) + ". "
    if n_syn == len(ids):
        text += ("All of these recordings are synthetic (the manifest's `synthetic` column: the demo session is made "
                 "up): the errors only show the stage's arithmetic at work and say nothing about how well the model "
                 "predicts a real robot.")
    else:
        text += ((f"{n_syn} of the {len(ids)} recordings are synthetic (the manifest's `synthetic` column). " if n_syn
                  else "") + "Errors of this size mean the predicted level at the listener misses the measured one by "
                 "that much; errors of one sign point to an offset (the source level or the room) more than to scatter.")
    return text
