"""Real recordings: manifest, audio, trimming, calibrated levels, action profiles, comparison, paper tables.

* :mod:`anavi.recordings.manifest` -- :func:`read_manifest` (CSV -> :class:`ManifestRow`), :func:`parse_direction`.
* :mod:`anavi.recordings.audio` -- :func:`read_audio` (soundfile; channel choice; clipping), :func:`encode_flac`.
* :mod:`anavi.recordings.trim` -- :func:`trim`: manifest bounds, "Action"/"Cut" markers, energy detection.
* :mod:`anavi.recordings.levels` -- :func:`tone_calibration`, fast time weighting (the IEC 61672-1 A/C filters
  :func:`weight`, :func:`weighting_db`, :func:`weighting_sos` are :mod:`anavi.acoustics.weighting`'s),
  :func:`levels` (LAeq, LAFmax, LZFmax, LCpeak, the paper's FFT max dB, LUFS), :func:`band_levels` (octave-band
  LZeq and LAeq, 63 Hz - 8 kHz).
* :mod:`anavi.recordings.profiles` -- :func:`action_profiles`: source level per robot action over takes, at the
  microphone and at 1 m in free field (octave spectra); :func:`source_signal` (the source take's pressure at
  1 m); :func:`format_actions` (a fixed-width table of the actions).
* :mod:`anavi.recordings.compare` -- :func:`compare`: measured vs predicted listener levels (paper's table).
* :mod:`anavi.recordings.reference` -- the paper's two real-world tables and their arithmetic.
* :mod:`anavi.recordings.pictures` -- the check picture of a recording (waveform + spectrogram + segment).
"""

from anavi.acoustics.weighting import weight, weighting_db, weighting_sos
from anavi.recordings.audio import Audio, RecordingError, clipping, encode_flac, read_audio
from anavi.recordings.compare import compare, paper_linear_db, physical_db
from anavi.recordings.levels import ToneCalibration, band_levels, levels, tone_calibration
from anavi.recordings.manifest import Manifest, ManifestError, ManifestRow, parse_direction, read_manifest
from anavi.recordings.profiles import action_profiles, format_actions, source_signal
from anavi.recordings.trim import Burst, Segment, trim

__all__ = [
    "Audio", "Burst", "Manifest", "ManifestError", "ManifestRow", "RecordingError", "Segment", "ToneCalibration",
    "action_profiles", "band_levels", "clipping", "compare", "encode_flac", "format_actions", "levels",
    "paper_linear_db", "parse_direction", "physical_db", "read_audio", "read_manifest", "source_signal",
    "tone_calibration", "trim", "weight", "weighting_db", "weighting_sos",
]
