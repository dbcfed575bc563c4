"""The interface every acoustic simulator backend implements, and the checks they share.

A backend turns a :class:`~anavi.semantics.mesh.SceneMesh`, the scene's
:class:`~anavi.acoustics.material_assignment.MaterialTable`, one source (the robot) and ``K``
listeners into mono room impulse responses (RIRs).  Backends are stateless between calls: each
:meth:`AcousticBackend.simulate` builds a fresh engine scene, so a result depends only on
``(mesh, materials, source, listeners, settings, calls)``.

Errors
------
:class:`AcousticInputError` (a ``ValueError``) is a deterministic bad input: retrying cannot help,
the message names the field.  :class:`SimulationError` (a ``RuntimeError``) is an engine failure
that may be transient; the flow retries it.
"""

from __future__ import annotations

import hashlib
import json
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from anavi.semantics.mesh import SceneMesh

#: Tolerance around the mesh's bounding box for source/listener positions, m.
BBOX_MARGIN_M: float = 0.01

# Directions of the rays of the inside-a-solid test: the 6 axes and 8 diagonals, slightly tilted so
# that no ray runs exactly along an axis-aligned face or edge of a box scene.
_DIRS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    + [[sx, sy, sz] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)],
    dtype=np.float64,
) + np.array([0.0123, 0.0271, 0.0197])
_DIRS /= np.linalg.norm(_DIRS, axis=1, keepdims=True)


class AcousticInputError(ValueError):
    """A deterministic bad input to a backend (one line naming the field); never retried."""


class SimulationError(RuntimeError):
    """The engine failed or returned no/empty/non-finite audio; may be transient (the flow retries)."""


def canonical_hash(data: Any) -> str:
    """SHA-256 (hex, 16 chars) of the canonical JSON of ``data`` (sorted keys, no spaces)."""
    canon = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


class AcousticBackend(ABC):
    """An acoustic simulator behind anavi's interface.

    Attributes
    ----------
    name : str
        ``"rlr"`` or ``"pyroomacoustics"``.
    sample_rate : int
        Sample rate of the returned IRs, Hz.
    engine_seconds : float
        Wall-clock seconds this backend object spent inside the engine's own simulation calls (RLR's
        ``Context.simulate``, pyroomacoustics' ``Room.compute_rir``), summed over its :meth:`simulate`
        calls: what the ``rir`` stage compares its wall time with.
    """

    name: str
    sample_rate: int
    engine_seconds: float = 0.0

    @abstractmethod
    def settings(self) -> dict:
        """Full engine configuration as JSON-able data (stored in the shard metadata)."""

    def settings_hash(self) -> str:
        """SHA-256 (hex, 16 chars) of the canonical JSON of :meth:`settings`."""
        return canonical_hash(self.settings())

    @abstractmethod
    def direct_only(self) -> AcousticBackend:
        """The same engine and settings with only the direct sound simulated (no reflections, rays,
        diffraction or transmission): what :func:`anavi.acoustics.transfer.free_field_ir` measures the
        engine's level convention with."""

    @abstractmethod
    def simulate(
        self,
        mesh: SceneMesh,
        materials,
        source_xyz: np.ndarray,
        listeners_xyz: np.ndarray,
        calls: int = 1,
    ) -> list[list[np.ndarray]]:
        """Room impulse responses from one source to ``K`` listeners.

        Parameters
        ----------
        mesh : SceneMesh
            The scene, m, Z up, face normals into the air.
        materials : MaterialTable
            Acoustic coefficients of every material id used by ``mesh``.
        source_xyz : (3,) float, m
            The source (robot) position.
        listeners_xyz : (K, 3) float, m
            Listener positions (omnidirectional, mono).
        calls : int
            Number of IR realisations per listener (for averaging the engine's random error).

        Returns
        -------
        list of ``calls`` lists of ``K`` 1-D float32 arrays
            ``irs[c][k]`` is realisation ``c`` of the IR at listener ``k``, at :attr:`sample_rate`
            (lengths may differ).

        Raises
        ------
        AcousticInputError
            Bad positions, materials or settings.
        SimulationError
            The engine failed or returned no/empty/non-finite audio.
        """


# --------------------------------------------------------------------------- shared checks
def check_calls(calls: int) -> int:
    """``calls`` as a positive int, or :class:`AcousticInputError`."""
    if isinstance(calls, bool) or int(calls) != calls or int(calls) < 1:
        raise AcousticInputError(f"simulate: calls must be a positive integer, got {calls!r}")
    return int(calls)


