"""Ground-truth acoustic maps from the simulator: one engine context per map, by reciprocity.

For an omnidirectional source and receiver the impulse response from A to B equals the one from B
to A (acoustic reciprocity), so a whole map needs a single engine context with ``K`` receivers:

* ``fixed_listener`` (listener at the anchor, robot at every cell): the engine's source stands at the
  *listener* and its receivers at the robot's noise source above every cell;
* ``fixed_robot`` (robot at the anchor, listener at every cell): the source is the robot, the
  receivers the listeners above every cell.

The RLR engine's cost grows with the receivers (about 0.1 s per receiver at 1,000 rays on 3-12k
triangles, 2-core Xeon), not with the number of maps a source serves.  Reciprocity holds to the
engine's random error (mean |difference| ~0.9 dB over 3-call means; at 1,000 rays one call has ~1.1 dB sd:
docs/acoustics-facts.md, "The engine's randomness and reciprocity"), checked by :func:`simulate_pairs` on a few cells per scene in the ``maps`` stage.

Labels are the ``labels`` stage's exactly: each IR goes through the ``rir`` table's storage codec
(trim at ``rir.trim_floor_db`` re its peak, 16-bit PCM) and :func:`anavi.acoustics.labels.max_db`
with the same :class:`~anavi.config.LabelsParams`; ``calls`` > 1 averages the labels of successive
engine calls in dB, as the labels stage averages calls.
"""

from __future__ import annotations

import warnings

import numpy as np

from anavi.acoustics.ir import IRError
from anavi.acoustics.ir_codec import decode_ir, encode_ir
from anavi.acoustics.labels import max_db
from anavi.acoustics.transfer import octave_gains_db
from anavi.config import LabelsParams, RirParams
from anavi.maps.levelmap import KINDS, LevelMap, MapError

__all__ = ["ir_label_db", "map_rir_params", "simulate_map", "simulate_pairs"]


def map_rir_params(rir: RirParams, indirect_ray_count: int | None) -> RirParams:
    """The ``rir`` block with the maps' ray count for the ``rlr`` engine (everything else unchanged)."""
    if indirect_ray_count is None:
        return rir
    return rir.model_copy(update={"rlr": rir.rlr.model_copy(update={"indirect_ray_count": int(indirect_ray_count)})})


def ir_label_db(ir: np.ndarray, labels: LabelsParams | None = None, trim_floor_db: float = -90.0,
                where: str = "ir") -> float:
    """The ``labels`` stage's ``max_db`` of a simulated IR (after the ``rir`` storage codec), dB.

    Returns NaN for an IR that cannot be labelled (silent or all zeros).
    """
    ir = np.asarray(ir, dtype=np.float64)
    pcm, scale = encode_ir(ir, trim_floor_db)
    try:
        return max_db(decode_ir(pcm, scale, len(ir)), labels, where=where)
    except IRError:
        return float("nan")


def _labels(irs: list[list[np.ndarray]], labels, trim_floor_db, where) -> np.ndarray:
    per_call = np.array([[ir_label_db(ir, labels, trim_floor_db, f"{where} call {c} receiver {k}")
                          for k, ir in enumerate(call)] for c, call in enumerate(irs)])
    ok = np.isfinite(per_call)
    n = ok.sum(axis=0)
    total = np.where(ok, per_call, 0.0).sum(axis=0)
    return np.where(n > 0, total / np.maximum(n, 1), np.nan)  # mean over the calls that gave a label


def _gains(irs: list[list[np.ndarray]], fs: float, reference_energy: np.ndarray, bands_hz, trim_floor_db
           ) -> np.ndarray:
    """(K, B) octave gains re free field at 1 m of each receiver, the mean over calls (dB; after the IR codec)."""
    per_call = []
    for call in irs:
        rows = []
        for ir in call:
            ir = np.asarray(ir, dtype=np.float64)
            pcm, scale = encode_ir(ir, trim_floor_db)
            x = decode_ir(pcm, scale, len(ir))
            rows.append(octave_gains_db(x, fs, reference_energy, bands_hz) if np.any(x) else
                        np.full(len(bands_hz), np.nan))
        per_call.append(rows)
    g = np.asarray(per_call, dtype=np.float64)  # (calls, K, B); NaN rows: silent IRs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a receiver silent in every call stays NaN
        return np.nanmean(g, axis=0)


