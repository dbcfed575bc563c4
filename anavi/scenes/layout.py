"""The floor plan of a scene: rooms, openings and furniture, saved as JSON beside the mesh.

Procedural scenes know their rooms exactly; imported meshes have an empty room list (navigability
then segments rooms from the geometry).  All coordinates are metres in the scene frame (Z up).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from anavi.io import atomic_write_bytes

ROOM_KINDS: tuple[str, ...] = (
    "bedroom", "living_room", "kitchen", "bathroom", "corridor", "hall", "open_office", "office",
    "meeting_room", "dining_room", "storage", "imported",
)


@dataclass(frozen=True)
class Room:
    """An axis-aligned room; ``x0..x1`` x ``y0..y1`` is its free interior (inside the wall faces), m."""

    room_id: int
    kind: str
    x0: float
    y0: float
    x1: float
    y1: float
    floor_z: float
    ceiling_z: float
    floor_material: str
    wall_material: str
    ceiling_material: str

    @property
    def area_m2(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0)


@dataclass(frozen=True)
class Opening:
    """A door or window in a wall: the segment (x0, y0)-(x1, y1) on the wall's centre line, m.

    ``z0``/``z1`` are its bottom and top heights above the floor (m); ``closed`` doors carry a panel;
    ``rooms`` are the ids of the rooms on either side (-1: outside).
    """

    kind: str  # door | window
    x0: float
    y0: float
    x1: float
    y1: float
    z0: float
    z1: float
    closed: bool
    rooms: tuple[int, int]


@dataclass(frozen=True)
class FurnitureItem:
    """A piece of furniture: its category, material and bounding box (m)."""

    category: str
    material: str
    min_xyz: tuple[float, float, float]
    max_xyz: tuple[float, float, float]
    room_id: int


@dataclass(frozen=True)
class SceneLayout:
    """Everything known about a scene's plan besides its triangles."""

    scene_id: str
    kind: str  # home | office | imported
    rooms: list[Room] = field(default_factory=list)
    openings: list[Opening] = field(default_factory=list)
    furniture: list[FurnitureItem] = field(default_factory=list)
    wall_thickness_m: float | None = None

    def room_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Room id of each point (x, y) (arrays of equal shape, m); -1 where no room contains it."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        out = np.full(x.shape, -1, dtype=np.int32)
        for room in self.rooms:
            inside = (x >= room.x0) & (x <= room.x1) & (y >= room.y0) & (y <= room.y1)
            out[inside & (out < 0)] = room.room_id
        return out

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, sort_keys=True)

    def save(self, path: str | Path) -> None:
        atomic_write_bytes(path, self.to_json().encode())

    @classmethod
    def from_json(cls, text: str) -> SceneLayout:
        d = json.loads(text)
        return cls(
            scene_id=d["scene_id"],
            kind=d["kind"],
            rooms=[Room(**r) for r in d["rooms"]],
            openings=[Opening(**{**o, "rooms": tuple(o["rooms"])}) for o in d["openings"]],
            furniture=[
                FurnitureItem(**{**f, "min_xyz": tuple(f["min_xyz"]), "max_xyz": tuple(f["max_xyz"])})
                for f in d["furniture"]
            ],
            wall_thickness_m=d.get("wall_thickness_m"),
        )

    @classmethod
    def load(cls, path: str | Path) -> SceneLayout:
        return cls.from_json(Path(path).read_text())
