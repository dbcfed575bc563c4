"""pyroomacoustics (MIT licence) as an anavi backend: image sources + ray tracing on the scene mesh.

The same :class:`~anavi.semantics.mesh.SceneMesh` and materials as the RLR backend are turned into a
polygon ``pra.Room``:

* Coplanar neighbouring triangles of one material (trimesh facets) become one polygon wall when
  their outline is a single loop and passes pyroomacoustics' float32 planarity test; other
  triangles stay triangle walls.  Fewer walls matter: the
  image source model costs ~``walls ** max_order``.
* pyroomacoustics wants wall normals facing *out of* the air volume, the opposite of anavi/RLR,
  so every outline is reversed.
* Each wall carries its material's per-band energy absorption and scattering (the database's 6
  octave bands, resampled by pyroomacoustics to its own bands; above 4 kHz the 4 kHz value holds).
* pyroomacoustics' own inside-the-room test (ray parity against all walls) rejects points in rooms
  built from solid slabs, so it is replaced by anavi's check (:func:`~.base.check_positions`), and
  the room volume (used only for the density of the ray tracer's Poisson reflection sequence) is
  the scene's air volume estimated from the mesh (see :func:`air_volume`).
* pyroomacoustics' 10 Hz high-pass on the RIR is switched off (``rir_hpf_enable`` false): RLR does
  not filter, and the paper's label is often decided by the lowest bins.

What it cannot model (documented limitations)
---------------------------------------------
* No transmission through walls: ``MaterialTable.transmission`` is ignored; behind-wall levels come
  only through openings.  No diffraction either.
* Polygon rooms with many walls are slow: measured (2-core Xeon, shared) 0.74 s per RIR in a 6 x 5 x 3 m
  slab room (36 walls) and 1.46 s per RIR in a 4-room flat (240 triangles -> 120 walls), default
  params (max_order 3, 10,000 rays), a few listeners per source; ray tracing dominates and is shared
  by the listeners of one source.  Thousands of walls get proportionally slower.
* pyroomacoustics 0.10 ISM visibility in non-convex rooms can leak a faint path (~33 dB) into a
  sealed room at max_order 3.
* Levels follow pyroomacoustics' convention: direct sound amplitude ``1 / r`` (RLR with
  ``global_volume`` 0.25 gives ~``1 / (4 pi r)``, 20 log10(4 pi) = 22 dB less).  Measured label offset
  pyroomacoustics - RLR: +23.6 dB in a 6 x 5 x 3 m room (4 listeners), +22 to +27 dB in the 4-room
  flat (``the raycount section of benchmarks/RESULTS.md``); an earlier setup gave ~+10 dB (docs/acoustics-facts.md).  Compare
  backends through differences, never absolute levels.

Reproducibility
---------------
pyroomacoustics' ray tracer and its Poisson tail use package-wide random generators.  Before each
simulation the backend seeds them (``pra.random.seed``) from a hash of the inputs (mesh, materials,
positions, settings, call index), under a process-wide lock: results are reproducible for fixed
inputs, and ``calls`` > 1 gives distinct realisations.  The lock serialises pyroomacoustics
simulations within one process (use processes, not threads, to run several at once); other code
that uses ``pra.random`` in the same process concurrently would break reproducibility.
"""

from __future__ import annotations

import hashlib
import threading
import time
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from anavi.acoustics.backends.base import (
    AcousticBackend,
    SimulationError,
    canonical_hash,
    check_calls,
    check_ir,
    check_positions,
)
from anavi.config import PyroomacousticsParams, block_dict
from anavi.semantics.mesh import SceneMesh

_LOCK = threading.Lock()
_LIBROOM_EPS = 1e-5  # libroom's planarity tolerance (m), libroom.cpp


def _pra_version() -> str:
    try:
        return version("pyroomacoustics")
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"


def air_volume(mesh: SceneMesh) -> float:
    """Estimated air volume of the scene, m^3.

    With normals facing the air, the signed volume ``V`` of the mesh is the solids' volume minus
    the enclosed air of inverted shells.  ``V < 0`` (an inverted room shell, possibly with
    furniture) gives ``-V``; otherwise (rooms built from solid slabs) the air is the bounding box
    minus the solids.  Never below 1 % of the bounding box.
    """
    tri = mesh.vertices[mesh.faces]
    signed = float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)
    lo, hi = mesh.bounds
    box = float(np.prod(np.maximum(hi - lo, 1e-3)))
    vol = -signed if signed < 0 else box - signed
    return max(vol, 0.01 * box)