def simulate_map(backend, mesh, materials, scene_id: str, kind: str, anchor_xyz: np.ndarray,
                 cells_ij: np.ndarray, cells_xyz: np.ndarray, *, labels: LabelsParams | None = None,
                 trim_floor_db: float = -90.0, calls: int = 1, split: str = "test", map_id: str = "",
                 anchor_ij: tuple[int, int] | None = None, judge_calls: int = 0,
                 reference_energy: np.ndarray | None = None) -> LevelMap:
    """The simulator's map of one anchor: one engine context, the anchor as source, every cell a receiver.

    Parameters
    ----------
    backend : AcousticBackend (``anavi.acoustics.backends.make_backend``)
    mesh : SceneMesh of the scene (m, normals into the air)
    materials : its MaterialTable (as the ``rir`` stage assigns it)
    scene_id : str
    kind : ``"fixed_listener"`` (anchor = listener, cells = robot noise sources) or ``"fixed_robot"``
        (anchor = robot noise source, cells = listeners)
    anchor_xyz : (3,) float, m
    cells_ij : (K, 2) int, grid cells of the receivers
    cells_xyz : (K, 3) float, m, the receivers
    labels : LabelsParams of the ``labels`` stage
    trim_floor_db : ``rir.trim_floor_db``, dB re the IR's peak
    calls : engine calls averaged per cell (label noise ~ 1/sqrt(calls))
    split, map_id, anchor_ij : recorded in the map
    judge_calls : further engine calls on the same context, averaged into ``judge_db``: an independent
        realisation of the map (successive calls draw other rays) that judges plans made on ``max_db``
    reference_energy : (B,) band energies of the engine's free-field IR at 1 m in ``labels.gain_bands_hz``
        (``anavi.stages.rir.free_field_ir``); with it the map also holds ``gains_db`` (K, B) (and
        ``judge_gains_db``): the octave transfer gains the listener's dB(A) is computed from

    Returns
    -------
    LevelMap with ``source="simulator"``; ``max_db`` (K,) dB (NaN for a silent IR), the mean of the first
    ``calls`` calls; ``judge_db`` the mean of the next ``judge_calls`` (None when 0); ``meta`` holds the
    engine, its settings hash, ``calls``, ``judge_calls``, ``n_receivers`` and ``n_silent``.

    Raises
    ------
    MapError
        Bad ``kind`` or shapes.
    AcousticInputError
        A position outside the mesh or inside a solid (from the backend).
    """
    if kind not in KINDS:
        raise MapError(f"simulate_map {scene_id}: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    cells_xyz = np.asarray(cells_xyz, dtype=np.float64).reshape(-1, 3)
    if len(cells_xyz) == 0:
        raise MapError(f"simulate_map {scene_id}: no cells")
    irs = backend.simulate(mesh, materials, np.asarray(anchor_xyz, dtype=np.float64), cells_xyz,
                           calls=calls + judge_calls)
    where = f"{scene_id} {map_id or kind}"
    db = _labels(irs[:calls], labels, trim_floor_db, where)
    judge = _labels(irs[calls:], labels, trim_floor_db, f"{where} (judge)") if judge_calls else None
    meta = {"engine": backend.name, "engine_settings_hash": backend.settings_hash(), "calls": int(calls),
            "judge_calls": int(judge_calls), "n_receivers": len(cells_xyz), "n_silent": int(np.isnan(db).sum())}
    gains = judge_gains = None
    if reference_energy is not None:
        bands = (labels or LabelsParams()).gain_bands_hz
        gains = _gains(irs[:calls], backend.sample_rate, reference_energy, bands, trim_floor_db)
        judge_gains = _gains(irs[calls:], backend.sample_rate, reference_energy, bands, trim_floor_db) \
            if judge_calls else None
        meta["gain_bands_hz"] = [float(b) for b in bands]
    return LevelMap(scene_id, kind, anchor_xyz, np.asarray(cells_ij, dtype=np.int64).reshape(-1, 2), cells_xyz, db,
                    "simulator", split, map_id, anchor_ij, meta, judge, gains, judge_gains)


def simulate_pairs(backend, mesh, materials, robots_xyz: np.ndarray, listeners_xyz: np.ndarray, *,
                   labels: LabelsParams | None = None, trim_floor_db: float = -90.0, calls: int = 1) -> np.ndarray:
    """Labels of (robot, listener) pairs in the forward direction: one context per robot, source at the robot.

    Parameters
    ----------
    robots_xyz, listeners_xyz : (N, 3) float, m

    Returns
    -------
    (N,) float64, dB (NaN for a silent IR)
    """
    robots = np.asarray(robots_xyz, dtype=np.float64).reshape(-1, 3)
    lis = np.asarray(listeners_xyz, dtype=np.float64).reshape(-1, 3)
    if robots.shape != lis.shape:
        raise MapError(f"simulate_pairs: {len(robots)} robots but {len(lis)} listeners")
    out = np.empty(len(robots))
    for k, (r, li) in enumerate(zip(robots, lis)):
        irs = backend.simulate(mesh, materials, r, li[None], calls=calls)
        out[k] = _labels(irs, labels, trim_floor_db, f"pair {k}")[0]
    return out
