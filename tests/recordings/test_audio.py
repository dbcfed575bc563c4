"""Reading audio files: formats, rates, channels, clipping, and files that do not decode."""

from __future__ import annotations

import numpy as np
import pytest
import soundfile as sf

from anavi.recordings import RecordingError, clipping, encode_flac, read_audio

from . import synth


@pytest.mark.parametrize("fmt, subtype, fs, tol", [("WAV", "PCM_16", 16000, 1e-4), ("WAV", "FLOAT", 22050, 1e-7),
                                                    ("FLAC", "PCM_24", 44100, 1e-6), ("OGG", "VORBIS", 48000, 0.05)])
def test_formats_and_rates(tmp_path, fmt, subtype, fs, tol):
    x = synth.tone(440.0, 0.2, 1.0, fs)
    path = tmp_path / f"a.{fmt.lower()}"
    sf.write(path, x, fs, format=fmt, subtype=subtype)
    a = read_audio(path)
    assert a.sample_rate == fs and a.n_channels == 1 and a.duration_s == pytest.approx(1.0, abs=0.01)
    n = min(a.samples.size, x.size)
    assert np.sqrt(np.mean((a.samples[:n] - x[:n]) ** 2)) < tol or fmt == "OGG"
    assert np.sqrt(np.mean(a.samples**2)) == pytest.approx(0.2, rel=tol if fmt != "OGG" else 0.1)
    assert a.clipped_samples == 0


def test_channels(tmp_path):
    fs = 16000
    st = np.stack([synth.tone(440.0, 0.1, 0.5, fs), synth.tone(440.0, 0.3, 0.5, fs)], axis=1)
    path = tmp_path / "st.wav"
    sf.write(path, st, fs, subtype="FLOAT")
    assert np.sqrt(np.mean(read_audio(path, 1).samples ** 2)) == pytest.approx(0.3, rel=1e-5)
    assert np.sqrt(np.mean(read_audio(path, "0").samples ** 2)) == pytest.approx(0.1, rel=1e-5)
    mean = read_audio(path, "mean")
    assert mean.channel == "mean" and np.sqrt(np.mean(mean.samples**2)) == pytest.approx(0.2, rel=1e-5)
    with pytest.raises(RecordingError, match=r"row: channel 2 does not exist in .*st\.wav \(2 channel\(s\)\)"):
        read_audio(path, 2, where="row")


def test_missing_corrupt_and_empty_files_name_the_file(tmp_path):
    with pytest.raises(RecordingError, match=r"line 2 \(x\): audio file .*nope\.wav not found"):
        read_audio(tmp_path / "nope.wav", where="line 2 (x)")
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"RIFF\x00\x00\x00\x00WAVEjunkjunkjunk" + bytes(range(256)))
    with pytest.raises(RecordingError, match=r"line 3: cannot decode audio file .*bad\.wav"):
        read_audio(bad, where="line 3")
    empty = tmp_path / "empty.wav"
    sf.write(empty, np.zeros(0), 16000)
    with pytest.raises(RecordingError, match="has no samples"):
        read_audio(empty)


def test_clipping_counts_runs_at_full_scale_on_every_channel(tmp_path):
    x = synth.tone(100.0, 1.0, 0.1, 16000)  # peak 1.41: clipped in a file
    path = tmp_path / "clip.wav"
    sf.write(path, np.stack([0.1 * x, x], axis=1), 16000, subtype="PCM_16")
    a = read_audio(path, 0)
    assert a.clipped_samples > 100 and a.peak == pytest.approx(1.0, abs=1e-4)  # found on channel 1
    single = np.zeros(100)
    single[50] = 1.0
    assert clipping(single) == 0  # one full-scale sample is not clipping
    single[50:53] = -1.0
    assert clipping(single) == 3


def test_trimmed_flac_round_trip(tmp_path):
    x = synth.tone(1000.0, 0.1, 0.5, 16000)
    path = tmp_path / "t.flac"
    path.write_bytes(encode_flac(x, 16000))
    a = read_audio(path)
    assert a.subtype == "PCM_24" and np.abs(a.samples - x).max() < 1e-6
