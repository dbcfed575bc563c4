"""Analytic box scenes: rooms and flats built from axis-aligned solid boxes.

Small closed-form scenes for tests and benchmarks (inverse-square law, Sabine/Eyring reverberation,
walls with and without doorways).  Every scene is a union of solid boxes -- a floor slab, a ceiling
slab, wall slabs, optionally interior walls with doorways and furniture boxes -- each given as a
*box spec* ``(lo, hi, category, material)``:

* ``lo``, ``hi``: the ``(x, y, z)`` corners of the box, m, ``lo < hi`` component-wise;
* ``category``: a name of :data:`anavi.semantics.categories.MPCAT40` (``"floor"``, ``"wall"``, ...);
* ``material``: a name of :data:`anavi.semantics.materials.MATERIAL_NAMES`.

Box faces wind counter-clockwise seen from outside, so every normal points out of the solid, into
the air, as :class:`~anavi.semantics.mesh.SceneMesh` wants.  Frame: metres, Z up, the air volume of a
room starts at ``z = 0`` (the top of the floor slab).  All functions are pure.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from anavi.semantics.categories import category_id
from anavi.semantics.materials import material_id
from anavi.semantics.mesh import SceneMesh

__all__ = [
    "Box",
    "boxes_mesh",
    "shell_boxes",
    "shoebox",
    "solid_box",
    "three_rooms",
    "two_rooms",
    "wall_x",
    "wall_y",
]

#: A box spec: ``((x0, y0, z0), (x1, y1, z1), category name, material name)``, corners in m.
Box = tuple[Sequence[float], Sequence[float], str, str]

# Two triangles per box side, counter-clockwise seen from outside (normals out of the solid).
_BOX_FACES = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                       [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def solid_box(lo: Sequence[float], hi: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of one axis-aligned solid box, normals outward (into the air).

    Parameters
    ----------
    lo, hi : (3,) float, m
        The low and high corners ``(x, y, z)``.

    Returns
    -------
    vertices : (8, 3) float64, m
        Bottom face corners (z = ``lo[2]``) counter-clockwise from ``lo``, then the top face's.
    faces : (12, 3) int64
        Vertex indices, two triangles per side.
    """
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)
    return v, _BOX_FACES.copy()


def boxes_mesh(boxes: Iterable[Box]) -> SceneMesh:
    """A validated scene mesh from solid boxes.

    Parameters
    ----------
    boxes : iterable of ``(lo, hi, category, material)``
        Box specs (see the module docstring); corners in m.

    Returns
    -------
    SceneMesh
        8 vertices and 12 triangles per box, in the order given; every face of a box carries its
        category id and material id.

    Raises
    ------
    KeyError
        An unknown category name (:func:`~anavi.semantics.categories.category_id`).
    anavi.semantics.materials.MaterialError
        An unknown material name.
    ValueError
        No boxes at all (nothing to concatenate).
    """
    verts, faces, cats, mats = [], [], [], []
    for i, (lo, hi, cat, mat) in enumerate(boxes):
        v, f = solid_box(lo, hi)
        verts.append(v)
        faces.append(f + 8 * i)
        cats += [category_id(cat)] * 12
        mats += [material_id(mat)] * 12
    return SceneMesh(np.concatenate(verts), np.concatenate(faces), np.array(cats),
                     np.array(mats)).validate("boxes_mesh")


def shell_boxes(x0: float, y0: float, x1: float, y1: float, h: float, t: float = 0.2,
                floor: str = "carpet", wall: str = "gypsum_board", ceiling: str = "acoustic_tile") -> list[Box]:
    """Floor and ceiling slabs and 4 wall slabs around the air volume ``[x0, x1] x [y0, y1] x [0, h]``.

    Parameters
    ----------
    x0, y0, x1, y1 : float, m
        The room's interior (air) footprint.
    h : float, m
        Interior height (floor top at z = 0, ceiling underside at z = ``h``).
    t : float, m
        Slab thickness of floor, ceiling and walls.
    floor, wall, ceiling : str
        Material names of the floor slab, the 4 wall slabs and the ceiling slab.

    Returns
    -------
    list of 6 box specs
        Floor, ceiling, walls at ``x0``, ``x1``, ``y0``, ``y1`` (categories ``floor``, ``ceiling``,
        ``wall``).  The floor and ceiling slabs span the walls' outer faces.
    """
    return [((x0 - t, y0 - t, -t), (x1 + t, y1 + t, 0), "floor", floor),
            ((x0 - t, y0 - t, h), (x1 + t, y1 + t, h + t), "ceiling", ceiling),
            ((x0 - t, y0 - t, 0), (x0, y1 + t, h), "wall", wall), ((x1, y0 - t, 0), (x1 + t, y1 + t, h), "wall", wall),
            ((x0, y0 - t, 0), (x1, y0, h), "wall", wall), ((x0, y1, 0), (x1, y1 + t, h), "wall", wall)]


