"""The check picture of a recording: waveform and spectrogram with the chosen segment shaded.

A person looks at it to accept the trim: in the waveform panel the robot-sound segment is shaded green,
the "Action"/"Cut" markers (when they set the segment) orange and every other detected burst grey; the
spectrogram shows the same bounds as green (segment) and dashed orange (markers) lines.  Drawing holds :data:`anavi.plotting.MPL_LOCK`.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from anavi.plotting import serialised, set_title
from anavi.recordings.trim import Segment

__all__ = ["recording_figure"]

_MAX_COLUMNS = 2000  # waveform drawn as a min/max envelope of at most this many columns


@serialised
def recording_figure(x: np.ndarray, sample_rate: float, segment: Segment, title: str, subtitle: str = ""):
    """A Matplotlib figure (2 panels and the spectrogram's colour bar, 8 x 3.8 in) of one recording.

    Parameters
    ----------
    x : (N,) float, the whole recording, full scale
    sample_rate : float, Hz
    segment : the chosen segment (its method and markers are shown)
    title : first title line (e.g. the recording id)
    subtitle : second title line (e.g. the levels)

    Returns
    -------
    matplotlib.figure.Figure (the caller saves and closes it, e.g. with ``anavi.plotting.png_bytes``)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fs = float(sample_rate)
    x = np.asarray(x, dtype=np.float64)
    dur = x.size / fs
    fig = plt.figure(figsize=(8, 3.8))
    gs = fig.add_gridspec(2, 2, height_ratios=[1, 1.4], width_ratios=[1, 0.018], wspace=0.02)
    ax_w = fig.add_subplot(gs[0, 0])
    ax_s = fig.add_subplot(gs[1, 0], sharex=ax_w)
    ax_w.tick_params(labelbottom=False)
    cols = min(_MAX_COLUMNS, x.size)
    edges = np.linspace(0, x.size, cols + 1).astype(int)
    lo = np.minimum.reduceat(x, edges[:-1])
    hi = np.maximum.reduceat(x, edges[:-1])
    t = edges[:-1] / fs
    ax_w.fill_between(t, lo, hi, color="tab:blue", lw=0.4, step="post")
    for b in segment.bursts:
        ax_w.axvspan(b.start_s, b.end_s, color="0.6", alpha=0.25, lw=0)
    for a, b in segment.markers:
        ax_w.axvspan(a, b, color="tab:orange", alpha=0.35, lw=0)
    ax_w.axvspan(segment.start_s, segment.end_s, color="tab:green", alpha=0.25, lw=0)
    ax_w.set_ylabel("amplitude (FS)")
    peak = float(np.abs(x).max()) or 1.0
    ax_w.set_ylim(-1.05 * peak, 1.05 * peak)
    nper = int(2 ** np.ceil(np.log2(max(64, 0.03 * fs))))
    f, tt, sxx = signal.spectrogram(x, fs=fs, nperseg=nper, noverlap=nper // 2, window="hann")
    with np.errstate(divide="ignore"):
        db = 10 * np.log10(sxx + 1e-20)
    vmax = float(db.max())
    im = ax_s.imshow(db, origin="lower", aspect="auto", cmap="magma", vmin=vmax - 80, vmax=vmax, interpolation="nearest",
                extent=(float(tt[0] - (tt[1] - tt[0]) / 2) if tt.size > 1 else 0.0, float(tt[-1]), 0.0, f[-1] / 1000.0))
    for a, b in segment.markers:  # on the spectrogram: bounds as lines, so that the picture stays readable
        for t_s in (a, b):
            ax_s.axvline(t_s, color="tab:orange", lw=1.2, ls="--")
    for t_s in (segment.start_s, segment.end_s):
        ax_s.axvline(t_s, color="lime", lw=1.6)
    ax_s.set_ylabel("frequency (kHz)")
    fig.colorbar(im, cax=fig.add_subplot(gs[1, 1]), label="power\n(dB re FS$^2$/Hz)")
    ax_s.set_xlabel("time (s)")
    ax_s.set_xlim(0, dur)
    label = f"segment {segment.start_s:.2f}-{segment.end_s:.2f} s ({segment.method})"
    set_title(ax_w, f"{title}: {label}" + (f"\n{subtitle}" if subtitle else ""), fontsize=9)
    fig.subplots_adjust(left=0.08, right=0.92, bottom=0.11, top=0.88, hspace=0.08)
    return fig
