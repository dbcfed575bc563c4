"""Panorama / ego / depth rendering of scene meshes (Embree via trimesh).

* :mod:`anavi.vision.camera` -- the panorama's column/azimuth geometry and pixel rays (the direction
  convention shared with the poses table: azimuth = atan2(dy, dx), counter-clockwise from +x).
* :mod:`anavi.vision.render` -- :class:`Renderer` (RGB, metric depth, material and category ids) and the
  byte encoding of the ``views`` table.
* :mod:`anavi.vision.textures` -- procedural material textures at hit points.
* :mod:`anavi.vision.ego` -- :func:`ego_crop`, the 90-degree window towards a direction.
* :mod:`anavi.vision.contact_sheet` -- a PNG grid of panoramas and ego crops for previews.
"""

from anavi.vision.camera import azimuth_to_column, column_azimuth_deg, panorama_rays, view_rays
from anavi.vision.contact_sheet import contact_sheet
from anavi.vision.ego import ego_crop
from anavi.vision.render import (
    Panorama,
    Renderer,
    RenderError,
    ceiling_lights,
    decode_panorama,
    encode_panorama,
    lights_from_mesh,
)

__all__ = [
    "Panorama", "RenderError", "Renderer", "azimuth_to_column", "ceiling_lights", "column_azimuth_deg",
    "contact_sheet", "decode_panorama", "ego_crop", "encode_panorama", "lights_from_mesh", "panorama_rays",
    "view_rays",
]