def wall_x(x: float, y0: float, y1: float, h: float, t: float = 0.2, door: tuple[float, float] | None = None,
           door_h: float = 2.1, wall: str = "gypsum_board") -> list[Box]:
    """An interior wall slab across ``y`` at ``x``, optionally with a doorway.

    Parameters
    ----------
    x : float, m
        Centre of the slab along x (the slab spans ``x - t / 2`` to ``x + t / 2``).
    y0, y1 : float, m
        Extent of the wall along y.
    h : float, m
        Wall height (from z = 0).
    t : float, m
        Wall thickness.
    door : (ya, yb) float, m, optional
        A doorway from ``ya`` to ``yb`` along y, open from the floor up to ``door_h``.
    door_h : float, m
        Height of the doorway.
    wall : str
        Material name.

    Returns
    -------
    list of box specs
        One slab without a door; with a door, the two jambs and the lintel above the opening.
    """
    xa, xb = x - t / 2, x + t / 2
    if door is None:
        return [((xa, y0, 0), (xb, y1, h), "wall", wall)]
    ya, yb = door
    return [((xa, y0, 0), (xb, ya, h), "wall", wall), ((xa, yb, 0), (xb, y1, h), "wall", wall),
            ((xa, ya, door_h), (xb, yb, h), "wall", wall)]


def wall_y(y: float, x0: float, x1: float, h: float, t: float = 0.2, door: tuple[float, float] | None = None,
           door_h: float = 2.1, wall: str = "gypsum_board") -> list[Box]:
    """An interior wall slab across ``x`` at ``y``, optionally with a doorway ``door=(xa, xb)``.

    :func:`wall_x` with the roles of x and y exchanged; all lengths in m.

    Returns
    -------
    list of box specs
    """
    return _swap_xy(wall_x(y, x0, x1, h, t, door, door_h, wall))


def _swap_xy(boxes: list[Box]) -> list[Box]:
    return [((lo[1], lo[0], lo[2]), (hi[1], hi[0], hi[2]), c, m) for lo, hi, c, m in boxes]


def shoebox(lx: float = 6.0, ly: float = 5.0, h: float = 3.0, **kw) -> SceneMesh:
    """A closed ``lx`` x ``ly`` x ``h`` m room, air volume from the origin (6 solid slabs, 72 triangles).

    Parameters
    ----------
    lx, ly, h : float, m
        Interior length, width and height.
    **kw
        ``t``, ``floor``, ``wall``, ``ceiling`` of :func:`shell_boxes`.

    Returns
    -------
    SceneMesh
    """
    return boxes_mesh(shell_boxes(0, 0, lx, ly, h, **kw))


def two_rooms(lx: float = 12.0, ly: float = 6.0, h: float = 3.0,
              door: tuple[float, float] | None = None) -> SceneMesh:
    """A closed ``lx`` x ``ly`` x ``h`` m box split in two by a wall at ``x = lx / 2``.

    Parameters
    ----------
    lx, ly, h : float, m
        Interior size of the whole box.
    door : (ya, yb) float, m, optional
        A 2.1 m high doorway in the dividing wall from ``ya`` to ``yb`` along y.

    Returns
    -------
    SceneMesh
        84 triangles without a door, 108 with one.
    """
    return boxes_mesh(shell_boxes(0, 0, lx, ly, h) + wall_x(lx / 2, 0, ly, h, door=door))


def three_rooms(h: float = 2.8, furniture: bool = True) -> SceneMesh:
    """A 13 x 8.5 m flat of four rooms joined by doorways.

    Rooms 1-3 in a row (x 0-4, 4-9, 9-13 m; y 0-5 m) joined by doorways at x = 4 m (y 1.0-1.9 m) and
    x = 9 m (y 3.0-3.9 m); room 4 (y 5.1-8.5 m, the whole width) behind the wall at y = 5 m, with a
    doorway at x 7.6-8.5 m.  Interior walls stop at y = 4.9 m, against the wall at y = 5 m; doorways
    are 2.1 m high.

    Parameters
    ----------
    h : float, m
        Interior height.
    furniture : bool
        Add 5 furniture boxes (table, sofa, shelving, bed, cabinet) with their database materials.

    Returns
    -------
    SceneMesh
        240 triangles with furniture, 180 without.
    """
    b = shell_boxes(0, 0, 13, 8.5, h)
    b += wall_x(4, 0, 4.9, h, door=(1.0, 1.9)) + wall_x(9, 0, 4.9, h, door=(3.0, 3.9))
    b += wall_y(5, 0, 13, h, door=(7.6, 8.5))
    if furniture:
        b += [((1.0, 3.5, 0), (2.6, 4.6, 0.75), "table", "thick_wood"),
              ((5.5, 0.3, 0), (7.5, 1.2, 0.9), "sofa", "upholstery"),
              ((10.0, 4.1, 0), (12.8, 4.8, 2.0), "shelving", "books"),
              ((9.5, 6.5, 0), (11.5, 8.3, 0.6), "bed", "bedding"),
              ((0.3, 7.6, 0), (1.5, 8.3, 1.0), "cabinet", "laminate")]
    return boxes_mesh(b)
