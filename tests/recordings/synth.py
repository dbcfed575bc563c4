"""Synthetic test signals whose truth is known: tones, pink noise, speech-like bursts, robot sounds."""

from __future__ import annotations

import numpy as np
from scipy import signal


def tone(freq_hz: float, rms: float, duration_s: float, fs: int, phase: float = 0.0) -> np.ndarray:
    """A sine of RMS ``rms`` (full scale), shape (round(duration_s * fs),)."""
    t = np.arange(round(duration_s * fs)) / fs
    return rms * np.sqrt(2.0) * np.sin(2 * np.pi * freq_hz * t + phase)


def pink_noise(n: int, rng: np.random.Generator) -> np.ndarray:
    """Pink (1/f power) Gaussian noise of unit RMS, shaped in the frequency domain, shape (n,)."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.arange(spec.size, dtype=np.float64)
    f[0] = 1.0
    spec /= np.sqrt(f)
    spec[0] = 0.0
    x = np.fft.irfft(spec, n)
    return x / np.sqrt(np.mean(x**2))


def band_limit(x: np.ndarray, fs: int, lo_hz: float, hi_hz: float) -> np.ndarray:
    """``x`` with every FFT bin outside [lo_hz, hi_hz] zeroed (brick wall)."""
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    spec[(f < lo_hz) | (f > hi_hz)] = 0.0
    return np.fft.irfft(spec, x.size)


def speech_burst(duration_s: float, rms: float, fs: int, rng: np.random.Generator, f0_hz: float = 140.0) -> np.ndarray:
    """A speech-like burst: a glottal-like pulse train at ``f0_hz`` through formant resonances, band-limited
    to 300-3400 Hz, with a syllable envelope; RMS ``rms``; shape (round(duration_s * fs),)."""
    n = round(duration_s * fs)
    t = np.arange(n) / fs
    pulses = np.zeros(n)
    period = fs / f0_hz
    idx = np.arange(0, n, period).astype(int)
    pulses[idx[idx < n]] = 1.0
    x = pulses + 0.05 * rng.standard_normal(n)
    for fc, bw in ((700.0, 130.0), (1220.0, 170.0), (2600.0, 250.0)):
        b, a = signal.iirpeak(fc, fc / bw, fs)
        x = x + 2.0 * signal.lfilter(b, a, pulses)
    x = band_limit(x, fs, 300.0, 3400.0)
    env = np.sin(np.pi * np.clip(t / duration_s, 0, 1)) ** 0.5
    x = x * env
    return rms * x / np.sqrt(np.mean(x**2))


def robot_sound(duration_s: float, rms: float, fs: int, rng: np.random.Generator) -> np.ndarray:
    """A robot-like sound: broadband pink noise with a motor whine (300 Hz and harmonics), RMS ``rms``."""
    n = round(duration_s * fs)
    t = np.arange(n) / fs
    x = pink_noise(n, rng) + 0.7 * sum(np.sin(2 * np.pi * 300.0 * k * t) / k for k in (1, 2, 3))
    ramp = np.minimum(1.0, np.minimum(t, t[-1] - t) / 0.005)  # 5 ms fades, no clicks
    x = x * ramp
    return rms * x / np.sqrt(np.mean(x**2))


def place(total_s: float, fs: int, parts: list[tuple[float, np.ndarray]], floor_rms: float,
          rng: np.random.Generator) -> np.ndarray:
    """A recording of ``total_s`` s: white noise of RMS ``floor_rms`` plus each part added at its start time (s)."""
    x = floor_rms * rng.standard_normal(round(total_s * fs))
    for start, part in parts:
        i = round(start * fs)
        x[i:i + part.size] += part[: x.size - i]
    return x
