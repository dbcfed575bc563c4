"""Fit a room's absorption to one measurement: per-octave factors on its materials' absorption.

A robot team that owns one measurement of its room (octave T30 or T20 values, or a measured room
impulse response) can make the simulated room decay like the real one.  Per octave band ``b`` every
material's absorption is scaled by one factor ``k_b`` (in the absorption exponent, so that it stays
below 1)::

    alpha' = 1 - (1 - alpha) ** k_b          (= k_b * alpha for small alpha)

and ``k_b`` is found from Eyring's formula ``T = 0.161 V / (-S ln(1 - mean alpha))`` (the mean
weighted by the area of the faces seen from the source):

1. **start**: the room's volume ``V`` and surface ``S`` are measured by rays from the source (the
   air volume that holds it, whatever else the mesh contains), and ``k_b`` is set so that Eyring gives
   the measured time;
2. **verify** with the engine: simulate ``calls`` IRs source -> receiver, take their band T30 (or T20)
   and, where it misses the measurement by more than ``tolerance``, replace Eyring's constant
   ``0.161 V / S`` by the engine's own (``T_sim * -ln(1 - mean alpha)``) and solve again;
3. then Broyden steps on ``log T(log k)`` (the engine mixes neighbouring octaves in its frequency
   bands, so one octave's time also moves with its neighbours' factors), starting from Eyring's
   slopes;
4. stop when every band is within ``tolerance`` or after ``max_iter`` engine checks; what is
   returned is the best check (smallest largest deviation): always a simulated, verified state.

Bands the measurement does not give keep their coefficients (``k_b = 1``).  Scattering and
transmission are not changed.  Pure apart from the engine calls: arrays and tables in, a
:class:`FitResult` out; reading measurements (:func:`read_measurement`) is the only file access.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from anavi.acoustics.decay import band_t20, band_t30
from anavi.config import LabelsParams
from anavi.semantics.materials import BANDS_HZ

__all__ = [
    "EYRING_CONSTANT",
    "FitError",
    "FitResult",
    "Measurement",
    "RoomGeometry",
    "fit_absorption",
    "read_measurement",
    "room_geometry",
    "scaled_absorption",
]

#: Sabine's/Eyring's 24 ln(10) / c at c = 343 m/s, s/m.
EYRING_CONSTANT = 0.161
_K_MAX = 1e3
_METRICS = ("t30", "t20")
_DECAY_DB = {"t30": 35, "t20": 25}


class FitError(ValueError):
    """A measurement or fit that cannot be used; the one-line message names the file, row or option."""


# ------------------------------------------------------------------------------------ measurement
@dataclass(frozen=True)
class Measurement:
    """Measured decay times per octave band.

    Attributes
    ----------
    metric : ``"t30"`` or ``"t20"``
    bands_hz : (N,) octave centres, a subset of 125-4000 Hz, ascending
    times_s : (N,) decay times, s
    source : where it was read from
    """

    metric: str
    bands_hz: tuple[float, ...]
    times_s: tuple[float, ...]
    source: str = ""


def _check_time(value, where: str) -> float:
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise FitError(f"{where}: expected a decay time in s, got {value!r}") from None
    if not (math.isfinite(t) and 0.0 < t < 60.0):
        raise FitError(f"{where}: decay time {value!r} s must be a number in (0, 60)")
    return t


def _check_band(value, where: str) -> float:
    try:
        b = float(value)
    except (TypeError, ValueError):
        raise FitError(f"{where}: expected an octave band centre in Hz, got {value!r}") from None
    if b not in BANDS_HZ:
        raise FitError(f"{where}: band {value!r} Hz is not one of {', '.join(f'{x:g}' for x in BANDS_HZ)}")
    return b


def _measurement(metric: str, pairs: list[tuple[float, float]], where: str) -> Measurement:
    if not pairs:
        raise FitError(f"{where}: no decay times")
    bands = [b for b, _ in pairs]
    if len(set(bands)) != len(bands):
        dup = next(b for b in bands if bands.count(b) > 1)
        raise FitError(f"{where}: band {dup:g} Hz given twice")
    pairs = sorted(pairs)
    return Measurement(metric, tuple(b for b, _ in pairs), tuple(t for _, t in pairs), where)


def _read_yaml(path: Path) -> Measurement:
    try:
        data = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise FitError(f"{path}: malformed YAML ({' '.join(str(err).split())[:160]})") from None
    if not isinstance(data, dict):
        raise FitError(f"{path}: expected 't30:' or 't20:' with times per octave, got {type(data).__name__}")
    keys = [k for k in data if str(k).lower() in _METRICS]
    extra = sorted(str(k) for k in data if str(k).lower() not in _METRICS)
    if extra:
        raise FitError(f"{path}: unknown key {extra[0]!r} (expected t30 or t20)")
    if len(keys) != 1:
        raise FitError(f"{path}: give exactly one of t30, t20")
    metric, values = str(keys[0]).lower(), data[keys[0]]
    if isinstance(values, list):
        if len(values) != len(BANDS_HZ):
            raise FitError(f"{path}: {metric}: a list needs {len(BANDS_HZ)} values (125-4000 Hz), got "
                           f"{len(values)}; give a mapping {{band_hz: s}} for fewer bands")
        pairs = [(b, _check_time(v, f"{path}: {metric}[{i}]")) for i, (b, v) in enumerate(zip(BANDS_HZ, values))
                 if v is not None]
    elif isinstance(values, dict):
        pairs = [(_check_band(b, f"{path}: {metric}.{b}"), _check_time(v, f"{path}: {metric}.{b}"))
                 for b, v in values.items() if v is not None]
    else:
        raise FitError(f"{path}: {metric}: expected {{band_hz: s}} or a list of {len(BANDS_HZ)} times")
    return _measurement(metric, pairs, str(path))


def _read_csv(path: Path) -> Measurement:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise FitError(f"{path}: cannot read CSV ({type(err).__name__})") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if len(rows) < 2:
        raise FitError(f"{path}: needs a header (band_hz,t30_s or band_hz,t20_s) and at least one row")
    header = [h.strip().lower() for h in rows[0]]
    if "band_hz" not in header:
        raise FitError(f"{path}: no 'band_hz' column (header: {','.join(header)})")
    cols = [h for h in header if h.removesuffix("_s") in _METRICS]
    if len(cols) != 1:
        raise FitError(f"{path}: needs exactly one of the columns t30_s, t20_s (header: {','.join(header)})")
    i_b, i_t = header.index("band_hz"), header.index(cols[0])
    pairs = []
    for n, row in enumerate(rows[1:], start=2):
        if max(i_b, i_t) >= len(row):
            raise FitError(f"{path}: row {n}: expected {len(header)} columns, got {len(row)}")
        if not row[i_t].strip():
            continue
        pairs.append((_check_band(row[i_b].strip(), f"{path}: row {n}, band_hz"),
                      _check_time(row[i_t].strip(), f"{path}: row {n}, {cols[0]}")))
    return _measurement(cols[0].removesuffix("_s"), pairs, str(path))


def _read_wav(path: Path, metric: str) -> Measurement:
    import soundfile as sf

    try:
        x, fs = sf.read(str(path), dtype="float64", always_2d=True)
    except Exception as err:  # noqa: BLE001 - libsndfile raises RuntimeError / LibsndfileError
        raise FitError(f"{path}: cannot read audio ({type(err).__name__}: {' '.join(str(err).split())[:120]})") \
            from None
    x = x[:, 0]
    if x.size == 0 or not np.isfinite(x).all() or np.max(np.abs(x)) == 0.0:
        raise FitError(f"{path}: the recording is silent (no non-zero samples in its first channel)")
    bands_fn = band_t30 if metric == "t30" else band_t20
    times = bands_fn(x, float(fs), LabelsParams(octave_bands_hz=list(BANDS_HZ)), where=str(path))
    bad = [b for b, t in zip(BANDS_HZ, times) if not math.isfinite(t)]
    if bad:
        raise FitError(f"{path}: the {bad[0]:g} Hz band does not decay {_DECAY_DB[metric]} dB above the noise "
                       f"before the recording ends ({x.size / fs:.2f} s): the recording is shorter than the "
                       f"decay or too noisy" + (" (try --metric t20)" if metric == "t30" else ""))
    return Measurement(metric, BANDS_HZ, tuple(float(t) for t in times), str(path))


def read_measurement(path: str | Path, metric: str | None = None) -> Measurement:
    """Measured octave decay times from a YAML, CSV or WAV file.

    * YAML: ``t30: {125: 1.9, 500: 1.7}`` (any bands of 125-4000 Hz) or ``t30: [6 values]``; or ``t20:``.
    * CSV: a header ``band_hz,t30_s`` (or ``t20_s``), one row per band.
    * WAV (any soundfile format: ``.wav``, ``.flac``): a measured room impulse response, first channel;
      its band T30 (``metric`` t30, the default) or T20 as :func:`anavi.acoustics.labels.band_t30`.

    Parameters
    ----------
    path : the file
    metric : for a WAV, ``"t30"`` (default) or ``"t20"``; for a table it must agree with the file's

    Raises
    ------
    FitError
        One line naming the file (and row or field): unreadable, unknown columns or keys, a band that
        is not an octave of 125-4000 Hz, a time not in (0, 60) s, a silent recording, or one that ends
        before its decay.
    """
    path = Path(path)
    if metric is not None and metric not in _METRICS:
        raise FitError(f"--metric must be t30 or t20, got {metric!r}")
    if not path.is_file():
        raise FitError(f"{path}: measurement file not found")
    ext = path.suffix.lower()
    if ext in (".yaml", ".yml"):
        m = _read_yaml(path)
    elif ext == ".csv":
        m = _read_csv(path)
    elif ext in (".wav", ".flac", ".aiff", ".aif", ".ogg"):
        return _read_wav(path, metric or "t30")
    else:
        raise FitError(f"{path}: unsupported measurement file {ext or '(none)'!r}; expected .yaml, .csv or .wav")
    if metric is not None and metric != m.metric:
        raise FitError(f"{path}: the file gives {m.metric} but --metric is {metric}")
    return m


# --------------------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class RoomGeometry:
    """The air volume around a point, measured by rays.

    Attributes
    ----------
    volume_m3 : V = (1/3) * mean of r^3 over directions * 4 pi (exact for a room every point of which
        the source sees), m^3
    area_m2 : S = total area of the faces the rays hit first, m^2
    weights : ``{acoustic id: share of S}``
    escaped : share of the rays that hit nothing (an open room, or a point outside)
    """

    volume_m3: float
    area_m2: float
    weights: dict[int, float]
    escaped: float


def _sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), math.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


def room_geometry(mesh, point, n_rays: int = 20000) -> RoomGeometry:
    """Volume and surface of the room holding ``point`` (3,) m, by ``n_rays`` Embree rays from it."""
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    tm = mesh.to_trimesh()
    dirs = _sphere(n_rays)
    origins = np.tile(np.asarray(point, dtype=np.float64), (n_rays, 1))
    loc, index_ray, index_tri = RayMeshIntersector(tm).intersects_location(origins, dirs, multiple_hits=False)
    hit = np.zeros(n_rays, dtype=bool)
    hit[index_ray] = True
    r = np.zeros(n_rays)
    r[index_ray] = np.linalg.norm(loc - origins[index_ray], axis=1)
    volume = 4.0 * math.pi * float(np.mean(r**3)) / 3.0
    seen = np.unique(index_tri)
    areas = mesh.face_areas()
    ids = mesh.acoustic_ids
    area = float(areas[seen].sum())
    weights = {int(m): float(areas[seen][ids[seen] == m].sum()) / area for m in np.unique(ids[seen])} if area else {}
    return RoomGeometry(volume, area, weights, float(1.0 - hit.mean()))


# ------------------------------------------------------------------------------------------- fit
def scaled_absorption(absorption: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """``1 - (1 - alpha) ** k`` per band: (M, B) absorption, (B,) factors -> (M, B) in [0, 1)."""
    a = np.clip(np.asarray(absorption, dtype=np.float64), 0.0, 1.0 - 1e-9)
    return 1.0 - (1.0 - a) ** np.asarray(factors, dtype=np.float64)[None, :]


def _mean_alpha(absorption_b: np.ndarray, w: np.ndarray, k: float) -> float:
    return float(np.sum(w * (1.0 - (1.0 - np.clip(absorption_b, 0.0, 1.0 - 1e-9)) ** k)))


def _solve_factor(absorption_b: np.ndarray, w: np.ndarray, target_mean: float) -> tuple[float, bool]:
    """k >= 0 with mean alpha(k) = target (bisection in log k); (k, reached)."""
    if _mean_alpha(absorption_b, w, _K_MAX) < target_mean:
        return _K_MAX, False
    lo, hi = -12.0, math.log(_K_MAX)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if _mean_alpha(absorption_b, w, math.exp(mid)) < target_mean:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi)), True


def _eyring_slope(absorption_b: np.ndarray, w: np.ndarray, k: float, h: float = 1e-3) -> float:
    """d ln T / d ln k of Eyring's law at factor ``k`` (about -1 for small absorption)."""
    def log_t(kk: float) -> float:
        return -math.log(-math.log1p(-_mean_alpha(absorption_b, w, kk)))
    return (log_t(k * math.exp(h)) - log_t(k * math.exp(-h))) / (2 * h)


