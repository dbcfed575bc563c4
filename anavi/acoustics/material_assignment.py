"""The acoustic materials a scene actually uses, optionally randomised per scene.

A :class:`MaterialTable` holds, for every material id of a mesh (index into
:data:`anavi.acoustics.materials.MATERIAL_NAMES`), its absorption, scattering and transmission
coefficients in the database's 6 octave bands (125-4000 Hz).  By default they are the database's
values; :func:`assign_materials` can randomise them per scene as SoundSpaces 2.0 does for domain
randomisation: a random choice of material among the category's candidates, plus Gaussian noise on
the coefficients.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from anavi.acoustics.backends.base import AcousticInputError, canonical_hash
from anavi.acoustics.materials import (
    BANDS_HZ,
    MATERIAL_NAMES,
    MaterialError,
    candidates,
    material,
    material_id,
)
from anavi.config import MaterialRandomisation
from anavi.scenes.categories import MPCAT40
from anavi.scenes.mesh import SceneMesh

_COEFFS = ("absorption", "scattering", "transmission")


@dataclass(frozen=True)
class MaterialTable:
    """Per-scene acoustic coefficients of the materials a mesh uses.

    Attributes
    ----------
    material_ids : (M,) int, distinct indices into ``MATERIAL_NAMES``
    absorption : (M, B) float in [0, 1], energy absorption per band
    scattering : (M, B) float in [0, 1], scattered fraction of reflected energy per band
    transmission : (M, B) float in [0, 1], transmitted energy fraction per band
    bands_hz : (B,) float, band centre frequencies, Hz (the database's, 125-4000 Hz)

    Raises
    ------
    AcousticInputError
        On construction, if shapes disagree, ids repeat or lie outside ``MATERIAL_NAMES``, or a
        coefficient is not finite or outside [0, 1] (the message names material, field and band).
    """

    material_ids: np.ndarray
    absorption: np.ndarray
    scattering: np.ndarray
    transmission: np.ndarray
    bands_hz: tuple[float, ...] = BANDS_HZ

    def __post_init__(self) -> None:
        ids = np.asarray(self.material_ids, dtype=np.int64).ravel()
        object.__setattr__(self, "material_ids", ids)
        object.__setattr__(self, "bands_hz", tuple(float(b) for b in self.bands_hz))
        n, b = len(ids), len(self.bands_hz)
        if len(np.unique(ids)) != n:
            raise AcousticInputError("MaterialTable.material_ids: ids must be distinct")
        if n and (ids.min() < 0 or ids.max() >= len(MATERIAL_NAMES)):
            raise AcousticInputError(f"MaterialTable.material_ids: ids outside [0, {len(MATERIAL_NAMES)})")
        for key in _COEFFS:
            arr = np.asarray(getattr(self, key), dtype=np.float64)
            if arr.shape != (n, b):
                raise AcousticInputError(f"MaterialTable.{key}: expected shape ({n}, {b}), got {arr.shape}")
            bad = ~np.isfinite(arr) | (arr < 0.0) | (arr > 1.0)
            if bad.any():
                i, j = (int(v) for v in np.argwhere(bad)[0])
                raise AcousticInputError(
                    f"MaterialTable.{key}: material {self.name_of_row(i, ids)!r} band {self.bands_hz[j]:g} Hz "
                    f"= {arr[i, j]} outside [0, 1]")
            arr.flags.writeable = False
            object.__setattr__(self, key, arr)

    @staticmethod
    def name_of_row(i: int, ids: np.ndarray) -> str:
        return MATERIAL_NAMES[int(ids[i])] if 0 <= ids[i] < len(MATERIAL_NAMES) else f"#{int(ids[i])}"

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_database(cls, material_ids=None) -> MaterialTable:
        """The database's coefficients for ``material_ids`` (default: every material)."""
        ids = np.arange(len(MATERIAL_NAMES)) if material_ids is None else np.unique(np.asarray(material_ids))
        mats = [material(MATERIAL_NAMES[int(i)]) for i in ids]
        return cls(ids, *(np.array([getattr(m, k) for m in mats], dtype=np.float64).reshape(len(ids), -1)
                          for k in _COEFFS))

    @classmethod
    def for_mesh(cls, mesh: SceneMesh) -> MaterialTable:
        """The database's coefficients of the materials ``mesh`` uses."""
        return cls.from_database(np.unique(mesh.material_id))

    @classmethod
    def uniform(cls, material_ids, absorption: float, scattering: float = 0.1,
                transmission: float = 0.0) -> MaterialTable:
        """Frequency-flat, identical coefficients for every id (for tests and closed-form checks)."""
        ids = np.unique(np.asarray(material_ids))
        shape = (len(ids), len(BANDS_HZ))
        return cls(ids, np.full(shape, absorption, float), np.full(shape, scattering, float),
                   np.full(shape, transmission, float))

    # ---------------------------------------------------------------- access
    @property
    def names(self) -> tuple[str, ...]:
        """(M,) material names."""
        return tuple(MATERIAL_NAMES[int(i)] for i in self.material_ids)

    def row(self, mat_id: int) -> int:
        """Row of material id ``mat_id``; :class:`AcousticInputError` if the table lacks it."""
        hits = np.flatnonzero(self.material_ids == int(mat_id))
        if len(hits) == 0:
            name = MATERIAL_NAMES[mat_id] if 0 <= mat_id < len(MATERIAL_NAMES) else f"#{mat_id}"
            raise AcousticInputError(f"materials: the mesh uses material {name!r} (id {mat_id}) "
                                     "that the MaterialTable does not define")
        return int(hits[0])

    def check_covers(self, mesh: SceneMesh) -> None:
        """:class:`AcousticInputError` unless every material id of ``mesh`` is in the table."""
        for mid in np.unique(mesh.material_id):
            self.row(int(mid))

    def to_dict(self) -> dict:
        """JSON-able content (names, bands and coefficient lists), for metadata."""
        return {
            "bands_hz": list(self.bands_hz),
            "materials": [
                {"id": int(mid), "name": MATERIAL_NAMES[int(mid)],
                 **{k: [float(v) for v in getattr(self, k)[i]] for k in _COEFFS}}
                for i, mid in enumerate(self.material_ids)
            ],
        }

    def hash(self) -> str:
        """SHA-256 (hex, 16 chars) of :meth:`to_dict`'s canonical JSON: a cache key."""
        return canonical_hash(self.to_dict())


def assign_materials(
    mesh: SceneMesh,
    params: MaterialRandomisation,
    scene_seed: int,
    allow_default_material: bool = True,
) -> tuple[SceneMesh, MaterialTable]:
    """The materials of one scene, randomised per scene when ``params.enabled``.

    Without randomisation the mesh is returned unchanged with the database's coefficients.  With it
    (SoundSpaces-style domain randomisation):

    1. ``choose_among_candidates``: every group of faces sharing a (category, material) pair gets
       a material drawn uniformly from ``candidates(category)``.  Groups, not whole categories, so
       that rooms whose walls differ keep differing; a mesh with one material per category is
       randomised per category.
    2. ``coefficient_noise_std`` > 0: Gaussian noise of that std is added to every band of the
       absorption and scattering of every material used, clipped to [0, 1].  Transmission
       coefficients (1e-7 .. 1e-2) are left unchanged: additive noise of 0.05 would make walls
       orders of magnitude more transparent.

    The draw depends only on ``(params.seed, scene_seed)`` and the mesh's groups.

    Parameters
    ----------
    mesh : SceneMesh
    params : MaterialRandomisation
    scene_seed : int
        Per-scene seed (e.g. derived from the scene id).
    allow_default_material : bool
        When a category has no candidate materials: keep the face's current material (True) or
        raise (False).

    Returns
    -------
    mesh : SceneMesh
        With possibly new ``material_id`` per face (same geometry and categories).
    table : MaterialTable
        Coefficients of every material id the returned mesh uses.

    Raises
    ------
    AcousticInputError
        A category without candidates and ``allow_default_material`` false.
    """
    if not params.enabled:
        return mesh, MaterialTable.for_mesh(mesh)
    rng = np.random.default_rng([int(params.seed), int(scene_seed) & 0xFFFFFFFFFFFFFFFF])
    new_ids = mesh.material_id.copy()
    if params.choose_among_candidates:
        pairs = np.unique(np.stack([mesh.category_id, mesh.material_id], axis=1), axis=0)
        for cat, mat in pairs:  # sorted: the draw order is deterministic
            name = MPCAT40[int(cat)]
            try:
                options = candidates(name)
            except MaterialError:
                if not allow_default_material:
                    raise AcousticInputError(
                        f"materials: category {name!r} has no candidate materials and "
                        "rir.allow_default_material is false") from None
                options = (MATERIAL_NAMES[int(mat)],)
                logging.getLogger("anavi").warning(
                    "materials: category %r has no candidate materials; keeping %r "
                    "(rir.allow_default_material is true)", name, options[0])
            choice = options[int(rng.integers(len(options)))]
            new_ids[(mesh.category_id == cat) & (mesh.material_id == mat)] = material_id(choice)
    out = SceneMesh(mesh.vertices, mesh.faces, mesh.category_id, new_ids)
    table = MaterialTable.for_mesh(out)
    std = float(params.coefficient_noise_std)
    if std > 0:
        shape = table.absorption.shape
        table = MaterialTable(
            table.material_ids,
            np.clip(table.absorption + rng.normal(0.0, std, shape), 0.0, 1.0),
            np.clip(table.scattering + rng.normal(0.0, std, shape), 0.0, 1.0),
            table.transmission,
            table.bands_hz,
        )
    return out, table

