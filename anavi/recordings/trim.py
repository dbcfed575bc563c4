"""Finding the robot sound in a recording: explicit bounds, spoken markers, or energy.

The paper's protocol: start the recording, say "Action", play the robot sound, say "Cut", walk back and
stop.  :func:`trim` picks, in order of preference:

1. ``manifest``: explicit ``start_s`` / ``end_s`` (either may be given; the other is the file's start/end).
2. ``markers``: two speech-like bursts with the robot sound between them.  The recording is cut in frames
   (``frame_s`` Hann windows every ``hop_s``); a frame is active from ``on_db`` above the noise floor (the
   ``noise_percentile`` of the frame levels) until it drops below ``off_db`` above it (hysteresis), and
   active stretches closer than ``merge_gap_s`` are joined.  A stretch is a *marker* when it lasts
   ``marker_min_s`` .. ``marker_max_s`` and holds at least ``marker_band_fraction`` of its energy in
   ``marker_band_hz`` (300-3400 Hz: the telephone band where speech lives).  Of the consecutive marker
   pairs, the one enclosing the most non-marker activity (at least ``min_sound_s``) wins; the segment runs
   from the first onset to the last offset of that activity.
3. ``energy``: the same detector with gaps up to ``energy_merge_gap_s`` joined; the longest stretch of at
   least ``min_sound_s`` is the segment.
4. ``whole``: a recording with no quiet part (nothing ``on_db`` above its floor) is used whole (flagged).

Bounds are frame centres: for a sound well above the floor the onset is found within about half a
frame (10 ms with the defaults).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from anavi.config import RecordingsTrimParams
from anavi.recordings.audio import RecordingError

__all__ = ["Burst", "Segment", "detect_bursts", "frame_features", "segment_by_energy", "segment_by_markers",
           "trim"]

_FLOOR_DB = -120.0  # frame levels are clipped here (digital silence)
_CHUNK_FRAMES = 4096


@dataclass(frozen=True)
class Burst:
    """An active stretch of a recording.

    Attributes
    ----------
    start_s, end_s : float, s
    band_fraction : float, share of its energy within the marker band
    is_marker : bool, speech-like (short and band-limited)
    """

    start_s: float
    end_s: float
    band_fraction: float
    is_marker: bool

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class Segment:
    """The part of a recording that holds the robot sound.

    Attributes
    ----------
    start_s, end_s : float, s
    method : ``manifest`` | ``markers`` | ``energy`` | ``whole``
    markers : ((start_s, end_s), (start_s, end_s)) of the "Action" and "Cut" bursts (markers only)
    bursts : every active stretch found (for the check picture)
    """

    start_s: float
    end_s: float
    method: str
    markers: tuple[tuple[float, float], ...] = ()
    bursts: tuple[Burst, ...] = field(default=(), repr=False)


def frame_features(x: np.ndarray, sample_rate: float, frame_s: float, hop_s: float,
                   band_hz: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame level and band energy (Hann frames).

    Parameters
    ----------
    x : (N,) float, full scale
    sample_rate : float, Hz
    frame_s, hop_s : float, s
    band_hz : (lo, hi), Hz

    Returns
    -------
    t_s : (F,) frame centres, s
    level_db : (F,) mean square of the frame (Hann-weighted), dBFS, clipped at -120
    energy : (F,) spectral energy of the frame (DC excluded), arbitrary units
    band_energy : (F,) the part of ``energy`` within ``band_hz``
    """
    fs = float(sample_rate)
    x = np.asarray(x, dtype=np.float64)
    n = max(2, round(frame_s * fs))
    h = max(1, round(hop_s * fs))
    if x.size < n:
        x = np.pad(x, (0, n - x.size))
    nf = 1 + (x.size - n) // h
    win = np.hanning(n)
    wnorm = float(np.sum(win**2))
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    in_band = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    in_band[0] = False
    frames = np.lib.stride_tricks.sliding_window_view(x, n)[::h][:nf]
    level = np.empty(nf)
    energy = np.empty(nf)
    band = np.empty(nf)
    for c in range(0, nf, _CHUNK_FRAMES):
        fr = frames[c:c + _CHUNK_FRAMES] * win
        with np.errstate(divide="ignore"):
            level[c:c + len(fr)] = 10.0 * np.log10(np.sum(fr * fr, axis=1) / wnorm)
        spec = np.fft.rfft(fr, axis=1)
        p = spec.real**2 + spec.imag**2
        p[:, 0] = 0.0
        energy[c:c + len(fr)] = p.sum(axis=1)
        band[c:c + len(fr)] = p[:, in_band].sum(axis=1)
    t = (np.arange(nf) * h + n / 2.0) / fs
    return t, np.maximum(level, _FLOOR_DB), energy, band


def _hysteresis(level: np.ndarray, on: float, off: float) -> list[tuple[int, int]]:
    """Runs [i0, i1) of frames: start where level >= on, continue while level >= off."""
    runs, i, n = [], 0, level.size
    above_on = np.flatnonzero(level >= on)
    below_off = level < off
    k = 0
    while k < above_on.size:
        i = int(above_on[k])
        rest = np.flatnonzero(below_off[i:])
        j = i + int(rest[0]) if rest.size else n
        runs.append((i, j))
        k = int(np.searchsorted(above_on, j))
    return runs


