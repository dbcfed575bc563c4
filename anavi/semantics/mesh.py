"""The scene mesh: triangles that carry a semantic category and a material per face.

A :class:`SceneMesh` is what every later stage consumes: the acoustic simulators group faces by
material, the renderer shades faces by material appearance, navigability looks for ``floor`` faces.
It is stored as a binary little-endian PLY whose face element has two extra ``short`` properties,
``category_id`` (index into :data:`anavi.semantics.categories.MPCAT40`) and ``material_id`` (index into
:data:`anavi.semantics.materials.MATERIAL_NAMES`), plus per-face RGB colours so that any mesh viewer
shows the materials.

A scene whose mapping file states materials (a named database material or inline coefficients)
carries them as :class:`~anavi.semantics.materials.SurfaceMaterial` s: one header line
``comment anavi_surface {json}`` per surface and a third face property ``surface_id`` (index into
them, -1 for none).  ``material_id`` then holds the surface's base material (what the renderer
shows), and the acoustic code uses :attr:`SceneMesh.acoustic_ids`.  Meshes without surfaces are
written exactly as before.

Frame: metres, right-handed, Z up.  Face winding is counter-clockwise seen from the air side, i.e.
face normals point into the air volume (what the SoundSpaces engine expects).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import trimesh

from anavi.io import atomic_write_bytes
from anavi.semantics.categories import MPCAT40
from anavi.semantics.materials import (
    MATERIAL_NAMES,
    SURFACE_ID_BASE,
    MaterialError,
    SurfaceMaterial,
    appearance,
)


class MeshError(ValueError):
    """A mesh that cannot be used as a scene; the message names the file and what is wrong."""


_SURFACE_COMMENT = b"comment anavi_surface "


@dataclass(frozen=True)
class SceneMesh:
    """Triangle mesh with per-face semantics.

    Attributes
    ----------
    vertices : (V, 3) float64, m, Z up
    faces : (F, 3) int64 vertex indices, counter-clockwise seen from the air side
    category_id : (F,) int16 index into ``MPCAT40``
    material_id : (F,) int16 index into ``MATERIAL_NAMES`` (for a face with a surface: its base material)
    surface_id : (F,) int16 index into ``surfaces``, -1 where the face has none (default: all -1)
    surfaces : the scene's own materials, :class:`~anavi.semantics.materials.SurfaceMaterial`
    """

    vertices: np.ndarray
    faces: np.ndarray
    category_id: np.ndarray
    material_id: np.ndarray
    surface_id: np.ndarray | None = None
    surfaces: tuple[SurfaceMaterial, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", np.ascontiguousarray(self.vertices, dtype=np.float64))
        object.__setattr__(self, "faces", np.ascontiguousarray(self.faces, dtype=np.int64))
        object.__setattr__(self, "category_id", np.ascontiguousarray(self.category_id, dtype=np.int16))
        object.__setattr__(self, "material_id", np.ascontiguousarray(self.material_id, dtype=np.int16))
        sid = np.full(len(self.material_id), -1) if self.surface_id is None else self.surface_id
        object.__setattr__(self, "surface_id", np.ascontiguousarray(sid, dtype=np.int16))
        object.__setattr__(self, "surfaces", tuple(self.surfaces))

    @property
    def acoustic_ids(self) -> np.ndarray:
        """(F,) int64 acoustic material id of each face: ``material_id``, or ``SURFACE_ID_BASE + k``
        for a face of surface ``k`` (what the simulators group faces by)."""
        return np.where(self.surface_id >= 0, SURFACE_ID_BASE + self.surface_id.astype(np.int64),
                        self.material_id.astype(np.int64))

    def with_materials(self, material_id: np.ndarray) -> SceneMesh:
        """The same mesh (geometry, categories, surfaces) with new per-face ``material_id`` (F,)."""
        return SceneMesh(self.vertices, self.faces, self.category_id, material_id, self.surface_id, self.surfaces)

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
        if self.surface_id.shape != (len(f),):
            raise MeshError(f"{where}: surface_id must have one entry per face")
        if len(f) and (self.surface_id.min() < -1 or self.surface_id.max() >= len(self.surfaces)):
            raise MeshError(f"{where}: surface_id outside [-1, {len(self.surfaces)}) (the mesh has "
                            f"{len(self.surfaces)} surface materials)")
        names = [s.name for s in self.surfaces]
        if len(set(names)) != len(names):
            raise MeshError(f"{where}: surface material names repeat")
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

    def quantised(self, resolution_m: float) -> SceneMesh:
        """The same mesh with its vertices rounded to ``resolution_m`` (m; :func:`anavi.quantise.quantise`)."""
        from anavi.quantise import quantise

        return replace(self, vertices=quantise(self.vertices, resolution_m))

    def select(self, mask: np.ndarray) -> SceneMesh:
        """A new mesh with the faces where ``mask`` (F,) is true (vertices kept as they are)."""
        return SceneMesh(self.vertices, self.faces[mask], self.category_id[mask], self.material_id[mask],
                         self.surface_id[mask], self.surfaces)

    # ------------------------------------------------------------------- I/O
    def to_ply_bytes(self) -> bytes:
        """Binary PLY with ``category_id``, ``material_id`` and RGB face colours (deterministic); with
        surface materials also ``surface_id`` and one ``comment anavi_surface`` header line per surface."""
        mesh = trimesh.Trimesh(self.vertices, self.faces, process=False, validate=False)
        colours = np.array([appearance(name).albedo_rgb8 for name in MATERIAL_NAMES], dtype=np.uint8)
        rgba = np.concatenate([colours[self.material_id], np.full((len(self.faces), 1), 255, np.uint8)], 1)
        mesh.visual.face_colors = rgba
        mesh.face_attributes["category_id"] = self.category_id
        mesh.face_attributes["material_id"] = self.material_id
        if not self.surfaces:
            return mesh.export(file_type="ply", encoding="binary", include_attributes=True)
        mesh.face_attributes["surface_id"] = self.surface_id
        data = mesh.export(file_type="ply", encoding="binary", include_attributes=True)
        cut = data.index(b"\n", data.index(b"\nformat ") + 1) + 1  # after the format line
        lines = b"".join(_SURFACE_COMMENT + json.dumps(s.to_dict(), sort_keys=True, separators=(",", ":")).encode()
                         + b"\n" for s in self.surfaces)
        return data[:cut] + lines + data[cut:]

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
            names = raw.dtype.names if hasattr(raw, "dtype") and raw.dtype.names else tuple(raw)
            sid = np.asarray(raw["surface_id"]).ravel() if "surface_id" in names else None
        except MeshError:
            raise
        except Exception as err:  # trimesh raises many types on corrupt files
            raise MeshError(f"{path}: not an anavi scene mesh ({type(err).__name__}: {err})") from None
        surfaces = _read_surfaces(path)
        if sid is None and surfaces:
            raise MeshError(f"{path}: surface materials in the header but no surface_id face property")
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), cat, mat, sid, surfaces).validate(str(path))


def _read_surfaces(path: Path) -> tuple[SurfaceMaterial, ...]:
    """The ``comment anavi_surface`` lines of a PLY header, in order."""
    out = []
    with open(path, "rb") as fh:
        for line in fh:
            if line.startswith(b"end_header"):
                break
            if line.startswith(_SURFACE_COMMENT):
                try:
                    out.append(SurfaceMaterial.from_dict(json.loads(line[len(_SURFACE_COMMENT):])))
                except (ValueError, MaterialError) as err:
                    raise MeshError(f"{path}: bad surface material line in the PLY header ({err})") from None
    return tuple(out)


def sha256_file(path: str | Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def load_scene_mesh(mesh_path: str | Path, mesh_sha256: str, scene_id: str) -> SceneMesh:
    """The ``SceneMesh`` of a scene, checked against the hash recorded in ``scenes.parquet``.

    Parameters
    ----------
    mesh_path : the scene's PLY file
    mesh_sha256 : hex sha256 of the file as the scenes stage wrote it
    scene_id : named in the messages

    Raises
    ------
    MeshError
        Naming the file when it is missing, changed since the scenes stage, or corrupt.
    """
    mesh_path = Path(mesh_path)
    if not mesh_path.is_file():
        raise MeshError(f"{mesh_path}: mesh of scene {scene_id} not found")
    if sha256_file(mesh_path) != mesh_sha256:
        raise MeshError(f"{mesh_path}: sha256 differs from scenes.parquet (re-run the scenes stage)")
    return SceneMesh.load(mesh_path)
