"""The scene mesh: triangles that carry a semantic category and a material per face.

A :class:`SceneMesh` is what every later stage consumes: the acoustic simulators group faces by
material, the renderer shades faces by material appearance, navigability looks for ``floor`` faces.
It is stored as a binary little-endian PLY whose face element has two extra ``short`` properties,
``category_id`` (index into :data:`anavi.scenes.categories.MPCAT40`) and ``material_id`` (index into
:data:`anavi.acoustics.materials.MATERIAL_NAMES`), plus per-face RGB colours so that any mesh viewer
shows the materials.

Frame: metres, right-handed, Z up.  Face winding is counter-clockwise seen from the air side, i.e.
face normals point into the air volume (what the SoundSpaces engine expects).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from anavi.acoustics.materials import MATERIAL_NAMES, appearance
from anavi.io import atomic_write_bytes
from anavi.scenes.categories import MPCAT40


class MeshError(ValueError):
    """A mesh that cannot be used as a scene; the message names the file and what is wrong."""


@dataclass(frozen=True)
class SceneMesh:
    """Triangle mesh with per-face semantics.

    Attributes
    ----------
    vertices : (V, 3) float64, m, Z up
    faces : (F, 3) int64 vertex indices, counter-clockwise seen from the air side
    category_id : (F,) int16 index into ``MPCAT40``
    material_id : (F,) int16 index into ``MATERIAL_NAMES``
    """

    vertices: np.ndarray
    faces: np.ndarray
    category_id: np.ndarray
    material_id: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", np.ascontiguousarray(self.vertices, dtype=np.float64))
        object.__setattr__(self, "faces", np.ascontiguousarray(self.faces, dtype=np.int64))
        object.__setattr__(self, "category_id", np.ascontiguousarray(self.category_id, dtype=np.int16))
        object.__setattr__(self, "material_id", np.ascontiguousarray(self.material_id, dtype=np.int16))

    # ------------------------------------------------------------------ checks
    def validate(self, where: str = "mesh") -> SceneMesh:
        """Raise :class:`MeshError` naming ``where`` if the mesh is unusable; return self otherwise."""
        v, f = self.vertices, self.faces
        if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
            raise MeshError(f"{where}: vertices must be a non-empty (V, 3) array, got shape {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
            raise MeshError(f"{where}: faces must be a non-empty (F, 3) array, got shape {f.shape}")
        bad = ~np.isfinite(v).all(axis=1)
        if bad.any():
            raise MeshError(f"{where}: {int(bad.sum())} vertex(es) with NaN/inf coordinates "
                            f"(first: vertex {int(np.flatnonzero(bad)[0])})")
        if f.min() < 0 or f.max() >= len(v):
            raise MeshError(f"{where}: face indices outside [0, {len(v)})")
        for name, ids, n in (("category_id", self.category_id, len(MPCAT40)),
                             ("material_id", self.material_id, len(MATERIAL_NAMES))):
            if ids.shape != (len(f),):
                raise MeshError(f"{where}: {name} must have one entry per face")
            if len(ids) and (ids.min() < 0 or ids.max() >= n):
                raise MeshError(f"{where}: {name} outside [0, {n})")
        area = self.face_areas()
        if not (area > 1e-12).any():
            raise MeshError(f"{where}: degenerate mesh (all faces have zero area)")
        return self

    # ------------------------------------------------------------- geometry
    def face_areas(self) -> np.ndarray:
        """(F,) face areas, m^2."""
        tri = self.vertices[self.faces]
        return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)

    def face_normals(self) -> np.ndarray:
        """(F, 3) unit face normals (zero for degenerate faces), pointing into the air."""
        tri = self.vertices[self.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner, m."""
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])

    def to_trimesh(self) -> trimesh.Trimesh:
        """A ``trimesh.Trimesh`` (not processed, so faces keep their order and ids)."""
        mesh = trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)
        mesh.face_attributes["category_id"] = self.category_id
        mesh.face_attributes["material_id"] = self.material_id
        return mesh

    def select(self, mask: np.ndarray) -> SceneMesh:
        """A new mesh with the faces where ``mask`` (F,) is true (vertices kept as they are)."""
        return SceneMesh(self.vertices, self.faces[mask], self.category_id[mask], self.material_id[mask])

    # ------------------------------------------------------------------- I/O
    def to_ply_bytes(self) -> bytes:
        """Binary PLY with ``category_id``, ``material_id`` and RGB face colours (deterministic)."""
        mesh = trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)
        colours = np.array([appearance(name).albedo_rgb8 for name in MATERIAL_NAMES], dtype=np.uint8)
        rgba = np.concatenate([colours[self.material_id], np.full((len(self.faces), 1), 255, np.uint8)], 1)
        mesh.visual.face_colors = rgba
        mesh.face_attributes["category_id"] = self.category_id
        mesh.face_attributes["material_id"] = self.material_id
        return mesh.export(file_type="ply", encoding="binary", include_attributes=True)

    def save(self, path: str | Path) -> str:
        """Write the mesh atomically as PLY; returns its SHA-256 hex digest."""
        payload = self.to_ply_bytes()
        atomic_write_bytes(path, payload)
        return hashlib.sha256(payload).hexdigest()

    @classmethod
    def load(cls, path: str | Path) -> SceneMesh:
        """Read a PLY written by :meth:`save`.

        Raises
        ------
        MeshError
            When the file is missing, is not a PLY, or lacks the per-face ids.
        """
        path = Path(path)
        if not path.is_file():
            raise MeshError(f"{path}: mesh file not found")
        try:
            mesh = trimesh.load(path, file_type="ply", process=False, force="mesh")
            raw = mesh.metadata["_ply_raw"]["face"]["data"]
            cat, mat = np.asarray(raw["category_id"]).ravel(), np.asarray(raw["material_id"]).ravel()
        except MeshError:
            raise
        except Exception as err:  # trimesh raises many types on corrupt files
            raise MeshError(f"{path}: not an anavi scene mesh ({type(err).__name__}: {err})") from None
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), cat, mat).validate(str(path))


def sha256_file(path: str | Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
