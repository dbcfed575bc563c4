"""Reading recordings: any file soundfile decodes (WAV, FLAC, OGG, ...), any sample rate, one channel.

Samples are float64 in full-scale units (an integer file's largest code is ``+-1``).  Multichannel files
give one channel (an index) or the mean of all channels.  Clipping is measured on the raw channels,
before any mixing, since a mean can hide a clipped channel.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import soundfile as sf

__all__ = ["Audio", "RecordingError", "clipping", "encode_flac", "peak_dbfs", "read_audio"]


class RecordingError(ValueError):
    """A recording (or its manifest row, calibration or panorama) that cannot be used; names the row or file."""


@dataclass(frozen=True)
class Audio:
    """One decoded recording.

    Attributes
    ----------
    samples : (N,) float64, full scale +-1 (the chosen channel, or the mean of the channels)
    sample_rate : int, Hz
    n_channels : int, channels in the file
    channel : str, ``"mean"`` or the channel index used
    peak : float, largest ``|sample|`` over all channels of the file (full scale)
    clipped_samples : int, samples of all channels that belong to a clipped run (see :func:`clipping`)
    clipped_fraction : float, ``clipped_samples / (N * n_channels)``
    subtype : str, soundfile's subtype of the file (``PCM_16``, ``FLOAT``, ``VORBIS``, ...)
    """

    samples: np.ndarray
    sample_rate: int
    n_channels: int
    channel: str
    peak: float
    clipped_samples: int
    clipped_fraction: float
    subtype: str

    @property
    def duration_s(self) -> float:
        """Length, s."""
        return self.samples.size / self.sample_rate


def clipping(data: np.ndarray, level: float = 0.999, min_run: int = 3) -> int:
    """Samples that lie in runs of at least ``min_run`` consecutive samples with ``|x| >= level``.

    Parameters
    ----------
    data : (N,) or (N, C) float, full scale
    level : float, fraction of full scale (an int16 file's largest code reads 0.99997)
    min_run : int, consecutive samples that make a run (isolated full-scale samples are not clipping)

    Returns
    -------
    int, clipped samples over all channels.
    """
    a = np.abs(np.asarray(data, dtype=np.float64))
    if a.ndim == 1:
        a = a[:, None]
    total = 0
    for c in range(a.shape[1]):
        hot = np.concatenate([[False], a[:, c] >= level, [False]])
        edges = np.flatnonzero(np.diff(hot.astype(np.int8)))
        runs = edges[1::2] - edges[0::2]
        total += int(runs[runs >= min_run].sum())
    return total


def peak_dbfs(peak: float) -> float:
    """``20 log10(peak)``, dB re full scale (``-inf`` for 0)."""
    return 20.0 * math.log10(peak) if peak > 0 else -math.inf


def read_audio(path: str | Path, channel: str | int = "mean", *, where: str = "recording",
               clip_level: float = 0.999, clip_min_run: int = 3) -> Audio:
    """Decode an audio file into one float64 channel.

    Parameters
    ----------
    path : audio file (any format libsndfile reads: WAV, FLAC, OGG/Vorbis, AIFF, ...)
    channel : ``"mean"`` (mean of the channels) or a channel index (0-based; ``"1"`` works too)
    where : what to name in errors (the manifest row)
    clip_level, clip_min_run : see :func:`clipping`

    Returns
    -------
    Audio

    Raises
    ------
    RecordingError
        Missing file, a file that does not decode, no samples, non-finite samples, or a channel the
        file does not have.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{where}: audio file {path} not found")
    try:
        with sf.SoundFile(path) as f:
            subtype = f.subtype
            data = f.read(dtype="float64", always_2d=True)
            fs = int(f.samplerate)
    except (sf.LibsndfileError, RuntimeError, TypeError, ValueError) as err:
        msg = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise RecordingError(f"{where}: cannot decode audio file {path} ({msg})") from None
    if data.shape[0] == 0:
        raise RecordingError(f"{where}: audio file {path} has no samples")
    if not np.isfinite(data).all():
        raise RecordingError(f"{where}: audio file {path} has non-finite samples")
    n_ch = data.shape[1]
    if str(channel) == "mean":
        x = data.mean(axis=1)
        used = "mean"
    else:
        try:
            k = int(channel)
        except (TypeError, ValueError):
            raise RecordingError(f"{where}: channel must be 'mean' or a channel index, got {channel!r}") from None
        if not 0 <= k < n_ch:
            raise RecordingError(f"{where}: channel {k} does not exist in {path} ({n_ch} channel(s))")
        x = data[:, k].copy()
        used = str(k)
    clipped = clipping(data, clip_level, clip_min_run)
    return Audio(samples=np.ascontiguousarray(x), sample_rate=fs, n_channels=n_ch, channel=used,
                 peak=float(np.abs(data).max()), clipped_samples=clipped,
                 clipped_fraction=clipped / data.size, subtype=subtype)


def encode_flac(x: np.ndarray, sample_rate: int, subtype: str = "PCM_24") -> bytes:
    """FLAC bytes of a mono float signal (full scale +-1; values beyond it are clipped by the codec).

    Parameters
    ----------
    x : (N,) float, full scale
    sample_rate : int, Hz
    subtype : ``PCM_16`` or ``PCM_24``
    """
    buf = io.BytesIO()
    sf.write(buf, np.clip(np.asarray(x, dtype=np.float64), -1.0, 1.0), int(sample_rate), format="FLAC",
             subtype=subtype)
    return buf.getvalue()
