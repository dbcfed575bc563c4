"""What :func:`anavi.scenes.importer.import_mesh` reports about an imported file.

:class:`ImportReport` (the whole import: counts, transform, orientation, categories), with one
:class:`GroupReport` per group of the source file and one :class:`MaterialRule` per rule that gave faces their
material.  Plain frozen dataclasses (``ImportReport.to_dict``: a JSON-serialisable dict).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from anavi.semantics.materials import SurfaceMaterial

__all__ = ["GroupReport", "ImportReport", "MaterialRule"]


# ----------------------------------------------------------------------------------------- reports
@dataclass(frozen=True)
class GroupReport:
    """One group of the source file (an OBJ group, a glTF node, a whole STL/PLY).

    Attributes
    ----------
    name : the group's display name (OBJ group name, glTF node name, or the file's geometry name)
    names : every name tried against the mapping, in order (node, mesh, OBJ group, material)
    n_faces : triangles in the group
    category : the mapped category, the default category, or ``"auto"``
    matched_key : the mapping key that matched (``ids.7`` for a label's ``ids`` entry), ``None`` otherwise
    face_categories : faces per final category (several only for ``auto``)
    category_from : ``mapping`` (a names key), ``ids``, ``labels`` (a semantic PLY's label table),
        ``name`` (the group's name spells a category) or ``default``
    materials : ``{category: material}`` of its faces, e.g. ``{"wall": "plaster (default)"}``
    """

    name: str
    names: tuple[str, ...]
    n_faces: int
    category: str
    matched_key: str | None
    face_categories: dict[str, int]
    category_from: str = "default"
    materials: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class MaterialRule:
    """Where the material of some faces came from (one per distinct rule that applied).

    Attributes
    ----------
    key : where it is (or would be) stated in a mapping file: ``names.<key>``, ``ids.<value>``,
        ``categories.<category>``
    category : the faces' category
    material : the database material (for a surface material: its base)
    how : ``mapping`` (the names/ids entry), ``categories`` (the categories entry), ``name hint``,
        ``default`` (the import default), ``drawn`` (a seeded draw among the candidates)
    surface : index into ``SceneMesh.surfaces`` for ``mapping``/``categories`` rules, else ``None``
    acoustic_id : the faces' acoustic material id (``SceneMesh.acoustic_ids``)
    n_faces : faces it covers
    """

    key: str
    category: str
    material: str
    how: str
    surface: int | None
    acoustic_id: int
    n_faces: int

    def describe(self, surfaces: tuple[SurfaceMaterial, ...]) -> str:
        """``plaster (default)`` or ``inline (absorption; base plaster) [names.Panel]``."""
        if self.surface is not None:
            return f"{surfaces[self.surface].describe()} [{self.key}]"
        return f"{self.material} ({self.how})"


@dataclass(frozen=True)
class ImportReport:
    """What :func:`import_mesh` did to a file.

    The vertex transform is ``v_scene = rotation @ (scale * v_file) + translation`` (m).

    Attributes
    ----------
    source : path of the imported file
    scene_id : id given to the scene
    n_faces, n_vertices : triangles and vertices of the imported mesh
    groups : one :class:`GroupReport` per group, in file order
    unmapped_names : display names of the groups that matched no mapping key (sorted)
    unused_mapping_keys : mapping keys that matched no group (typos show up here; sorted)
    default_category : the category (or ``auto``) used for unmapped groups
    watertight : whether the whole mesh (vertices merged) is watertight
    inverted : whether more than half of the surface area had its normals flipped
    n_faces_flipped : faces whose winding was reversed to face the air
    orientation : ``"signed_volume"`` (one closed room) or ``"components_and_rays"``
    n_enclosures : closed components found to enclose the air (rooms modelled as one closed surface)
    n_air_seeds : air points whose rays voted on the orientation of open surfaces
    scale : metres per file unit
    rotation : (3, 3) rotation taking the file's up axis to +Z
    translation : (3,) m, applied last
    floor_z_m : the lowest floor level before the translation, m
    bounds_m : (2, 3) min and max corner of the imported mesh, m
    category_faces : faces per category over the whole mesh
    n_degenerate_faces : zero-area faces (kept, classified as the group says)
    materials : one :class:`MaterialRule` per rule that gave faces their material
    surfaces : the scene's surface materials (as ``SceneMesh.surfaces``)
    face_properties : a PLY's per-face properties (what a mapping's ``face_property`` can name)
    """

    source: str
    scene_id: str
    n_faces: int
    n_vertices: int
    groups: tuple[GroupReport, ...]
    unmapped_names: tuple[str, ...]
    unused_mapping_keys: tuple[str, ...]
    default_category: str
    watertight: bool
    inverted: bool
    n_faces_flipped: int
    orientation: str
    n_enclosures: int
    n_air_seeds: int
    scale: float
    rotation: tuple[tuple[float, float, float], ...]
    translation: tuple[float, float, float]
    floor_z_m: float
    bounds_m: tuple[tuple[float, float, float], tuple[float, float, float]]
    category_faces: dict[str, int]
    n_degenerate_faces: int
    materials: tuple[MaterialRule, ...] = ()
    surfaces: tuple[SurfaceMaterial, ...] = ()
    face_properties: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict of the report."""
        out = asdict(self)
        out["surfaces"] = [s.to_dict() for s in self.surfaces]
        return out
