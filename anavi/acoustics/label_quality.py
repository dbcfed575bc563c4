"""How good the labels are: path types, the check subsets, the cheap labels' bias and the labels' noise.

The ``rir`` stage makes training labels cheaply (few rays, one engine call) and test labels at the
reference setting (more rays, the mean of K calls).  Two checks, simulated beside the labels, say
what that costs:

* **calibration** -- a few dozen train pairs are simulated at the test fidelity too.  The difference
  reference - cheap, per path type (line of sight / same room / other room), is the cheap labels'
  bias.  :func:`calibrate` fits it on one half of the pairs and applies it only when it lowers the
  error on the other half (a correction that does not generalise is not applied).
* **noise** -- some pairs get further engine calls on the same context (successive calls are distinct
  draws of the engine's random rays).  The pooled within-pair spread of the per-call labels gives the
  one-call noise sd; a K-call label has sd / sqrt(K).  :func:`measure_noise` returns it with a
  confidence interval (chi-square on the pooled degrees of freedom); the epsilon-accuracy of a
  perfect predictor against such labels, the ceiling of every model, follows from it
  (``anavi.evaluation.metrics.label_noise_ceiling``).

All functions are pure: arrays in, values out.  dB throughout.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import stats

from anavi.schemas import PATH_TYPES

__all__ = [
    "PATH_TYPES", "Calibration", "LabelNoise", "calibrate", "measure_noise", "path_type",
    "select_check_poses",
]


def path_type(line_of_sight: bool, same_room: bool) -> str:
    """``line_of_sight`` when nothing lies between robot and listener, else ``same_room`` when both
    are in one room, else ``other_room``."""
    if line_of_sight:
        return "line_of_sight"
    return "same_room" if same_room else "other_room"


def select_check_poses(pairs: Sequence[tuple[str, str]], n_pairs: int, rng: np.random.Generator) -> list[str]:
    """Robot positions whose pairs make a check subset of about ``n_pairs`` pairs, stratified by path type.

    Whole robot positions are taken (the engine simulates all listeners of a position in one
    context).  Positions are visited in a random order and taken while they add a pair of a path
    type that has fewer than ``ceil(n_pairs / 3)`` pairs so far (types without enough pairs in the
    split are filled from the others), until at least ``n_pairs`` pairs are chosen.

    Parameters
    ----------
    pairs : (pose_id, path_type) per pair of the split
    n_pairs : pairs wanted (0: none)
    rng : the subset's random generator

    Returns
    -------
    Sorted pose ids.

    Raises
    ------
    ValueError
        When ``n_pairs`` is larger than the number of pairs.
    """
    if n_pairs <= 0:
        return []
    if n_pairs > len(pairs):
        raise ValueError(f"{n_pairs} check pairs asked, the split has only {len(pairs)}")
    by_pose: dict[str, list[str]] = {}
    for pose, kind in pairs:
        by_pose.setdefault(pose, []).append(kind)
    available = {t: sum(k == t for _, k in pairs) for t in PATH_TYPES}
    target = {t: min(math.ceil(n_pairs / len(PATH_TYPES)), available[t]) for t in PATH_TYPES}
    order = [sorted(by_pose)[i] for i in rng.permutation(len(by_pose))]
    chosen, count, total = [], dict.fromkeys(PATH_TYPES, 0), 0
    for strict in (True, False):  # first positions that fill a short stratum, then any
        for pose in order:
            if total >= n_pairs and all(count[t] >= target[t] for t in PATH_TYPES):
                break
            if pose in chosen:
                continue
            kinds = by_pose[pose]
            if strict and not any(count[k] < target[k] for k in kinds):
                continue
            chosen.append(pose)
            total += len(kinds)
            for k in kinds:
                count[k] += 1
    return sorted(chosen)


# ------------------------------------------------------------------------------------------- noise
@dataclass(frozen=True)
class LabelNoise:
    """The measured noise of one fidelity's labels.

    ``call_sd_db``: one engine call's label sd (pooled within-pair), with its 95 % interval;
    ``label_sd_db``: the sd of a label made of ``calls`` calls (``call_sd_db / sqrt(calls)``), with its
    interval; ``by_path_type``: ``call_sd_db`` and pair counts per path type.
    """

    fidelity: str
    calls: int
    n_pairs: int
    n_calls_per_pair: float
    dof: int
    call_sd_db: float
    call_sd_ci_db: tuple[float, float]
    label_sd_db: float
    label_sd_ci_db: tuple[float, float]
    by_path_type: dict[str, dict[str, float]] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """As JSON-able data (NaN as None)."""
        return _json_safe(asdict(self))


def _pooled_sd(groups: Iterable[np.ndarray]) -> tuple[float, int]:
    ss, dof = 0.0, 0
    for g in groups:
        g = np.asarray(g, dtype=np.float64)
        if len(g) >= 2:
            ss += float(((g - g.mean()) ** 2).sum())
            dof += len(g) - 1
    return (math.sqrt(ss / dof) if dof else float("nan")), dof


def measure_noise(per_call: Sequence[np.ndarray], types: Sequence[str], calls: int, fidelity: str,
                  level: float = 0.95) -> LabelNoise:
    """The noise of a fidelity's labels from pairs with several calls each.

    Parameters
    ----------
    per_call : one array per pair of its per-call labels, dB (each at least 2 calls to count)
    types : the path type of each pair
    calls : calls averaged per label at this fidelity (K)
    fidelity : its name (for the record)
    level : confidence level of the intervals

    Returns
    -------
    :class:`LabelNoise`; NaN figures when no pair has 2 calls.
    """
    groups = [np.asarray(g, dtype=np.float64) for g in per_call]
    sd, dof = _pooled_sd(groups)
    if dof:
        lo, hi = (math.sqrt(dof * sd**2 / stats.chi2.ppf(q, dof)) for q in ((1 + level) / 2, (1 - level) / 2))
    else:
        lo = hi = float("nan")
    k = math.sqrt(calls)
    by_type = {}
    for t in PATH_TYPES:
        sel = [g for g, tt in zip(groups, types) if tt == t]
        s, d = _pooled_sd(sel)
        by_type[t] = {"n_pairs": len(sel), "call_sd_db": s, "dof": d}
    n_calls = float(np.mean([len(g) for g in groups])) if groups else 0.0
    return LabelNoise(fidelity, int(calls), len(groups), n_calls, dof, sd, (lo, hi), sd / k, (lo / k, hi / k),
                      by_type)


# ------------------------------------------------------------------------------------- calibration
@dataclass(frozen=True)
class Calibration:
    """The cheap labels' bias against the reference on the calibration pairs, and the decision.

    ``bias_db`` (reference - cheap, mean and standard error per path type, all pairs); ``fit_db``:
    the per-type correction fitted on half A; ``mae_raw_db`` / ``mae_corrected_db``: mean |reference -
    cheap| on half B without / with it; ``applied``: whether the correction goes onto the cheap labels
    (only when it lowers the error on half B).
    """

    cheap: str
    reference: str
    n_pairs: int
    bias_db: dict[str, dict[str, float]]
    fit_db: dict[str, float]
    n_fit: int
    n_holdout: int
    mae_raw_db: float
    mae_corrected_db: float
    applied: bool
    reason: str

    def correction_db(self, kind: str) -> float:
        """The correction added to a cheap label of path type ``kind`` (0 when not applied)."""
        return float(self.fit_db.get(kind, 0.0)) if self.applied else 0.0

    def to_dict(self) -> dict:
        """As JSON-able data (NaN as None)."""
        return _json_safe(asdict(self))


def _json_safe(x):
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def calibrate(cheap_db: np.ndarray, reference_db: np.ndarray, types: Sequence[str], rng: np.random.Generator,
              cheap: str = "cheap", reference: str = "reference", mode: str = "auto") -> Calibration:
    """Fit the per-path-type bias of cheap labels on half of the pairs; keep it if it helps on the rest.

    Parameters
    ----------
    cheap_db, reference_db : (N,) labels of the same pairs at the cheap and the reference fidelity, dB
    types : (N,) path type of each pair
    rng : splits the pairs into halves (stratified by path type)
    mode : ``auto`` (apply when it lowers the held-out error) or ``off`` (measure, never apply)

    Returns
    -------
    :class:`Calibration` (with NaN errors and ``applied`` False when there are fewer than 2 pairs).
    """
    c = np.asarray(cheap_db, dtype=np.float64)
    r = np.asarray(reference_db, dtype=np.float64)
    t = np.asarray(list(types), dtype=object)
    if not (len(c) == len(r) == len(t)):
        raise ValueError("calibrate: cheap_db, reference_db and types must have one entry per pair")
    d = r - c
    bias = {}
    for kind in PATH_TYPES:
        dk = d[t == kind]
        bias[kind] = {"n_pairs": len(dk), "mean_db": float(dk.mean()) if len(dk) else float("nan"),
                      "se_db": float(dk.std(ddof=1) / math.sqrt(len(dk))) if len(dk) > 1 else float("nan")}
    bias["all"] = {"n_pairs": len(d), "mean_db": float(d.mean()) if len(d) else float("nan"),
                   "se_db": float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else float("nan")}
    fit_half = np.zeros(len(d), dtype=bool)
    for kind in PATH_TYPES:
        idx = np.flatnonzero(t == kind)
        idx = idx[rng.permutation(len(idx))]
        fit_half[idx[: (len(idx) + 1) // 2]] = True
    hold = ~fit_half
    fit = {kind: float(d[fit_half & (t == kind)].mean()) for kind in PATH_TYPES if (fit_half & (t == kind)).any()}
    if hold.sum() == 0 or fit_half.sum() == 0:
        return Calibration(cheap, reference, len(d), bias, fit, int(fit_half.sum()), int(hold.sum()),
                           float("nan"), float("nan"), False, "fewer than 2 calibration pairs")
    corr = np.array([fit.get(kind, 0.0) for kind in t[hold]])
    mae_raw = float(np.abs(d[hold]).mean())
    mae_corr = float(np.abs(d[hold] - corr).mean())
    if mode == "off":
        applied, reason = False, "labels.bias_correction is off"
    elif mae_corr < mae_raw:
        applied, reason = True, f"lowers the held-out error from {mae_raw:.2f} to {mae_corr:.2f} dB"
    else:
        applied, reason = False, f"would not lower the held-out error ({mae_raw:.2f} -> {mae_corr:.2f} dB)"
    return Calibration(cheap, reference, len(d), bias, fit, int(fit_half.sum()), int(hold.sum()), mae_raw,
                       mae_corr, applied, reason)
