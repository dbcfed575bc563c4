"""Octave-band transfer gains of an impulse response (IR), relative to the free field at 1 m.

What a listener hears of a robot's action is its source spectrum times the room's transfer function.  Per
octave band ``b`` (centre ``fc``, brick-wall edges ``[fc / sqrt 2, fc sqrt 2)`` as
:func:`anavi.acoustics.levels.octave_band_edges`) the *gain* of a robot -> listener IR ``h`` is

    ``G_b = 10 log10( E_b(h) / E_b(h_ff) )``, dB,

with ``E_b`` the IR's energy in the band (Parseval: the sum of ``|FFT|^2`` over the band's bins / N) and
``h_ff`` the **same engine's** free-field IR at the reference distance :data:`REFERENCE_DISTANCE_M` (1 m):
its direct sound alone, with the same settings (``global_volume``, sample rate, ...), simulated in an anechoic
box by :func:`anavi.stages.rir.free_field_ir`.  The engine's level convention therefore cancels: RLR with ``global_volume``
0.25 gives a direct sound of amplitude ``~0.075 / r`` (measured 0.0749 at 1 m, ``0.3 x global_volume``),
pyroomacoustics ``~1 / r`` (energy 0.955 at 1 m with air absorption, 0.978 without); both give ``G_b = 0`` dB at
1 m in free field and ``-20 log10(r)`` at ``r`` (within 0.4 dB at 4 m: docs/acoustics-facts.md, "Transfer gains";
``tests/acoustics/test_transfer.py``).  Band edges are those of the exact base-2 centres
(:func:`anavi.acoustics.levels.octave_band_edges`: the nominal 63 Hz band is 44.2-88.4 Hz), so the bands tile.

A source whose octave-band level at 1 m in free field is ``L_src,b`` (dB SPL; what a recording at a stated
microphone distance is brought to, :mod:`anavi.recordings.profiles`) is heard at the listener with

    ``L_b = L_src,b + G_b``  and, A-weighted,  ``L_A = 10 log10 sum_b 10^((L_src,b + A_b + G_b) / 10)``

(:func:`shortcut_level_db`; ``L_src,b + A_b`` is the band's A-weighted level, measured on the recording).
This is a steady-state, band-averaged estimate: it is exact when the source spectrum is flat within each band
(or the IR's spectrum is), and the ``evaluate`` stage measures its error against exact convolution
(:mod:`anavi.evaluation.listener`).

Closed forms the tests hold the engines to (:func:`diffuse_field_gain_db`): in a room of surface ``S`` and mean
absorption ``alpha``, the steady-state energy relative to the free field at 1 m is ``1 / r^2 + 16 pi / A``
(direct + diffuse field: ``L = L_W + 10 log10(1 / (4 pi r^2) + 4 / A)`` divided by the free field's
``1 / (4 pi)``), with the equivalent absorption area ``A = -S ln(1 - alpha)`` (Eyring) or ``S alpha`` (Sabine).
Hopkins-Stryker's room constant ``R = A / (1 - alpha)`` (the first reflection taken out) is 1-2.2 dB lower at
``alpha`` 0.2-0.4; the engine follows the form above (``tests/acoustics/test_transfer.py``).

Band energies need a fine enough spectrum: a signal shorter than one second is zero-padded to one second
(1 Hz bins) before the bands are summed, so that the 63 Hz band of a few-millisecond free-field IR is not empty.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from anavi.acoustics.ir import _as_ir, _check_rate, _power
from anavi.acoustics.levels import _band_energy
from anavi.config import LabelsParams

__all__ = [
    "FREE_FIELD_FILE",
    "GAIN_BANDS_HZ",
    "REFERENCE_DISTANCE_M",
    "band_energy",
    "band_tag",
    "diffuse_field_gain_db",
    "gain_keys",
    "octave_gains_db",
    "reference_amplitude",
    "shortcut_level_db",
]

#: Octave bands of the transfer gains and the action spectra, Hz (63 Hz - 8 kHz; a band whose lower edge is at
#: or above Nyquist is NaN): the default of ``labels.gain_bands_hz``.
GAIN_BANDS_HZ: tuple[float, ...] = tuple(LabelsParams().gain_bands_hz)
#: The distance of the free-field reference, m.
REFERENCE_DISTANCE_M = 1.0
#: The file of the ``rir`` stage's output holding each engine setting's free-field IR at 1 m.
FREE_FIELD_FILE = "free_field.json"



def band_tag(fc: float) -> str:
    """Column tag of a band centre: ``63``, ``1000``, ``31p5``."""
    return str(int(fc)) if float(fc).is_integer() else f"{fc:g}".replace(".", "p")


def gain_keys(bands_hz: Sequence[float] = GAIN_BANDS_HZ) -> tuple[str, ...]:
    """Labels columns of the gains: ``gain_db_<fc>`` per band, in band order."""
    return tuple(f"gain_db_{band_tag(fc)}" for fc in bands_hz)


def band_energy(x: np.ndarray, sample_rate: float, bands_hz: Sequence[float] = GAIN_BANDS_HZ,
                *, where: str = "ir") -> np.ndarray:
    """Energy of a signal per octave band (brick-wall FFT masks), in the signal's units squared x samples.

    Parameters
    ----------
    x : (N,) float, samples
    sample_rate : float, Hz
    bands_hz : centre frequencies, Hz

    Returns
    -------
    (B,) float64: ``sum`` over the band's rfft bins of ``|X_k|^2`` (both signs of frequency) ``/ N``, i.e. the
    band's share of ``sum x^2`` (the bands tiling the spectrum sum to it); NaN for a band with no bin.
    """
    s = _as_ir(x, where)
    fs = _check_rate(sample_rate, where)
    n = max(s.size, math.ceil(fs))  # at least 1 Hz bins: padding keeps the energy, refines the bands
    if n > s.size:
        s = np.concatenate([s, np.zeros(n - s.size)])
    return _band_energy(_power(s), n, fs, bands_hz)


def octave_gains_db(ir: np.ndarray, sample_rate: float, reference_energy: np.ndarray,
                    bands_hz: Sequence[float] = GAIN_BANDS_HZ, *, where: str = "ir") -> np.ndarray:
    """The IR's gain per octave band relative to the free-field IR at 1 m, dB.

    Parameters
    ----------
    ir : (N,) float, the robot -> listener IR (engine units)
    sample_rate : float, Hz
    reference_energy : (B,) float, :func:`band_energy` of the engine's :func:`anavi.stages.rir.free_field_ir` (same bands)
    bands_hz : (B,) centre frequencies, Hz

    Returns
    -------
    (B,) float64 dB; ``-inf`` for a band without energy (an all-zero IR is refused: ``IRError``), NaN where the
    band has no FFT bin or its reference no energy.
    """
    e = band_energy(ir, sample_rate, bands_hz, where=where)
    ref = np.asarray(reference_energy, dtype=np.float64)
    if ref.shape != e.shape:
        raise ValueError(f"{where}: reference_energy has {ref.size} bands, expected {e.size}")
    with np.errstate(divide="ignore", invalid="ignore"):
        g = 10.0 * np.log10(e / np.where(ref > 0, ref, np.nan))
    return g


def reference_amplitude(reference_ir: np.ndarray) -> float:
    """``sqrt(sum h_ff^2)``: the free-field IR's broadband amplitude; ``h / it`` is the IR in units of the free
    field at 1 m (a unit impulse there), what a calibrated source recording at 1 m is convolved with."""
    x = np.asarray(reference_ir, dtype=np.float64)
    a = float(np.sqrt(np.sum(x * x)))
    if not a > 0:
        raise ValueError("free-field reference IR has no energy")
    return a


def shortcut_level_db(source_band_db: np.ndarray, gains_db: np.ndarray) -> np.ndarray:
    """The listener's level by octave bands: ``10 log10 sum_b 10^((L_src,b + G_b) / 10)``, dB.

    Parameters
    ----------
    source_band_db : (..., B) source level per band at 1 m in free field, dB (A-weighted band levels give
        dB(A)); NaN (no band there) and ``-inf`` bands count nothing
    gains_db : (..., B) transfer gains re free field at 1 m, dB (broadcast against ``source_band_db``)

    Returns
    -------
    (...) float64, dB; NaN where no band has both a source level and a gain.
    """
    s = np.asarray(source_band_db, dtype=np.float64)
    g = np.asarray(gains_db, dtype=np.float64)
    total = s + g
    ok = np.isfinite(total)
    e = np.where(ok, 10.0 ** (np.where(ok, total, 0.0) / 10.0), 0.0).sum(axis=-1)
    with np.errstate(divide="ignore"):
        out = 10.0 * np.log10(e)
    return np.where(ok.any(axis=-1), out, np.nan)


def diffuse_field_gain_db(r_m: float | np.ndarray, surface_m2: float, alpha: float,
                          formula: str = "eyring") -> np.ndarray:
    """Steady-state gain re free field at 1 m of a diffuse room: ``10 log10(1 / r^2 + 16 pi / A)``.

    Parameters
    ----------
    r_m : source -> listener distance(s), m
    surface_m2 : the room's surface ``S``, m^2
    alpha : mean (energy) absorption coefficient, in (0, 1)
    formula : ``"eyring"`` (``A = -S ln(1 - alpha)``) or ``"sabine"`` (``A = S alpha``)

    Returns
    -------
    array of the shape of ``r_m``, dB
    """
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    if formula == "eyring":
        area = -surface_m2 * math.log(1.0 - alpha)
    elif formula == "sabine":
        area = surface_m2 * alpha
    else:
        raise ValueError(f"formula must be eyring or sabine, got {formula!r}")
    r = np.asarray(r_m, dtype=np.float64)
    return 10.0 * np.log10(1.0 / r**2 + 16.0 * math.pi / area)