@dataclass
class FitResult:
    """What :func:`fit_absorption` did.

    Attributes
    ----------
    measurement : the :class:`Measurement`
    bands_hz : (N,) the measured bands
    factors : (6,) per database band (1 where not measured)
    before_s, before_se_s : (N,) simulated decay time with the scene's materials, mean and standard error
        of ``calls`` engine calls, s (``nan`` where the decay outlasts the simulated IR)
    after_s, after_se_s : (N,) the same with the fitted coefficients, s
    table : the fitted :class:`~anavi.acoustics.material_assignment.MaterialTable`
    table_before : the scene's table
    history : per engine check ``{"factors": [...], "times_s": [...]}``
    converged : every band within ``tolerance`` at the end
    unreachable : bands whose time the materials cannot reach (the factor hit its bound)
    geometry : the :class:`RoomGeometry` of the source's room
    eyring_start_s : (N,) Eyring's time with the start factors (= the measurement where reachable)
    """

    measurement: Measurement
    bands_hz: tuple[float, ...]
    factors: np.ndarray
    before_s: np.ndarray
    before_se_s: np.ndarray
    after_s: np.ndarray
    after_se_s: np.ndarray
    table: object
    table_before: object
    history: list[dict] = field(default_factory=list)
    converged: bool = False
    unreachable: tuple[float, ...] = ()
    geometry: RoomGeometry | None = None
    eyring_start_s: np.ndarray | None = None

    def rows(self) -> list[dict]:
        """One dict per measured band: measured, before and after (s, and error in %), factor."""
        out = []
        for i, b in enumerate(self.bands_hz):
            j = BANDS_HZ.index(b)
            t = self.measurement.times_s[i]
            out.append({"band_hz": b, "measured_s": t, "before_s": float(self.before_s[i]),
                        "before_error_pct": float(100.0 * (self.before_s[i] / t - 1.0)),
                        "after_s": float(self.after_s[i]), "after_se_s": float(self.after_se_s[i]),
                        "after_error_pct": float(100.0 * (self.after_s[i] / t - 1.0)),
                        "factor": float(self.factors[j])})
        return out


