"""Axis-aligned box geometry for procedural scenes.

Every solid of a procedural scene (wall piece, slab, door panel, glass pane, furniture part) is a closed
axis-aligned box with outward-facing triangles, so that its normals face the surrounding air.  Boxes are
collected in a :class:`BoxSet` and merged into one :class:`~anavi.semantics.mesh.SceneMesh`; each box carries
a Matterport3D category and one material per side, so that e.g. the two faces of a wall can show the
materials of the two rooms it separates.

Furniture is built in a local *frame*: ``u`` runs along the wall it stands against, ``v`` points away from
that wall into the room, ``z`` is up.  A :class:`Frame` places such a local box in the scene by a
rotation in quarter turns about ``z`` and a translation (so boxes stay axis-aligned).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from anavi.semantics.categories import category_id
from anavi.semantics.materials import material_id
from anavi.semantics.mesh import SceneMesh

SIDES: tuple[str, ...] = ("-x", "+x", "-y", "+y", "-z", "+z")
"""Order of the six per-side materials of a box."""

# Corner ``i + 2 j + 4 k`` of a box is (hi if i else lo, hi if j else lo, hi if k else lo).
# Two counter-clockwise (seen from outside) triangles per side, sides in the order of ``SIDES``.
_BOX_FACES = np.array(
    [
        [0, 4, 6], [0, 6, 2],  # -x
        [1, 3, 7], [1, 7, 5],  # +x
        [0, 1, 5], [0, 5, 4],  # -y
        [2, 6, 7], [2, 7, 3],  # +y
        [0, 2, 3], [0, 3, 1],  # -z
        [4, 5, 7], [4, 7, 6],  # +z
    ],
    dtype=np.int64,
)
_CORNER_BITS = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=bool)
_FACE_SIDE = np.repeat(np.arange(6), 2)


def box_triangles(lo: Sequence[float], hi: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (8, 3) and outward-facing triangles (12, 3) of the box ``lo``..``hi`` (m)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.where(_CORNER_BITS, hi, lo), _BOX_FACES.copy()


class BoxSet:
    """A growing list of closed boxes, each with a category and six side materials."""

    def __init__(self) -> None:
        self._lo: list[tuple[float, float, float]] = []
        self._hi: list[tuple[float, float, float]] = []
        self._cat: list[int] = []
        self._mat: list[tuple[int, ...]] = []

    def __len__(self) -> int:
        return len(self._lo)

    def add(self, lo: Sequence[float], hi: Sequence[float], category: str,
            material: str | Sequence[str]) -> None:
        """Add the box ``lo``..``hi`` (m); ``material`` is one name or six names in :data:`SIDES` order.

        Raises
        ------
        ValueError
            When the box is empty or inverted (any ``hi <= lo``).
        """
        lo_t = tuple(float(v) for v in lo)
        hi_t = tuple(float(v) for v in hi)
        if not all(h > l for l, h in zip(lo_t, hi_t)):
            raise ValueError(f"box {lo_t}..{hi_t} ({category}) is empty or inverted")
        names = (material,) * 6 if isinstance(material, str) else tuple(material)
        if len(names) != 6:
            raise ValueError(f"box ({category}): need 1 or 6 materials, got {len(names)}")
        self._lo.append(lo_t)
        self._hi.append(hi_t)
        self._cat.append(category_id(category))
        self._mat.append(tuple(material_id(n) for n in names))

    def to_mesh(self) -> SceneMesh:
        """All boxes as one mesh: 8 vertices and 12 triangles per box, in the order they were added."""
        if not self._lo:
            raise ValueError("BoxSet.to_mesh: no boxes")
        lo = np.asarray(self._lo, dtype=np.float64)
        hi = np.asarray(self._hi, dtype=np.float64)
        n = len(lo)
        verts = np.where(_CORNER_BITS[None], hi[:, None, :], lo[:, None, :]).reshape(-1, 3)
        faces = (_BOX_FACES[None] + 8 * np.arange(n)[:, None, None]).reshape(-1, 3)
        cat = np.repeat(np.asarray(self._cat, dtype=np.int16), 12)
        mat = np.asarray(self._mat, dtype=np.int16)[:, _FACE_SIDE].reshape(-1)
        return SceneMesh(verts, faces, cat, mat)


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle ``x0..x1`` x ``y0..y1`` (m)."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def w(self) -> float:
        return self.x1 - self.x0

    @property
    def h(self) -> float:
        return self.y1 - self.y0

    @property
    def area(self) -> float:
        return self.w * self.h

    def overlaps(self, other: Rect, gap: float = 0.0) -> bool:
        """True when the rectangles overlap with positive area after growing ``self`` by ``gap`` (m)."""
        return (self.x0 - gap < other.x1 and other.x0 < self.x1 + gap
                and self.y0 - gap < other.y1 and other.y0 < self.y1 + gap)

    def inside(self, other: Rect, tol: float = 1e-6) -> bool:
        """True when ``self`` lies within ``other``."""
        return (self.x0 >= other.x0 - tol and self.x1 <= other.x1 + tol
                and self.y0 >= other.y0 - tol and self.y1 <= other.y1 + tol)

    def grown(self, d: float) -> Rect:
        return Rect(self.x0 - d, self.y0 - d, self.x1 + d, self.y1 + d)


# rotation by rot quarter turns: (u, v) -> (c u - s v, s u + c v)
_ROT = ((1, 0), (0, 1), (-1, 0), (0, -1))  # (cos, sin) per quarter turn


@dataclass(frozen=True)
class Frame:
    """A local frame: origin ``(x, y)`` (m) and a rotation of ``rot`` quarter turns counter-clockwise."""

    x: float
    y: float
    rot: int = 0

    def point(self, u: float, v: float) -> tuple[float, float]:
        """World (x, y) of the local point (u, v)."""
        c, s = _ROT[self.rot % 4]
        return self.x + c * u - s * v, self.y + s * u + c * v

    def compose(self, u: float, v: float, rot: int = 0) -> Frame:
        """The frame at local point (u, v), turned by a further ``rot`` quarter turns."""
        x, y = self.point(u, v)
        return Frame(x, y, (self.rot + rot) % 4)

    def rect(self, u0: float, v0: float, u1: float, v1: float) -> Rect:
        """World rectangle of the local rectangle ``u0..u1`` x ``v0..v1``."""
        xa, ya = self.point(u0, v0)
        xb, yb = self.point(u1, v1)
        return Rect(min(xa, xb), min(ya, yb), max(xa, xb), max(ya, yb))


@dataclass(frozen=True)
class LocalBox:
    """A furniture part in its item's local frame (m): ``u`` along the wall, ``v`` into the room."""

    u0: float
    v0: float
    z0: float
    u1: float
    v1: float
    z1: float
    category: str
    material: str

    def world(self, frame: Frame) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """World corners (lo, hi) of the part placed in ``frame``."""
        r = frame.rect(self.u0, self.v0, self.u1, self.v1)
        return (r.x0, r.y0, self.z0), (r.x1, r.y1, self.z1)
