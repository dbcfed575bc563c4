"""The acoustic materials a scene actually uses, optionally randomised per scene.

A :class:`MaterialTable` holds, for every material id of a mesh (index into
:data:`anavi.semantics.materials.MATERIAL_NAMES`), its absorption, scattering and transmission
coefficients in the database's 6 octave bands (125-4000 Hz).  By default they are the database's
values; :func:`assign_materials` can randomise them per scene as SoundSpaces 2.0 does for domain
randomisation: a random choice of material among the category's candidates, plus Gaussian noise on
the coefficients.

Faces of a scene's own surface materials (a mapping file's named materials and inline coefficients,
:class:`~anavi.semantics.materials.SurfaceMaterial`) have the material id ``SURFACE_ID_BASE + k``
(``SceneMesh.acoustic_ids``); their coefficients are what the scene states, and randomisation leaves
them alone: they are what the user knows about the room.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from anavi.acoustics.backends.base import AcousticInputError, canonical_hash
from anavi.config import MaterialRandomisation
from anavi.seeds import stable_seed
from anavi.semantics.categories import MPCAT40
from anavi.semantics.materials import (
    BANDS_HZ,
    MATERIAL_NAMES,
    SURFACE_ID_BASE,
    MaterialError,
    SurfaceMaterial,
    candidates,
    material,
    material_id,
)
from anavi.semantics.mesh import SceneMesh, load_scene_mesh

_COEFFS = ("absorption", "scattering", "transmission")


@dataclass(frozen=True)
class MaterialTable:
    """Per-scene acoustic coefficients of the materials a mesh uses.

    Attributes
    ----------
    material_ids : (M,) int, distinct: indices into ``MATERIAL_NAMES``, or ``SURFACE_ID_BASE + k`` for
        ``surfaces[k]``
    absorption : (M, B) float in [0, 1], energy absorption per band
    scattering : (M, B) float in [0, 1], scattered fraction of reflected energy per band
    transmission : (M, B) float in [0, 1], transmitted energy fraction per band
    bands_hz : (B,) float, band centre frequencies, Hz (the database's, 125-4000 Hz)
    surfaces : the scene's surface materials (``SceneMesh.surfaces``) that surface ids refer to

    Raises
    ------
    AcousticInputError
        On construction, if shapes disagree, ids repeat or are neither database nor surface ids, or a
        coefficient is not finite or outside [0, 1] (the message names material, field and band).
    """

    material_ids: np.ndarray
    absorption: np.ndarray
    scattering: np.ndarray
    transmission: np.ndarray
    bands_hz: tuple[float, ...] = BANDS_HZ
    surfaces: tuple[SurfaceMaterial, ...] = ()

    def __post_init__(self) -> None:
        ids = np.asarray(self.material_ids, dtype=np.int64).ravel()
        object.__setattr__(self, "material_ids", ids)
        object.__setattr__(self, "bands_hz", tuple(float(b) for b in self.bands_hz))
        object.__setattr__(self, "surfaces", tuple(self.surfaces))
        n, b = len(ids), len(self.bands_hz)
        if len(np.unique(ids)) != n:
            raise AcousticInputError("MaterialTable.material_ids: ids must be distinct")
        known = (ids >= 0) & (ids < len(MATERIAL_NAMES)) | \
            (ids >= SURFACE_ID_BASE) & (ids < SURFACE_ID_BASE + len(self.surfaces))
        if not known.all():
            raise AcousticInputError(f"MaterialTable.material_ids: id {int(ids[~known][0])} is neither in "
                                     f"[0, {len(MATERIAL_NAMES)}) nor one of the table's {len(self.surfaces)} "
                                     f"surface materials ({SURFACE_ID_BASE}+)")
        for key in _COEFFS:
            arr = np.asarray(getattr(self, key), dtype=np.float64)
            if arr.shape != (n, b):
                raise AcousticInputError(f"MaterialTable.{key}: expected shape ({n}, {b}), got {arr.shape}")
            bad = ~np.isfinite(arr) | (arr < 0.0) | (arr > 1.0)
            if bad.any():
                i, j = (int(v) for v in np.argwhere(bad)[0])
                raise AcousticInputError(
                    f"MaterialTable.{key}: material {self.name_of(int(ids[i]))!r} band {self.bands_hz[j]:g} Hz "
                    f"= {arr[i, j]} outside [0, 1]")
            arr.flags.writeable = False
            object.__setattr__(self, key, arr)

    def name_of(self, mat_id: int) -> str:
        """Name of an id: the database material's, or the surface material's (``names.Panel``)."""
        if 0 <= mat_id < len(MATERIAL_NAMES):
            return MATERIAL_NAMES[mat_id]
        k = mat_id - SURFACE_ID_BASE
        return self.surfaces[k].name if 0 <= k < len(self.surfaces) else f"#{mat_id}"

    def base_of(self, mat_id: int) -> str:
        """The database material behind an id (itself, or a surface material's base)."""
        k = mat_id - SURFACE_ID_BASE
        return self.surfaces[k].base if 0 <= k < len(self.surfaces) else MATERIAL_NAMES[mat_id]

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
        """The coefficients of every acoustic id ``mesh`` uses: the database's, and for its surface
        materials what they state (the base material's for what they leave out)."""
        ids = np.unique(mesh.acoustic_ids)
        rows = {k: [] for k in _COEFFS}
        for mid in ids:
            k = int(mid) - SURFACE_ID_BASE
            coeffs = mesh.surfaces[k].coefficients() if k >= 0 else \
                {c: getattr(material(MATERIAL_NAMES[int(mid)]), c) for c in _COEFFS}
            for c in _COEFFS:
                rows[c].append(coeffs[c])
        return cls(ids, *(np.array(rows[c], dtype=np.float64).reshape(len(ids), -1) for c in _COEFFS),
                   surfaces=mesh.surfaces)

    def with_coefficients(self, **arrays: np.ndarray) -> MaterialTable:
        """A copy with some of ``absorption``, ``scattering``, ``transmission`` replaced ((M, B) each)."""
        new = {k: arrays.get(k, getattr(self, k)) for k in _COEFFS}
        return MaterialTable(self.material_ids, new["absorption"], new["scattering"], new["transmission"],
                             self.bands_hz, self.surfaces)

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
        """(M,) material names (a surface material's: where the scene stated it, e.g. ``names.Panel``)."""
        return tuple(self.name_of(int(i)) for i in self.material_ids)

    def row(self, mat_id: int) -> int:
        """Row of material id ``mat_id``; :class:`AcousticInputError` if the table lacks it."""
        hits = np.flatnonzero(self.material_ids == int(mat_id))
        if len(hits) == 0:
            raise AcousticInputError(f"materials: the mesh uses material {self.name_of(int(mat_id))!r} "
                                     f"(id {mat_id}) that the MaterialTable does not define")
        return int(hits[0])

    def check_covers(self, mesh: SceneMesh) -> None:
        """:class:`AcousticInputError` unless every acoustic id of ``mesh`` is in the table."""
        for mid in np.unique(mesh.acoustic_ids):
            self.row(int(mid))

    def to_dict(self) -> dict:
        """JSON-able content (names, bands and coefficient lists), for metadata."""
        return {
            "bands_hz": list(self.bands_hz),
            "materials": [
                {"id": int(mid), "name": self.name_of(int(mid)),
                 **({"base": self.base_of(int(mid))} if mid >= SURFACE_ID_BASE else {}),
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

    Faces of the scene's surface materials (``mesh.surface_id >= 0``: materials its mapping file
    names or states inline) keep their material and coefficients in both steps.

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
    free = mesh.surface_id < 0
    if params.choose_among_candidates:
        pairs = np.unique(np.stack([mesh.category_id[free], mesh.material_id[free]], axis=1), axis=0)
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
            new_ids[free & (mesh.category_id == cat) & (mesh.material_id == mat)] = material_id(choice)
    out = mesh.with_materials(new_ids)
    table = MaterialTable.for_mesh(out)
    std = float(params.coefficient_noise_std)
    if std > 0:
        shape = table.absorption.shape
        noisy = (table.material_ids < SURFACE_ID_BASE)[:, None]  # the draws are made for every row
        absorption = np.clip(table.absorption + rng.normal(0.0, std, shape), 0.0, 1.0)
        scattering = np.clip(table.scattering + rng.normal(0.0, std, shape), 0.0, 1.0)
        table = table.with_coefficients(absorption=np.where(noisy, absorption, table.absorption),
                                        scattering=np.where(noisy, scattering, table.scattering))
    return out, table


@lru_cache(maxsize=4)
def scene_acoustics(mesh_path: str, mesh_sha256: str, materials_cfg_json: str, allow_default: bool,
                    scene_id: str) -> tuple[SceneMesh, MaterialTable]:
    """(SceneMesh, MaterialTable) of a scene as every acoustic stage sees it (``rir``, ``maps``).

    The mesh is checked against its hash (:func:`~anavi.semantics.mesh.load_scene_mesh`); the faces the mapping
    left open are randomised by :func:`assign_materials` with the seed ``stable_seed("materials", scene_id)``,
    so the two stages simulate the same materials.  Cached per process (arguments are strings: hashable).

    Parameters
    ----------
    mesh_path : the scene's PLY file
    mesh_sha256 : its hex sha256 from ``scenes.parquet``
    materials_cfg_json : the ``rir.materials`` params (:class:`~anavi.config.MaterialRandomisation`) as JSON
    allow_default : whether faces without any material may take the database default
    scene_id : the scene (the seed, and named in errors)
    """
    mesh = load_scene_mesh(mesh_path, mesh_sha256, scene_id)
    cfg = MaterialRandomisation.model_validate_json(materials_cfg_json)
    return assign_materials(mesh, cfg, stable_seed("materials", scene_id), allow_default)