def _simulate_times(backend, mesh, table, source, receiver, calls: int, metric: str, bands: tuple[float, ...],
                    allow_nan: bool = False):
    """Mean and standard error over ``calls`` engine calls of the band decay times (N,), s."""
    irs = backend.simulate(mesh, table, source, [receiver], calls=calls)
    fn = band_t30 if metric == "t30" else band_t20
    params = LabelsParams(octave_bands_hz=list(bands))
    t = np.array([fn(call[0], backend.sample_rate, params) for call in irs])  # (calls, N)
    if allow_nan:
        t = np.where(np.isfinite(t).all(axis=0), t, np.nan)
    elif not np.isfinite(t).all():
        j = int(np.flatnonzero(~np.isfinite(t).all(axis=0))[0])
        raise FitError(f"the simulated IR does not decay {_DECAY_DB[metric]} dB in the {bands[j]:g} Hz band: "
                       "raise rir.rlr.max_ir_length_s (or the room absorbs too little to simulate)")
    se = t.std(axis=0, ddof=1) / math.sqrt(len(t)) if len(t) > 1 else np.zeros(t.shape[1])
    return t.mean(axis=0), se


def fit_absorption(mesh, table, backend, source, receiver, measurement: Measurement, *, calls: int = 4,
                   max_iter: int = 4, tolerance: float = 0.03, geometry: RoomGeometry | None = None,
                   progress=None) -> FitResult:
    """Scale the absorption of every material of ``table`` per octave so that the simulated decay
    (source -> receiver) matches ``measurement`` (see the module docstring).

    Parameters
    ----------
    mesh : SceneMesh of the room
    table : its :class:`~anavi.acoustics.material_assignment.MaterialTable`
    backend : an :class:`~anavi.acoustics.backends.AcousticBackend`
    source, receiver : (3,) positions, m, in the scene's frame
    measurement : measured decay times
    calls : engine calls per check (their spread gives the standard errors)
    max_iter : engine checks after the Eyring start (>= 1)
    tolerance : relative deviation per band at which the fit stops, e.g. 0.03
    geometry : the source's :class:`RoomGeometry` (default: :func:`room_geometry`)
    progress : called with one line per step, or ``None``

    Returns
    -------
    FitResult

    Raises
    ------
    FitError
        No absorption to scale in a measured band, the source's room is open, or the engine's IR does
        not decay far enough.
    """
    if max_iter < 1:
        raise FitError(f"--max-iter must be at least 1, got {max_iter}")
    if not 0.0 < tolerance < 1.0:
        raise FitError(f"--tolerance must be in (0, 1), got {tolerance}")
    say = progress or (lambda _msg: None)
    bands = measurement.bands_hz
    cols = [BANDS_HZ.index(b) for b in bands]
    target = np.asarray(measurement.times_s, dtype=np.float64)
    geo = geometry or room_geometry(mesh, source)
    if geo.escaped > 0.02:
        raise FitError(f"--source: {100 * geo.escaped:.0f} % of the rays from it hit nothing: it is outside the "
                       "room, or the room is not closed")
    rows = [table.row(m) for m in geo.weights]
    w = np.array(list(geo.weights.values()))
    base_abs = np.asarray(table.absorption)
    for j, b in zip(cols, bands):
        if _mean_alpha(base_abs[rows, j], w, 1.0) <= 0.0:
            raise FitError(f"the {b:g} Hz band: every surface the source sees has absorption 0; nothing to scale")

    # before: a band that outlasts the IR is nan (the start comes from Eyring, not from it)
    before, before_se = _simulate_times(backend, mesh, table, source, receiver, calls, measurement.metric, bands,
                                        allow_nan=True)
    say("before: " + ", ".join(f"{b:g} Hz {t:.2f} s" for b, t in zip(bands, before)))
    constant = np.full(len(bands), EYRING_CONSTANT * geo.volume_m3 / geo.area_m2)  # Eyring's 0.161 V / S
    unreachable: set[float] = set()
    cols_a = [base_abs[rows, j] for j in cols]

    def eyring_factors(const: np.ndarray, current: np.ndarray) -> np.ndarray:
        out = current.copy()
        for i, (j, b) in enumerate(zip(cols, bands)):
            k, ok = _solve_factor(cols_a[i], w, 1.0 - math.exp(-const[i] / target[i]))
            out[j] = k
            if not ok:
                unreachable.add(b)
        return out

    def check(f: np.ndarray):
        fitted = table.with_coefficients(absorption=scaled_absorption(base_abs, f))
        t, t_se = _simulate_times(backend, mesh, fitted, source, receiver, calls, measurement.metric, bands)
        history.append({"factors": [float(v) for v in f], "times_s": [float(v) for v in t]})
        say(f"check {len(history)}: " + ", ".join(f"{b:g} Hz {v:.2f} s ({100 * (v / m - 1):+.1f} %)"
                                                  for b, v, m in zip(bands, t, target)))
        return t, t_se

    history: list[dict] = []
    factors = eyring_factors(constant, np.ones(len(BANDS_HZ)))  # 1. the Eyring start
    alpha0 = np.array([_mean_alpha(a, w, factors[j]) for a, j in zip(cols_a, cols)])
    eyring_start = constant / -np.log1p(-alpha0)
    times, se = check(factors)
    best = (factors, times, se)
    jac = None
    x, y = np.log(factors[cols]), np.log(times)
    while len(history) < max_iter and np.any(np.abs(times / target - 1.0) > tolerance):
        if jac is None:  # 2. the engine's own Eyring constant (a Newton step on Eyring's law, calibrated)
            alpha_now = np.array([_mean_alpha(a, w, factors[j]) for a, j in zip(cols_a, cols)])
            new = eyring_factors(times * -np.log1p(-alpha_now), factors)
            jac = np.diag([_eyring_slope(a, w, factors[j]) for a, j in zip(cols_a, cols)])
        else:  # 3. Broyden steps on log T(log k): neighbouring octaves share engine bands
            dx = np.clip(np.linalg.solve(jac.T @ jac + 1e-3 * np.eye(len(bands)), jac.T @ (np.log(target) - y)),
                         -1.0, 1.0)
            new = factors.copy()
            new[cols] = np.clip(np.exp(x + dx), 1e-6, _K_MAX)
        if np.allclose(new, factors):
            break
        factors = new
        times, se = check(factors)
        x_new, y_new = np.log(factors[cols]), np.log(times)
        step = x_new - x
        if step @ step > 0:
            jac = jac + np.outer(y_new - y - jac @ step, step) / (step @ step)
        x, y = x_new, y_new
        if np.max(np.abs(times / target - 1.0)) < np.max(np.abs(best[1] / target - 1.0)):
            best = (factors, times, se)
    factors, times, se = best  # the best verified check
    fitted = table.with_coefficients(absorption=scaled_absorption(base_abs, factors))
    return FitResult(measurement, bands, factors, before, before_se, times, se, fitted, table, history,
                     bool(np.all(np.abs(times / target - 1.0) <= tolerance)), tuple(sorted(unreachable)), geo,
                     eyring_start)
