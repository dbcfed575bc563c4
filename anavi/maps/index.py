"""The index of a ``maps`` folder (``maps.json``) and the simulator's maps it lists."""

from __future__ import annotations

import json
from pathlib import Path

from anavi.maps.levelmap import KINDS, LevelMap, MapError

__all__ = ["INDEX_FILE", "load_index", "load_maps"]

#: The index of a ``maps`` folder.
INDEX_FILE = "maps.json"


def load_index(maps_dir: str | Path) -> dict:
    """``maps.json`` of a ``maps`` folder: ``{"maps": [...], "scenes": [...], ...}``.

    Raises
    ------
    MapError
        When the file is missing or not JSON (the message names it).
    """
    path = Path(maps_dir) / INDEX_FILE
    if not path.is_file():
        raise MapError(f"{path}: no maps index (run the maps stage)")
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise MapError(f"{path}: not a readable maps index ({err})") from None


def load_maps(maps_dir: str | Path, scene_id: str | None = None, kind: str | None = None) -> list[LevelMap]:
    """The simulator's maps of a ``maps`` folder, in index order (scene, then kind, then anchor).

    Parameters
    ----------
    maps_dir : the ``maps`` stage folder (``data/maps``)
    scene_id, kind : keep only the maps of this scene / kind

    Returns
    -------
    list of LevelMap (``source="simulator"``, ``map_id`` set, ``anchor_ij`` set)

    Raises
    ------
    MapError
        Missing or unreadable index or map file, or an unknown ``kind``.
    """
    if kind is not None and kind not in KINDS:
        raise MapError(f"load_maps: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    index = load_index(maps_dir)
    out = []
    for entry in index.get("maps", []):
        if scene_id is not None and entry["scene_id"] != scene_id:
            continue
        if kind is not None and entry["kind"] != kind:
            continue
        out.append(LevelMap.load_npz(Path(maps_dir) / entry["file"]))
    return out
