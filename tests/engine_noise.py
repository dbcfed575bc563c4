"""Tolerances for tests on the acoustic engine's stochastic output, derived from measured noise.

RLRAudioPropagation traces random rays.  For fixed inputs on one machine it is deterministic (a fresh
context reproduces an IR bit for bit), but which rays it draws depends on the CPU's floating point:
the IRs of an Intel Xeon and of an AMD EPYC differ, so one machine's draw is not a property of the
engine.  Successive ``simulate()`` calls on one context are distinct draws (their label spread falls
as 1/sqrt(K) over K calls, ``benchmarks/RESULTS.md``, ray-count study); moving a position by less
than a millimetre does *not* give a new draw (measured: the labels of 8 contexts jittered by 0.5 mm
differ by 0.1 dB sd against 0.4-1.0 dB between calls), so calls, not jittered contexts, are the samples.

A test on engine output therefore simulates K calls, takes the standard error of its statistic from
their spread, and states its claim at :data:`Z` standard errors:

* :func:`assert_consistent` -- the data do not contradict ``|true value| <= allowance`` (agreement:
  reciprocity, T20 against Eyring);  the allowance is the engine's *systematic* error, named in the
  test, never a margin for the noise;
* :func:`assert_exceeds` -- the data show ``true value > threshold`` (ordering: a wall makes it quieter).
"""

from __future__ import annotations

import numpy as np

from anavi.acoustics.labels import max_db

#: standard errors of the stated claims (two-sided 99.7 % for a normal statistic)
Z = 3.0


def labels_per_call(irs, label=max_db) -> np.ndarray:
    """``label(ir)`` (default: the paper's max dB) of every IR of ``backend.simulate(...)``:
    (calls, listeners) float64 dB."""
    return np.array([[label(ir) for ir in call] for call in irs], dtype=np.float64)


def mean_se(x: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard error of the mean along ``axis`` (sample sd with ddof 1 / sqrt(n))."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[axis]
    if n < 2:
        raise ValueError("a standard error needs at least 2 calls")
    return x.mean(axis=axis), x.std(axis=axis, ddof=1) / np.sqrt(n)


def diff_se(a: np.ndarray, b: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Difference of the means of two independent samples along ``axis`` and its standard error."""
    ma, sa = mean_se(a, axis)
    mb, sb = mean_se(b, axis)
    return ma - mb, np.hypot(sa, sb)


def assert_consistent(estimate, se, allowance: float, what: str) -> None:
    """Fail when ``|estimate| > allowance + Z * se`` (element-wise): a true error beyond ``allowance``."""
    est, se = np.atleast_1d(np.asarray(estimate, float)), np.atleast_1d(np.asarray(se, float))
    bound = allowance + Z * se
    bad = np.abs(est) > bound
    assert not bad.any(), (f"{what}: |estimate| {np.round(np.abs(est[bad]), 3)} > allowance {allowance} + "
                           f"{Z:g} x se {np.round(se[bad], 3)}")


def assert_exceeds(estimate, se, threshold: float, what: str) -> None:
    """Fail unless ``estimate - Z * se > threshold`` (element-wise): the data show a value above it."""
    est, se = np.atleast_1d(np.asarray(estimate, float)), np.atleast_1d(np.asarray(se, float))
    low = est - Z * se
    bad = low <= threshold
    assert not bad.any(), (f"{what}: estimate {np.round(est[bad], 3)} - {Z:g} x se {np.round(se[bad], 3)} "
                           f"is not above {threshold}")