def _outline(faces: np.ndarray) -> list[int] | None:
    """The single boundary loop of a patch of triangles (CCW like the faces), or None."""
    directed = {(int(a), int(b)) for f in faces for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}
    boundary = sorted((a, b) for a, b in directed if (b, a) not in directed)
    nxt: dict[int, int] = {}
    for a, b in boundary:
        if a in nxt:
            return None  # a vertex where the outline touches itself
        nxt[a] = b
    if not boundary:
        return None
    start = boundary[0][0]
    loop = [start]
    while True:
        v = nxt.get(loop[-1])
        if v is None:
            return None
        if v == start:
            break
        loop.append(v)
        if len(loop) > len(boundary):
            return None
    return loop if len(loop) == len(boundary) else None


def _planar(corners: np.ndarray) -> bool:
    """Whether pyroomacoustics will accept ``corners`` as one wall (its float32 SVD test, with margin)."""
    pts = corners.astype(np.float32)
    s = np.linalg.svd((pts - pts[0]).T.astype(np.float64), compute_uv=False)
    return bool(s[-1] < 0.5 * _LIBROOM_EPS)


def wall_polygons(mesh: SceneMesh) -> list[tuple[np.ndarray, int]]:
    """Planar polygons of the mesh, each with one acoustic material id (``SceneMesh.acoustic_ids``).

    Returns
    -------
    list of ((N, 3) float64 corners in anavi's winding (CCW seen from the air), m; material id)
    """
    import trimesh

    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False, validate=False)
    tm.merge_vertices(merge_tex=True, merge_norm=True)
    verts, faces = np.asarray(tm.vertices), np.asarray(tm.faces)
    areas = mesh.face_areas()
    used = np.zeros(len(faces), bool)
    used[areas <= 1e-12] = True  # degenerate faces make no walls
    polys: list[tuple[np.ndarray, int]] = []
    acoustic = mesh.acoustic_ids
    for facet in tm.facets:
        for mid in np.unique(acoustic[facet]):
            group = facet[(acoustic[facet] == mid) & ~used[facet]]
            if len(group) < 2:
                continue
            loop = _outline(faces[group])
            if loop is None or len(loop) < 3 or not _planar(verts[loop]):
                continue
            polys.append((verts[loop], int(mid)))
            used[group] = True
    for i in np.flatnonzero(~used):
        polys.append((mesh.vertices[mesh.faces[i]], int(acoustic[i])))
    return polys


