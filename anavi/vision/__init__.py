"""Panorama / ego / depth rendering of scene meshes (Embree via trimesh).

* :mod:`anavi.vision.camera` -- the panorama's column/azimuth geometry and pixel rays (the direction
  convention shared with the poses table: azimuth = atan2(dy, dx), counter-clockwise from +x).
* :mod:`anavi.vision.render` -- :class:`Renderer` (RGB, metric depth, material and category ids).
* :mod:`anavi.vision.lights` -- the ceiling lights of a scene (from its layout's rooms or its mesh).
* :mod:`anavi.vision.panorama` -- :class:`Panorama`, :class:`RenderError` and the byte encoding of the
  ``views`` table.
* :mod:`anavi.vision.textures` -- procedural material textures at hit points.
* :mod:`anavi.vision.ego` -- :func:`ego_crop`, the 90-degree window towards a direction.
* :mod:`anavi.vision.contact_sheet` -- a PNG grid of panoramas and ego crops for previews.
* :mod:`anavi.vision.export` -- one panorama as ordinary files (PNG, .npy, id legend) for `anavi views export`.
"""

import importlib

from anavi.vision.camera import azimuth_to_column, column_azimuth_deg, panorama_rays, view_rays
from anavi.vision.contact_sheet import contact_sheet
from anavi.vision.ego import ego_crop

# render.py pulls in trimesh, Embree and scipy (seconds), lights.py scipy: imported on first use, so
# that code that only crops or decodes a panorama's geometry (anavi predict) does not pay for the renderer
#: public name -> the module that defines it
_EXPORTS: dict[str, str] = {
    "Panorama": "anavi.vision.panorama",
    "RenderError": "anavi.vision.panorama",
    "Renderer": "anavi.vision.render",
    "ceiling_lights": "anavi.vision.lights",
    "decode_panorama": "anavi.vision.panorama",
    "encode_panorama": "anavi.vision.panorama",
    "lights_from_mesh": "anavi.vision.lights",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'anavi.vision' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


__all__ = [
    "Panorama", "RenderError", "Renderer", "azimuth_to_column", "ceiling_lights", "column_azimuth_deg",
    "contact_sheet", "decode_panorama", "ego_crop", "encode_panorama", "lights_from_mesh", "panorama_rays",
    "view_rays",
]