def as_points(source_xyz, listeners_xyz) -> tuple[np.ndarray, np.ndarray]:
    """Validate shapes and finiteness: returns the source ``(3,)`` and listeners ``(K, 3)``, float64."""
    src = np.asarray(source_xyz, dtype=np.float64)
    lis = np.asarray(listeners_xyz, dtype=np.float64)
    if src.shape != (3,):
        raise AcousticInputError(f"source_xyz: expected shape (3,), got {src.shape}")
    if lis.ndim == 1 and lis.shape == (3,):
        lis = lis[None]
    if lis.ndim != 2 or lis.shape[1] != 3 or len(lis) == 0:
        raise AcousticInputError(f"listeners_xyz: expected shape (K, 3) with K >= 1, got {lis.shape}")
    if not np.isfinite(src).all():
        raise AcousticInputError(f"source_xyz: non-finite coordinates {src.tolist()}")
    bad = ~np.isfinite(lis).all(axis=1)
    if bad.any():
        raise AcousticInputError(f"listeners_xyz[{int(np.flatnonzero(bad)[0])}]: non-finite coordinates")
    return src, lis


def inside_solid(mesh: SceneMesh, points: np.ndarray) -> np.ndarray:
    """Which points lie inside a closed solid of the scene (a wall slab, a furniture box).

    Casts 14 rays per point with Embree and looks at the first face each ray hits: faces face the
    air, so a ray that starts inside a solid meets the *back* of a face first.  A point is inside a
    solid when more than half of its rays that hit anything hit a back face; rays that escape
    (open scenes, doorways to the outside) do not vote.  Robust to open furniture shells and to
    scenes that are not watertight; a point in a gap of a non-closed solid counts as air.

    Parameters
    ----------
    mesh : SceneMesh
    points : (N, 3) float, m

    Returns
    -------
    (N,) bool
    """
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros(0, bool)
    tm = mesh.to_trimesh()
    rays = RayMeshIntersector(tm)
    origins = np.repeat(pts, len(_DIRS), axis=0)
    dirs = np.tile(_DIRS, (len(pts), 1))
    tri = rays.intersects_first(origins, dirs)
    hit = tri >= 0
    normals = mesh.face_normals()
    back = np.zeros(len(tri), bool)
    back[hit] = np.einsum("ij,ij->i", normals[tri[hit]], dirs[hit]) > 0
    n_hit = hit.reshape(len(pts), -1).sum(axis=1)
    n_back = back.reshape(len(pts), -1).sum(axis=1)
    return n_back * 2 > np.maximum(n_hit, 1)


def check_positions(mesh: SceneMesh, source_xyz, listeners_xyz,
                    margin_m: float = BBOX_MARGIN_M) -> tuple[np.ndarray, np.ndarray]:
    """Validate a source and listeners against the scene.

    Parameters
    ----------
    mesh : SceneMesh
    source_xyz : (3,) float, m
    listeners_xyz : (K, 3) float, m
    margin_m : float
        Tolerance around the mesh's bounding box, m.

    Returns
    -------
    source : (3,) float64, m
    listeners : (K, 3) float64, m

    Raises
    ------
    AcousticInputError
        A point that is not finite, lies outside the mesh's bounding box (beyond ``margin_m``) or
        inside a closed solid (see :func:`inside_solid`); the message names the point.
    """
    src, lis = as_points(source_xyz, listeners_xyz)
    lo, hi = mesh.bounds
    names = ["source_xyz"] + [f"listeners_xyz[{k}]" for k in range(len(lis))]
    pts = np.vstack([src[None], lis])
    out = ((pts < lo - margin_m) | (pts > hi + margin_m)).any(axis=1)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise AcousticInputError(
            f"{names[i]}: {np.round(pts[i], 3).tolist()} lies outside the mesh bounds "
            f"{np.round(lo, 3).tolist()}..{np.round(hi, 3).tolist()} (margin {margin_m} m)")
    inside = inside_solid(mesh, pts)
    if inside.any():
        i = int(np.flatnonzero(inside)[0])
        raise AcousticInputError(f"{names[i]}: {np.round(pts[i], 3).tolist()} lies inside a solid of the mesh "
                                 "(a wall, floor, ceiling or furniture)")
    return src, lis


def check_ir(ir: np.ndarray, where: str) -> np.ndarray:
    """An engine's IR as float32 1-D; :class:`SimulationError` if it is empty or not finite."""
    x = np.asarray(ir, dtype=np.float32).ravel()
    if x.size == 0:
        raise SimulationError(f"{where}: the engine returned an empty impulse response")
    if not np.isfinite(x).all():
        raise SimulationError(f"{where}: the engine returned non-finite samples "
                              f"({int((~np.isfinite(x)).sum())} of {x.size})")
    return x