@contextmanager
def _pra_patched():
    """pyroomacoustics' global switches for one simulation (call under ``_LOCK``), restored after.

    * ``rir_hpf_enable`` false (no 10 Hz high-pass).
    * ``compute_ism_rir`` returns silence for a listener that sees no image source at all (e.g.
      behind a closed wall with a low ``max_order``); pyroomacoustics 0.10 raises on an empty array.
    """
    import pyroomacoustics as pra
    import pyroomacoustics.room as pra_room

    original = pra_room.compute_ism_rir
    old_hpf = pra.constants.get("rir_hpf_enable")

    def ism_or_silence(src, mic, mic_dir, src_directions, is_visible, fdl, *args, **kwargs):
        if not np.any(is_visible):
            return np.zeros(fdl // 2 + 1, dtype=np.float32)
        return original(src, mic, mic_dir, src_directions, is_visible, fdl, *args, **kwargs)

    pra.constants.set("rir_hpf_enable", False)
    pra_room.compute_ism_rir = ism_or_silence
    try:
        yield
    finally:
        pra_room.compute_ism_rir = original
        pra.constants.set("rir_hpf_enable", old_hpf)


def _mesh_digest(mesh: SceneMesh) -> str:
    h = hashlib.sha256()
    for arr in (mesh.vertices, mesh.faces, mesh.acoustic_ids.astype(np.int16)):  # = material_id without surfaces
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()[:16]


class PyroomacousticsBackend(AcousticBackend):
    """pyroomacoustics image sources (``max_order``) + ray tracing, on the scene's polygons.

    Parameters
    ----------
    params : PyroomacousticsParams
    """

    name = "pyroomacoustics"

    def __init__(self, params: PyroomacousticsParams | None = None):
        self.params = PyroomacousticsParams() if params is None else params
        self.sample_rate = int(self.params.sample_rate)

    def direct_only(self) -> PyroomacousticsBackend:
        """This engine with the direct path only (``max_order`` 0, no ray tracing; air absorption as set)."""
        return PyroomacousticsBackend(self.params.model_copy(update={"max_order": 0, "ray_tracing": False}))

    def settings(self) -> dict:
        """The backend's full configuration (params block, pyroomacoustics version and constants)."""
        import pyroomacoustics as pra

        return {
            "backend": self.name,
            "engine": f"pyroomacoustics {_pra_version()}",
            "params": block_dict(self.params),
            "constants": {
                "c": float(pra.constants.get("c")),
                "frac_delay_length": int(pra.constants.get("frac_delay_length")),
                "octave_bands_base_freq": float(pra.constants.get("octave_bands_base_freq")),
                "octave_bands_n_fft": int(pra.constants.get("octave_bands_n_fft")),
                "rir_hpf_enable": False,
            },
            "hist_bin_size_s": 0.004,
            "walls": "trimesh facets merged per material, outlines reversed (normals out of the air)",
            "transmission": "not modelled",
            "seeding": "pra.random.seed from sha256(mesh, materials, positions, settings, call)",
        }

    # ------------------------------------------------------------------ room
    def _build_room(self, mesh: SceneMesh, materials):
        import pyroomacoustics as pra

        fs = self.sample_rate
        bank = pra.acoustics.AntoniOctaveFilterBank(
            fs=fs, n_fft=pra.constants.get("octave_bands_n_fft"),
            base_frequency=pra.constants.get("octave_bands_base_freq"))
        centres = [float(f) for f in materials.bands_hz]
        coeffs = {}
        for i, mid in enumerate(materials.material_ids):
            m = pra.Material(
                energy_absorption={"coeffs": materials.absorption[i].tolist(), "center_freqs": centres},
                scattering={"coeffs": materials.scattering[i].tolist(), "center_freqs": centres},
            )
            m.resample(bank)
            coeffs[int(mid)] = (np.clip(m.absorption_coeffs, 0.0, 1.0), np.clip(m.scattering_coeffs, 0.0, 1.0))
        walls = []
        for corners, mid in wall_polygons(mesh):
            absorption, scattering = coeffs[mid]
            pts = np.ascontiguousarray(corners[::-1].T, dtype=np.float32)  # reversed: normal out of the air
            try:
                walls.append(pra.wall_factory(pts, absorption, scattering))
            except RuntimeError as err:
                raise SimulationError(f"pyroomacoustics: cannot make a wall of {len(corners)} corners "
                                      f"({err})") from err
        p = self.params

        class _MeshRoom(pra.Room):
            def get_volume(self_inner):
                return volume

            def is_inside(self_inner, pos, include_borders=True):
                return True  # positions are checked against the mesh by anavi

        volume = air_volume(mesh)
        room = _MeshRoom(walls, fs=fs, max_order=int(p.max_order), air_absorption=bool(p.air_absorption),
                         ray_tracing=bool(p.ray_tracing))
        if p.ray_tracing:
            room.set_ray_tracing(n_rays=int(p.n_rays), receiver_radius=float(p.receiver_radius_m),
                                 energy_thres=float(p.energy_thres), time_thres=float(p.time_thres_s))
        return room

    def simulate(self, mesh: SceneMesh, materials, source_xyz, listeners_xyz, calls: int = 1):
        """IRs from pyroomacoustics; see :meth:`AcousticBackend.simulate`.

        Without ray tracing the ``calls`` realisations are identical (the image source model is
        deterministic).
        """
        import pyroomacoustics as pra

        calls = check_calls(calls)
        materials.check_covers(mesh)
        src, lis = check_positions(mesh, source_xyz, listeners_xyz)
        base_seed = canonical_hash([_mesh_digest(mesh), materials.hash(), src.tolist(), lis.tolist(),
                                    self.settings_hash()])
        room = self._build_room(mesh, materials)
        room.add_source(src)
        room.add_microphone_array(np.ascontiguousarray(lis.T))
        out = []
        with _LOCK, _pra_patched():
            for c in range(calls):
                seed = int(canonical_hash([base_seed, c]), 16)
                pra.random.seed(numpy=seed, libroom=seed)
                if c > 0:
                    room.simulator_state["rt_done"] = False
                    room.simulator_state["rir_done"] = False
                try:
                    t0 = time.perf_counter()
                    room.compute_rir()
                    self.engine_seconds += time.perf_counter() - t0
                except Exception as err:
                    raise SimulationError(f"pyroomacoustics: compute_rir call {c} failed "
                                          f"({type(err).__name__}: {err})") from err
                out.append([check_ir(room.rir[k][0], f"pyroomacoustics: call {c}, listener {k}")
                            for k in range(len(lis))])
        return out
