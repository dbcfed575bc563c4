"""Matterport3D's 40-category vocabulary (``mpcat40``), the semantic labels of every face.

Index 0 (``void``) and 41 (``unlabeled``) follow Matterport3D's ``mpcat40.tsv``; 1-40 are the real
categories.  Faces store the integer index (``category_id``), so the order below is part of the
dataset contract: never reorder it.
"""

from __future__ import annotations

MPCAT40: tuple[str, ...] = (
    "void", "wall", "floor", "chair", "door", "table", "picture", "cabinet", "cushion", "window",
    "sofa", "bed", "curtain", "chest_of_drawers", "plant", "sink", "stairs", "ceiling", "toilet",
    "stool", "towel", "mirror", "tv_monitor", "shower", "column", "bathtub", "counter", "fireplace",
    "lighting", "beam", "railing", "shelving", "blinds", "gym_equipment", "seating", "board_panel",
    "furniture", "appliances", "clothes", "objects", "misc", "unlabeled",
)

CATEGORY_ID: dict[str, int] = {name: i for i, name in enumerate(MPCAT40)}


def category_id(name: str) -> int:
    """Index of a category name in :data:`MPCAT40`.

    Raises
    ------
    KeyError
        With a message that lists the vocabulary, when ``name`` is not a Matterport3D category.
    """
    try:
        return CATEGORY_ID[name]
    except KeyError:
        raise KeyError(
            f"unknown category {name!r}; expected one of Matterport3D's mpcat40: {', '.join(MPCAT40)}"
        ) from None
