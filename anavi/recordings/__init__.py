"""Real recordings: manifest, audio, trimming, calibrated levels, action profiles, comparison, paper tables.

* :mod:`anavi.recordings.manifest` -- :func:`read_manifest` (CSV -> :class:`ManifestRow`), :func:`parse_direction`.
* :mod:`anavi.recordings.audio` -- :func:`read_audio` (soundfile; channel choice; clipping), :func:`encode_flac`.
* :mod:`anavi.recordings.trim` -- :func:`trim`: manifest bounds, "Action"/"Cut" markers, energy detection.
* :mod:`anavi.recordings.levels` -- :func:`tone_calibration`, fast time weighting (the IEC 61672-1 A/C filters
  :func:`weight`, :func:`weighting_db`, :func:`weighting_sos` are :mod:`anavi.acoustics.weighting`'s),
  :func:`levels` (LAeq, LAFmax, LZFmax, LCpeak, the paper's FFT max dB, LUFS).
* :mod:`anavi.recordings.profiles` -- :func:`action_profiles`: source level per robot action over takes.
* :mod:`anavi.recordings.compare` -- :func:`compare`: measured vs predicted listener levels (paper's table).
* :mod:`anavi.recordings.reference` -- the paper's two real-world tables and their arithmetic.
* :mod:`anavi.recordings.pictures` -- the check picture of a recording (waveform + spectrogram + segment).
"""

from anavi.acoustics.weighting import weight, weighting_db, weighting_sos
from anavi.recordings.audio import Audio, RecordingError, clipping, encode_flac, read_audio
from anavi.recordings.compare import compare, paper_linear_db, physical_db
from anavi.recordings.levels import ToneCalibration, levels, tone_calibration
from anavi.recordings.manifest import Manifest, ManifestError, ManifestRow, parse_direction, read_manifest
from anavi.recordings.profiles import action_profiles
from anavi.recordings.trim import Burst, Segment, trim

__all__ = [
    "Audio", "Burst", "Manifest", "ManifestError", "ManifestRow", "RecordingError", "Segment", "ToneCalibration",
    "action_profiles", "clipping", "compare", "encode_flac", "levels", "paper_linear_db", "parse_direction",
    "physical_db", "read_audio", "read_manifest", "tone_calibration", "trim", "weight", "weighting_db",
    "weighting_sos",
]