def _merge(runs: list[tuple[int, int]], gap_frames: int) -> list[tuple[int, int]]:
    out: list[tuple[int, int]] = []
    for a, b in runs:
        if out and a - out[-1][1] <= gap_frames:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def detect_bursts(x: np.ndarray, sample_rate: float, p: RecordingsTrimParams,
                  merge_gap_s: float | None = None) -> tuple[list[Burst], bool]:
    """Active stretches of a recording, each classified as marker (speech-like) or not.

    Parameters
    ----------
    x : (N,) float, full scale
    sample_rate : float, Hz
    p : the trim settings
    merge_gap_s : float, s, join stretches closer than this (default ``p.merge_gap_s``)

    Returns
    -------
    bursts : list of Burst, in time order
    quiet : bool, False when no frame is ``on_db`` above the floor (a recording without a quiet part)
    """
    t, level, energy, band = frame_features(x, sample_rate, p.frame_s, p.hop_s, p.marker_band_hz)
    floor = float(np.percentile(level, p.noise_percentile))
    runs = _hysteresis(level, floor + p.on_db, floor + p.off_db)
    if not runs:
        return [], False
    hop = t[1] - t[0] if t.size > 1 else p.hop_s
    gap = p.merge_gap_s if merge_gap_s is None else merge_gap_s
    runs = _merge(runs, math.floor(gap / hop + 1e-9))
    bursts = []
    for a, b in runs:
        start, end = float(t[a] - hop / 2), float(t[b - 1] + hop / 2)
        e = float(energy[a:b].sum())
        frac = float(band[a:b].sum()) / e if e > 0 else 0.0
        dur = end - start
        marker = p.marker_min_s <= dur <= p.marker_max_s and frac >= p.marker_band_fraction
        bursts.append(Burst(max(0.0, start), end, frac, marker))
    return bursts, True


def segment_by_markers(bursts: list[Burst], p: RecordingsTrimParams) -> Segment | None:
    """The robot sound between two consecutive markers, or None when no marker pair encloses one."""
    marks = [i for i, b in enumerate(bursts) if b.is_marker]
    best, best_len = None, 0.0
    for ia, ib in itertools.pairwise(marks):
        inner = [b for b in bursts[ia + 1:ib] if not b.is_marker]
        length = sum(b.duration_s for b in inner)
        if inner and length >= p.min_sound_s and length > best_len:
            best, best_len = (ia, ib, inner), length
    if best is None:
        return None
    ia, ib, inner = best
    a, b = bursts[ia], bursts[ib]
    return Segment(inner[0].start_s, inner[-1].end_s, "markers",
                   markers=((a.start_s, a.end_s), (b.start_s, b.end_s)), bursts=tuple(bursts))


def segment_by_energy(x: np.ndarray, sample_rate: float, p: RecordingsTrimParams) -> Segment | None:
    """The longest active stretch of at least ``min_sound_s`` (gaps up to ``energy_merge_gap_s`` joined);
    the whole recording when it has no quiet part; None when nothing is long enough."""
    bursts, quiet = detect_bursts(x, sample_rate, p, merge_gap_s=p.energy_merge_gap_s)
    duration = len(x) / float(sample_rate)
    if not quiet:
        return Segment(0.0, duration, "whole")
    long = [b for b in bursts if b.duration_s >= p.min_sound_s]
    if not long:
        return None
    b = max(long, key=lambda b: b.duration_s)
    return Segment(b.start_s, min(b.end_s, duration), "energy", bursts=tuple(bursts))


def trim(x: np.ndarray, sample_rate: float, p: RecordingsTrimParams, start_s: float | None = None,
         end_s: float | None = None, *, where: str = "recording") -> Segment:
    """The robot-sound segment of a recording (see the module notes for the order of methods).

    Parameters
    ----------
    x : (N,) float, full scale
    sample_rate : float, Hz
    p : trim settings
    start_s, end_s : float or None, s, explicit bounds from the manifest
    where : named in errors

    Returns
    -------
    Segment

    Raises
    ------
    RecordingError
        Explicit bounds outside the file or not increasing; no segment of ``min_sound_s`` found.
    """
    fs = float(sample_rate)
    duration = len(x) / fs
    if start_s is not None or end_s is not None:
        s = 0.0 if start_s is None else float(start_s)
        e = duration if end_s is None else float(end_s)
        if s < 0:
            raise RecordingError(f"{where}: trim_start_s {s:g} is negative")
        if e > duration + 1e-6:
            raise RecordingError(f"{where}: trim_end_s {e:g} s is past the end of the file ({duration:.3f} s)")
        if e <= s:
            raise RecordingError(f"{where}: trim_end_s {e:g} must be larger than trim_start_s {s:g}")
        return Segment(s, min(e, duration), "manifest")
    bursts, quiet = detect_bursts(x, fs, p)
    if quiet:
        seg = segment_by_markers(bursts, p)
        if seg is not None:
            return seg
    seg = segment_by_energy(x, fs, p)
    if seg is None:
        raise RecordingError(f"{where}: no sound of at least {p.min_sound_s:g} s found above the noise floor "
                             "(give trim_start_s/trim_end_s)")
    return seg
