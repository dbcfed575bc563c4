"""Render RGB / metric depth / material and category id panoramas of a scene mesh with Embree.

One :class:`Renderer` per scene builds the Embree intersector once (trimesh's ``RayMeshIntersector``; the
rays go straight to its cached Embree scene, skipping the float64 copies of ``intersects_first``, with
the public ``intersects_id`` as fallback) and casts the ``H x 4W`` rays of each panorama (camera geometry
in :mod:`anavi.vision.camera`) in one call.  Depth is Embree's hit distance along the unit ray.  Each hit
is shaded by its face's material appearance (procedural texture from :mod:`anavi.vision.textures`):

``rgb = albedo * tone(ambient * (1 + 0.25 [face looks down]) + fill + sum_l I max(0, n . l) K / (d_l^2 + d0^2))``

with ceiling lights ``l`` (the nearest 4 the camera can see; inverse-square falloff softened by
``d0 = 1 m``; ``K = 6 m^2``, so a wall 2.5 m from a light gets a direct term of about 0.5 next to the
default ambient 0.35), the face normal ``n`` turned towards the camera, the other lights folded into a
constant ``fill`` (lights the camera cannot see, in other rooms, at 15%: light bounced through doors),
``I = light_intensity`` (times the randomised factor) and ``tone(x) = (1 - e^{-1.3 x}) / (1 - e^{-1.3})``
capped at 1.  Windows show the outdoors (sky above the horizon, ground below), TV screens are dark,
lamps emissive, mirrors pale.  Shadow rays towards the nearest light are optional (``shadows=True``);
there is no fog.  Costs are measured in ``benchmarks/bench_views.py``.

Rays that hit nothing get a pale sky colour, ``inf`` depth and id ``-1``.  A camera outside the mesh's
bounding box, inside a solid (most first hits are back faces) or outside the building (most rays miss)
raises :class:`RenderError`.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np
from PIL import Image
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from trimesh.ray.ray_pyembree import RayMeshIntersector

from anavi.config import ViewsParams
from anavi.scenes.layout import SceneLayout
from anavi.semantics.categories import MPCAT40
from anavi.semantics.mesh import MeshError, SceneMesh
from anavi.vision.camera import N_VIEWS, panorama_rays
from anavi.vision.textures import dominant_axis, surface_albedo

LIGHT_BELOW_CEILING_M = 0.2
LIGHT_SPACING_M = math.sqrt(20.0)  # one light per ~20 m^2 of ceiling
_K_M2 = 6.0  # light strength: direct term = I * K * cos / (d^2 + d0^2)
_D0_M2 = 1.0
_HIDDEN_LIGHT_WEIGHT = 0.15  # lights the camera cannot see (other rooms), as a constant fill
_MAX_PIXEL_LIGHTS = 4  # nearest visible lights evaluated per pixel; the others go into the fill
_SKY_RGB = np.array([0.78, 0.86, 0.95], dtype=np.float32)
_DAYLIGHT_RGB = np.array([0.30, 0.36, 0.44], dtype=np.float32)  # emission of glass looking up (sky)
_GROUND_RGB = np.array([0.16, 0.20, 0.12], dtype=np.float32)  # ... and looking down (outdoor ground)
# categories drawn specially (after lighting, on the 0..255 scale): 1 window: the outdoors through glass
# (sky above the horizon, ground below); 2 screen: dark glossy; 3 lamp: emissive; 4 mirror: pale grey
_CATEGORY_MODES = {"window": 1, "tv_monitor": 2, "lighting": 3, "mirror": 4}
_SHADOW_KEEP = 0.3  # fraction of the nearest light's direct term kept in its shadow
_SHADOW_OFFSET_M = 2e-3
_TONE_K = 1.3  # tone curve: gain = (1 - exp(-k light)) / (1 - exp(-k)), capped at 1
_LIGHT_MAX = 3.0
_LUT_SIZE = 4096
_MAX_BACKFACE_FRACTION = 0.5
_MAX_MISS_FRACTION = 0.5


class RenderError(ValueError):
    """A render that cannot be made: bad camera position, bad mesh, bad image size or bad bytes."""


@dataclass
class Panorama:
    """One rendered panorama.

    Attributes
    ----------
    rgb : (H, 4W, 3) uint8 sRGB image
    depth_m : (H, 4W) float32 distance along the ray to the first hit, m (``inf``: no hit)
    material_id : (H, 4W) int16 index into ``MATERIAL_NAMES`` of the face hit (-1: no hit)
    category_id : (H, 4W) int16 index into ``MPCAT40`` of the face hit (-1: no hit)
    camera_xyz : (3,) float64 camera position, m (after any randomised height jitter)
    pitch_deg : float camera pitch, degrees (0 unless randomised)
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    material_id: np.ndarray
    category_id: np.ndarray
    camera_xyz: np.ndarray
    pitch_deg: float = 0.0

    _FIELDS = ("rgb", "depth_m", "material_id", "category_id", "camera_xyz", "pitch_deg")

    def __getitem__(self, key: str):
        """Mapping-style access to the fields (``p["rgb"]`` is ``p.rgb``)."""
        if key not in self._FIELDS:
            raise KeyError(key)
        return getattr(self, key)

    @property
    def height_px(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width_px(self) -> int:
        """Panorama width (4 x view width), px."""
        return int(self.rgb.shape[1])


@dataclass(frozen=True)
class _Draw:
    """The randomised quantities of one panorama."""

    dz_m: float = 0.0
    pitch_deg: float = 0.0
    intensity: float = 1.0
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)


def ceiling_lights(mesh: SceneMesh | None, layout: SceneLayout | None,
                   spacing_m: float = LIGHT_SPACING_M) -> np.ndarray:
    """Ceiling light positions of a scene: a grid of about one light per 20 m^2 in each room.

    Parameters
    ----------
    mesh : SceneMesh or None
        Used (:func:`lights_from_mesh`) when the layout has no rooms (imported scenes).
    layout : SceneLayout or None
        Rooms with interiors ``x0..x1`` x ``y0..y1`` and ``ceiling_z`` (m).
    spacing_m : float
        Target distance between lights, m.

    Returns
    -------
    (L, 3) float64 light positions, m, ``LIGHT_BELOW_CEILING_M`` below each room's ceiling.

    Raises
    ------
    RenderError
        When neither a layout with rooms nor a mesh is given.
    """
    rooms = list(layout.rooms) if layout is not None else []
    if not rooms:
        if mesh is None:
            raise RenderError("ceiling_lights: need a layout with rooms or a mesh")
        return lights_from_mesh(mesh, spacing_m)
    out = []
    for room in rooms:
        w, h = room.x1 - room.x0, room.y1 - room.y0
        nx, ny = max(1, round(w / spacing_m)), max(1, round(h / spacing_m))
        xs = room.x0 + (np.arange(nx) + 0.5) * w / nx
        ys = room.y0 + (np.arange(ny) + 0.5) * h / ny
        z = room.ceiling_z - LIGHT_BELOW_CEILING_M
        out += [(x, y, z) for x in xs for y in ys]
    return np.asarray(out, dtype=np.float64).reshape(-1, 3)


def lights_from_mesh(mesh: SceneMesh, spacing_m: float = LIGHT_SPACING_M) -> np.ndarray:
    """Derive ceiling lights from the mesh: about one per ``spacing_m^2`` of each ceiling.

    Downward-facing faces of category ``ceiling`` (or, when there are none, every downward face in the
    top quarter of the bounding box) are split into connected pieces (by shared vertices; for triangle
    soups by vertices merged at 1 mm), so that each room's ceiling slab of a procedural scene gets its
    own light(s).  Each piece of at least 1 m^2 (the
    largest piece when none is) is sampled at about 1 point per m^2, its points are binned on a
    ``spacing_m`` grid, and each bin gets one light at its sample point nearest to the bin's
    area-weighted mean, ``LIGHT_BELOW_CEILING_M`` below the ceiling.

    Returns
    -------
    (L, 3) float64, m.  When the mesh has no downward faces at all, one light 0.2 m below the top of
    the bounding box at its centre.
    """
    lo, hi = mesh.bounds
    tri = mesh.vertices[mesh.faces]
    normals = mesh.face_normals()
    area = mesh.face_areas()
    down = (normals[:, 2] < -0.7) & (area > 1e-9)
    ceil = down & (mesh.category_id == MPCAT40.index("ceiling"))
    if not ceil.any():
        ceil = down & (tri[:, :, 2].mean(axis=1) > lo[2] + 0.75 * (hi[2] - lo[2]))
    if not ceil.any():
        return np.array([[(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] - LIGHT_BELOW_CEILING_M]])
    faces = np.flatnonzero(ceil)

    def pieces(vid: np.ndarray) -> np.ndarray:
        _, vid = np.unique(vid.reshape(-1, 3 if vid.ndim == 3 else 1), axis=0, return_inverse=True)
        vid = vid.reshape(-1, 3)
        edges = np.concatenate([vid[:, [0, 1]], vid[:, [1, 2]]])
        n_v = int(vid.max()) + 1
        graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n_v, n_v))
        return connected_components(graph, directed=False)[1][vid[:, 0]]

    # connected pieces of the ceiling: by shared vertices (procedural scenes: one slab per room) or, for
    # triangle soups, by vertices merged at 1 mm
    piece = pieces(mesh.faces[faces])
    piece_area = np.bincount(piece, weights=area[faces])
    if piece_area[piece_area >= 1.0].sum() < 0.5 * piece_area.sum():
        piece = pieces(np.round(mesh.vertices[mesh.faces[faces]] * 1000).astype(np.int64))
        piece_area = np.bincount(piece, weights=area[faces])
    keep = piece_area >= 1.0
    if not keep.any():
        keep[np.argmax(piece_area)] = True
    lights = []
    for pc in np.flatnonzero(keep):
        pts, wts = [], []
        for f in faces[piece == pc]:
            t, a = tri[f], area[f]
            k = int(min(30, max(1, math.ceil(math.sqrt(a)))))
            i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
            lower, upper = (i + j) < k, (i + j) < k - 1
            bary = np.concatenate([np.stack([(i[lower] + 1 / 3) / k, (j[lower] + 1 / 3) / k], 1),
                                   np.stack([(i[upper] + 2 / 3) / k, (j[upper] + 2 / 3) / k], 1)])
            pts.append(t[0] + bary[:, :1] * (t[1] - t[0]) + bary[:, 1:] * (t[2] - t[0]))
            wts.append(np.full(len(bary), a / (k * k)))
        p, w = np.concatenate(pts), np.concatenate(wts)
        span = p[:, :2].max(axis=0) - p[:, :2].min(axis=0)
        n_cells = np.maximum(1, np.round(span / spacing_m)).astype(np.int64)
        cell = np.minimum((n_cells * (p[:, :2] - p[:, :2].min(axis=0)) / np.maximum(span, 1e-9)).astype(np.int64),
                          n_cells - 1)
        key = cell[:, 0] * n_cells[1] + cell[:, 1]
        for c in np.unique(key):
            sel = key == c
            mean = np.average(p[sel], axis=0, weights=w[sel])
            best = p[sel][np.argmin(np.linalg.norm(p[sel] - mean, axis=1))]
            lights.append(best - [0.0, 0.0, LIGHT_BELOW_CEILING_M])
    return np.asarray(lights, dtype=np.float64)


class Renderer:
    """Panorama renderer of one scene (the Embree intersector is built once, here).

    Parameters
    ----------
    mesh : SceneMesh
        The scene (validated here).
    params : ViewsParams
        Image size (``width_px`` per view, ``height_px``), ``ambient``, ``light_intensity``,
        ``textures`` and ``randomisation``.
    lights_xyz : (L, 3) float array or None
        Ceiling light positions, m (e.g. :func:`ceiling_lights` of the layout).  None derives them from
        the mesh (:func:`lights_from_mesh`).
    shadows : bool
        Cast one shadow ray per lit pixel towards the light nearest the camera (one more Embree call:
        about +50% render time for soft shadows that barely show, see ``benchmarks/bench_views.py``;
        off by default).

    Raises
    ------
    RenderError
        Degenerate mesh, non-positive image size or bad light positions.
    """

    def __init__(self, mesh: SceneMesh, params: ViewsParams, lights_xyz: np.ndarray | None = None,
                 *, shadows: bool = False) -> None:
        try:
            mesh.validate("Renderer mesh")
        except MeshError as err:
            raise RenderError(str(err)) from None
        for name in ("width_px", "height_px"):
            v = getattr(params, name)
            if not isinstance(v, (int, np.integer)) or v <= 0:
                raise RenderError(f"Renderer: views.{name} must be a positive integer, got {v!r}")
        self.mesh = mesh
        self.params = params
        self.width_px = int(params.width_px)
        self.height_px = int(params.height_px)
        lights = lights_from_mesh(mesh) if lights_xyz is None else np.asarray(lights_xyz, dtype=np.float64)
        if lights.ndim != 2 or lights.shape[1] != 3 or not np.isfinite(lights).all():
            raise RenderError(f"Renderer: lights_xyz must be a finite (L, 3) array, got shape {lights.shape}")
        self.lights_xyz = lights
        self.shadows = bool(shadows)
        self._intersector = RayMeshIntersector(mesh.to_trimesh())
        self._embree = getattr(self._intersector, "_scene", None)  # trimesh's cached Embree wrapper
        self._bounds = mesh.bounds
        normals = mesh.face_normals()
        self._normals = normals.astype(np.float32)
        self._normals_t = np.ascontiguousarray(self._normals.T)  # (3, F)
        self._dom = dominant_axis(normals)
        self._material = mesh.material_id
        self._category = mesh.category_id
        self._cat_mode = np.zeros(len(MPCAT40), dtype=np.int8)
        for name, mode in _CATEGORY_MODES.items():
            self._cat_mode[MPCAT40.index(name)] = mode
        self._dirs_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        light = np.linspace(0.0, _LIGHT_MAX, _LUT_SIZE, dtype=np.float32)
        self._gain_lut = (255.0 * np.minimum(1.0, (1.0 - np.exp(-_TONE_K * light)) / (1.0 - np.exp(-_TONE_K))))
        self._gain_lut = self._gain_lut.astype(np.float32)  # light -> display gain * 255

    # ------------------------------------------------------------------ rays
    def _directions(self, pitch_deg: float) -> tuple[np.ndarray, np.ndarray]:
        """Panorama ray directions, (N, 3) float32 for Embree and (3, N) float32 for shading."""
        key = round(float(pitch_deg), 9)
        dirs = self._dirs_cache.get(key)
        if dirs is None:
            d = panorama_rays(self.width_px, self.height_px, key).reshape(-1, 3).astype(np.float32)
            dirs = (d, np.ascontiguousarray(d.T))
            if len(self._dirs_cache) < 8:
                self._dirs_cache[key] = dirs
        return dirs

    def _cast(self, cams: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hits of rays from ``K`` origins (K, 3), each shooting ``len(dirs) / K`` of ``dirs`` (N, 3).

        Returns face index (N,) int64 (-1: miss) and distance along the ray (N,) float64, m (inf: miss).
        """
        n_per = len(dirs) // len(cams)
        emb = self._embree
        if emb is not None and hasattr(emb, "scene") and hasattr(emb, "scale"):
            # Fast path: trimesh's Embree scene directly (skips its float64 copies and re-normalising).
            scaled = ((cams - emb.origin) * emb.scale).astype(np.float32)
            origins = np.repeat(scaled, n_per, axis=0)
            res = emb.scene.run(origins, np.ascontiguousarray(dirs, dtype=np.float32), output=1)
            prim = np.asarray(res["primID"]).astype(np.int64)
            depth = np.asarray(res["tfar"], dtype=np.float64) / emb.scale
        else:  # public API (slower): first hit with its location
            origins = np.repeat(cams, n_per, axis=0)
            tri, ray, loc = self._intersector.intersects_id(origins, dirs, multiple_hits=False,
                                                            return_locations=True)
            prim = np.full(len(dirs), -1, dtype=np.int64)
            depth = np.full(len(dirs), np.inf)
            prim[ray] = tri
            depth[ray] = np.linalg.norm(loc - origins[ray], axis=1)
        miss = prim < 0
        depth[miss] = np.inf
        prim[miss] = -1
        return prim, depth

    # ---------------------------------------------------------- randomising
    def _draw(self, rng: np.random.Generator | None) -> _Draw:
        rnd = self.params.randomisation
        if not rnd.enabled:
            return _Draw()
        if rng is None:
            rng = np.random.default_rng(rnd.seed)
        dz = float(rng.uniform(-rnd.camera_height_jitter_m, rnd.camera_height_jitter_m))
        pitch = float(rng.uniform(-rnd.pitch_jitter_deg, rnd.pitch_jitter_deg))
        intensity = float(rng.uniform(*rnd.light_intensity_range))
        j = rnd.light_colour_jitter
        colour = tuple(float(c) for c in rng.uniform(1.0 - j, 1.0 + j, size=3))
        return _Draw(dz, pitch, intensity, colour)  # type: ignore[arg-type]

    def _check_camera(self, cam: np.ndarray) -> None:
        if cam.shape != (3,) or not np.isfinite(cam).all():
            raise RenderError(f"render: camera position must be 3 finite numbers, got {cam.tolist()}")
        lo, hi = self._bounds
        if (cam < lo - 1e-9).any() or (cam > hi + 1e-9).any():
            raise RenderError(f"render: camera at {_fmt(cam)} is outside the mesh bounds "
                              f"{_fmt(lo)}..{_fmt(hi)}")

    # ------------------------------------------------------------- rendering
    def render(self, camera_xyz: np.ndarray, rng: np.random.Generator | None = None,
               where: str = "") -> Panorama:
        """Render the panorama seen from ``camera_xyz``.

        Parameters
        ----------
        camera_xyz : (3,) float camera position, m (scene frame, Z up)
        rng : numpy Generator or None
            Drives the domain randomisation when ``params.randomisation.enabled`` (None: a generator
            seeded with ``randomisation.seed``); ignored otherwise, so renders are then deterministic.
        where : str
            Prefix of error messages (e.g. ``"scene home_0001"``).

        Returns
        -------
        Panorama
            ``(H, 4W)`` rgb, depth, material and category ids.

        Raises
        ------
        RenderError
            Camera outside the mesh bounds, inside a solid or outside the building (one line naming
            the position).
        """
        return self.render_many(np.asarray(camera_xyz, dtype=np.float64)[None], rng, where)[0]

    def render_many(self, cameras_xyz: np.ndarray, rng: np.random.Generator | None = None,
                    where: str = "") -> list[Panorama]:
        """Render several panoramas, casting the rays of up to ``BATCH`` panoramas per Embree call.

        Same as ``[render(c, rng) for c in cameras_xyz]`` (randomised quantities are drawn camera by
        camera in the same order).  See :meth:`iter_render` to keep memory flat for many cameras.

        Parameters
        ----------
        cameras_xyz : (N, 3) float camera positions, m
        rng : numpy Generator or None (see :meth:`render`)
        where : str, prefix of error messages

        Returns
        -------
        list of N :class:`Panorama`
        """
        return list(self.iter_render(cameras_xyz, rng, where))

    BATCH = 4

    def iter_render(self, cameras_xyz: np.ndarray, rng: np.random.Generator | None = None,
                    where: str = ""):
        """Generator form of :meth:`render_many`: yields the N panoramas one by one."""
        cams = np.asarray(cameras_xyz, dtype=np.float64)
        prefix = f"{where}: " if where else ""
        if cams.ndim != 2 or cams.shape[1] != 3:
            raise RenderError(f"{prefix}render_many: cameras_xyz must be (N, 3), got shape {cams.shape}")
        if rng is None and self.params.randomisation.enabled:
            rng = np.random.default_rng(self.params.randomisation.seed)
        for start in range(0, len(cams), self.BATCH):
            try:
                yield from self._render_batch(cams[start:start + self.BATCH], rng)
            except RenderError as err:
                if not prefix:
                    raise
                raise RenderError(f"{prefix}{err}") from None

    def _render_batch(self, cams: np.ndarray, rng: np.random.Generator | None) -> list[Panorama]:
        draws, positions = [], []
        for cam in cams:
            self._check_camera(cam)
            d = self._draw(rng)
            pos = cam + np.array([0.0, 0.0, d.dz_m])
            if d.dz_m:
                lo, hi = self._bounds
                pos[2] = float(np.clip(pos[2], lo[2], hi[2]))
            draws.append(d)
            positions.append(pos)
        dirs = [self._directions(d.pitch_deg) for d in draws]
        n = len(dirs[0][0])
        all_dirs = dirs[0][0] if len(dirs) == 1 else np.concatenate([d[0] for d in dirs])
        prim, depth = self._cast(np.asarray(positions), all_dirs)
        return [self._shade(pos, d, dirs[i][1], prim[i * n:(i + 1) * n], depth[i * n:(i + 1) * n])
                for i, (pos, d) in enumerate(zip(positions, draws))]

    def _light_weights(self, cam: np.ndarray) -> tuple[np.ndarray, float]:
        """Lights to evaluate per pixel (indices) and the constant fill of the others."""
        lights = self.lights_xyz
        if len(lights) == 0:
            return np.zeros(0, dtype=np.int64), 0.0
        vec = lights - cam
        dist = np.linalg.norm(vec, axis=1)
        ok = dist > 1e-6
        dirs = np.zeros_like(vec)
        dirs[ok] = vec[ok] / dist[ok, None]
        dirs[~ok] = (0.0, 0.0, 1.0)
        _, hit = self._cast(cam[None], dirs.astype(np.float32))
        visible = (hit >= dist - 0.05) | ~ok
        order = np.argsort(dist)
        vis = [int(i) for i in order if visible[i]][:_MAX_PIXEL_LIGHTS]
        rest = np.setdiff1d(np.arange(len(lights)), vis)
        w = np.where(visible[rest], 1.0, _HIDDEN_LIGHT_WEIGHT)
        fill = float(np.sum(w * 0.5 * _K_M2 / (dist[rest] ** 2 + _D0_M2)))
        return np.asarray(vis, dtype=np.int64), fill

    @staticmethod
    def _special_surfaces(rgb: np.ndarray, sel: np.ndarray, mode: np.ndarray, dz: np.ndarray,
                          daylight: float) -> None:
        """Overwrite windows, screens, lamps and mirrors in ``rgb`` (3, N), 0..255, in place."""
        for m in np.unique(mode):
            s = sel[mode == m]
            if m == 1:
                up = np.clip(dz[s] * 4.0 + 0.5, 0.0, 1.0)
                outside = _GROUND_RGB[:, None] + (_DAYLIGHT_RGB - _GROUND_RGB)[:, None] * up
                rgb[:, s] = 0.35 * rgb[:, s] + outside * np.float32(255.0 * 1.6 * daylight)
            elif m == 2:
                rgb[:, s] = 0.12 * rgb[:, s] + np.float32(8.0)
            elif m == 3:
                rgb[:, s] = np.float32(250.0)
            elif m == 4:
                rgb[:, s] = 0.5 * rgb[:, s] + np.float32(90.0)

    def _occluded(self, pts: np.ndarray, sign: np.ndarray, nx: np.ndarray, ny: np.ndarray, nz: np.ndarray,
                  sel: np.ndarray, light_xyz: np.ndarray) -> np.ndarray:
        """(len(sel),) bool: is the segment from hit point ``pts[:, sel]`` to the light blocked?"""
        emb = self._embree
        off = np.float32(_SHADOW_OFFSET_M) * sign[sel]
        o = np.stack([pts[0, sel] + off * nx[sel], pts[1, sel] + off * ny[sel], pts[2, sel] + off * nz[sel]], 1)
        v = light_xyz.astype(np.float32) - o
        dist = np.sqrt(np.einsum("ij,ij->i", v, v))
        v /= np.maximum(dist, np.float32(1e-9))[:, None]
        if emb is None or not hasattr(emb, "scene"):
            hit_tri = self._intersector.intersects_first(o, v)
            blocked = hit_tri >= 0
            if blocked.any():  # blocked only if the hit is closer than the light
                _, ray, loc = self._intersector.intersects_id(o[blocked], v[blocked], multiple_hits=False,
                                                              return_locations=True)
                near = np.zeros(int(blocked.sum()), dtype=bool)
                near[ray] = np.linalg.norm(loc - o[blocked][ray], axis=1) < dist[blocked][ray] - 1e-3
                blocked[np.flatnonzero(blocked)] = near
            return blocked
        scaled = ((o - emb.origin.astype(np.float32)) * np.float32(emb.scale)).astype(np.float32)
        res = emb.scene.run(scaled, v, dists=((dist - 1e-3) * emb.scale).astype(np.float32), query="OCCLUDED")
        return np.asarray(res) != -1

    def _shade(self, cam: np.ndarray, draw: _Draw, dirs_t: np.ndarray, prim: np.ndarray,
               depth: np.ndarray) -> Panorama:
        """Colour, depth and ids of one panorama from its first hits (all per-pixel work is (N,) arrays)."""
        H, W4 = self.height_px, N_VIEWS * self.width_px
        n_rays = len(prim)
        hit = prim >= 0
        n_hit = int(np.count_nonzero(hit))
        if n_hit < (1.0 - _MAX_MISS_FRACTION) * n_rays:
            raise RenderError(f"render: camera at {_fmt(cam)} sees no geometry for "
                              f"{100 * (1 - n_hit / n_rays):.0f}% of rays: outside the scene")
        all_hit = n_hit == n_rays
        face = prim if all_hit else np.where(hit, prim, 0)
        nx, ny, nz = (np.take(row, face) for row in self._normals_t)
        dx, dy, dz = dirs_t
        ndotd = nx * dx + ny * dy + nz * dz
        back = ndotd > 0
        n_back = int(np.count_nonzero(back if all_hit else back & hit))
        if n_back > _MAX_BACKFACE_FRACTION * n_hit:
            raise RenderError(f"render: camera at {_fmt(cam)} is inside a solid "
                              f"({100 * n_back / n_hit:.0f}% of first hits are back faces)")
        sign = np.where(back, np.float32(-1.0), np.float32(1.0))  # turns normals towards the camera
        t = depth.astype(np.float32)
        if not all_hit:
            t[~hit] = 0.0
        cx, cy, cz = (np.float32(v) for v in cam)
        pts = np.stack([cx + t * dx, cy + t * dy, cz + t * dz])
        mat = self._material[face]
        p = self.params
        cos_in = np.abs(ndotd)
        footprint = t / (np.float32(0.5 * self.width_px) * np.maximum(cos_in, np.float32(0.15)))
        albedo = surface_albedo(pts, self._dom[face], mat, footprint, textured=p.textures)  # (3, N)

        # scalar (white) light: ambient + constant fill + Lambert of the nearest visible lights
        idx, fill = self._light_weights(cam)
        strength = p.light_intensity * draw.intensity
        # ambient, a little stronger on downward faces (ceilings get the light bounced off the floor)
        light = np.float32(p.ambient) * (np.float32(1.0) - np.float32(0.25) * sign * nz)
        light += np.float32(strength * fill)
        t_ndotd = t * ndotd
        tt = t * t
        for k, (lx, ly, lz) in enumerate((self.lights_xyz[idx] - cam).astype(np.float32)):  # camera -> light
            dl = dx * lx + dy * ly + dz * lz
            nv = sign * (nx * lx + ny * ly + nz * lz - t_ndotd)  # n . (hit -> light)
            d2 = np.float32(lx * lx + ly * ly + lz * lz) + tt - 2 * t * dl  # |hit -> light|^2
            np.maximum(d2, np.float32(1e-12), out=d2)
            np.maximum(nv, 0.0, out=nv)
            term = np.float32(strength * _K_M2) * nv / (np.sqrt(d2) * (d2 + np.float32(_D0_M2)))
            if k == 0 and self.shadows:
                lit = np.flatnonzero((nv > 0) & hit) if not all_hit else np.flatnonzero(nv > 0)
                shadowed = self._occluded(pts, sign, nx, ny, nz, lit, self.lights_xyz[idx[0]])
                term[lit[shadowed]] *= np.float32(_SHADOW_KEEP)
            light += term
        lut_i = np.minimum((light * np.float32((_LUT_SIZE - 1) / _LIGHT_MAX)).astype(np.int32), _LUT_SIZE - 1)
        gain = np.take(self._gain_lut, lut_i)
        if draw.colour != (1.0, 1.0, 1.0):
            albedo *= np.asarray(draw.colour, dtype=np.float32)[:, None]
        albedo *= gain
        cat = np.take(self._category, face)
        mode = np.take(self._cat_mode, cat)
        special = np.flatnonzero(mode)
        if len(special):
            self._special_surfaces(albedo, special, mode[special], dz, min(1.5, strength))
        if not all_hit:
            albedo[:, ~hit] = (_SKY_RGB * 255.0)[:, None]
        if len(special) or draw.colour != (1.0, 1.0, 1.0):
            np.clip(albedo, 0.0, 255.0, out=albedo)
        rgb = np.empty((n_rays, 3), dtype=np.uint8)
        rgb.T[...] = albedo  # truncating float -> uint8, channel-last image

        mat_img = mat.astype(np.int16)
        cat_img = cat
        if not all_hit:
            mat_img[~hit] = -1
            cat_img[~hit] = -1
        return Panorama(
            rgb=rgb.reshape(H, W4, 3),
            depth_m=depth.astype(np.float32).reshape(H, W4),
            material_id=mat_img.reshape(H, W4),
            category_id=cat_img.reshape(H, W4),
            camera_xyz=np.asarray(cam, dtype=np.float64).copy(),
            pitch_deg=float(draw.pitch_deg),
        )


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(x):.3f}" for x in np.asarray(v).ravel()) + ")"


# ---------------------------------------------------------------------- bytes
def encode_panorama(p: Panorama, png_compress_level: int) -> dict:
    """The byte columns of a ``views`` row (see ``anavi.schemas.VIEWS``).

    Parameters
    ----------
    p : Panorama
    png_compress_level : int, 0..9 (zlib level of the PNG)

    Returns
    -------
    dict with ``rgb_png`` (PNG bytes of the (H, 4W, 3) image), ``depth_f16`` ((H, 4W) float16
    little-endian, m; inf: no hit), ``material_ids_i16`` and ``category_ids_i16`` ((H, 4W) int16
    little-endian; -1: no hit), ``height_px`` (H), ``width_px`` (4W), and the camera pose
    ``camera_x``, ``camera_y``, ``camera_z`` (m) and ``pitch_deg``.
    """
    if not 0 <= int(png_compress_level) <= 9:
        raise RenderError(f"encode_panorama: png_compress_level must be 0..9, got {png_compress_level}")
    rgb = np.ascontiguousarray(p.rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise RenderError(f"encode_panorama: rgb must be (H, W, 3) uint8, got shape {rgb.shape}")
    H, W = rgb.shape[:2]
    for name in ("depth_m", "material_id", "category_id"):
        if np.shape(getattr(p, name)) != (H, W):
            raise RenderError(f"encode_panorama: {name} shape {np.shape(getattr(p, name))} != {(H, W)}")
    buf = io.BytesIO()
    Image.fromarray(rgb, mode="RGB").save(buf, format="PNG", compress_level=int(png_compress_level))
    cam = np.asarray(p.camera_xyz, dtype=np.float64).reshape(3)
    return {
        "camera_x": float(cam[0]),
        "camera_y": float(cam[1]),
        "camera_z": float(cam[2]),
        "pitch_deg": float(p.pitch_deg),
        "height_px": int(H),
        "width_px": int(W),
        "rgb_png": buf.getvalue(),
        "depth_f16": np.asarray(p.depth_m).astype("<f2").tobytes(),
        "material_ids_i16": np.asarray(p.material_id).astype("<i2").tobytes(),
        "category_ids_i16": np.asarray(p.category_id).astype("<i2").tobytes(),
    }


def decode_panorama(row: dict) -> Panorama:
    """Inverse of :func:`encode_panorama`: arrays from a ``views`` row.

    Parameters
    ----------
    row : mapping with ``height_px``, ``width_px`` (panorama width, 4W), ``rgb_png``, ``depth_f16``,
        ``material_ids_i16``, ``category_ids_i16`` and optionally ``camera_x/y/z`` and ``pitch_deg``.

    Returns
    -------
    Panorama with rgb (H, 4W, 3) uint8, depth_m float32 (m), material_id and category_id int16
    (camera NaN when the row has no camera columns).

    Raises
    ------
    RenderError
        Naming the field that is missing, undecodable or of the wrong size.
    """
    for key in ("height_px", "width_px", "rgb_png", "depth_f16", "material_ids_i16", "category_ids_i16"):
        if key not in row:
            raise RenderError(f"decode_panorama: field {key!r} missing")
    try:
        H, W = int(row["height_px"]), int(row["width_px"])
    except (TypeError, ValueError):
        raise RenderError("decode_panorama: fields 'height_px'/'width_px' must be integers") from None
    if H <= 0 or W <= 0:
        raise RenderError(f"decode_panorama: fields 'height_px'/'width_px' must be positive, got {H}x{W}")
    try:
        with Image.open(io.BytesIO(bytes(row["rgb_png"]))) as img:
            img.load()
            rgb = np.asarray(img.convert("RGB") if img.mode != "RGB" else img, dtype=np.uint8)
    except Exception as err:  # noqa: BLE001 -- Pillow raises many types on corrupt data
        raise RenderError(f"decode_panorama: field 'rgb_png' is not a readable PNG ({type(err).__name__})") from None
    if rgb.shape != (H, W, 3):
        raise RenderError(f"decode_panorama: field 'rgb_png' is {rgb.shape[1]}x{rgb.shape[0]}, expected {W}x{H}")

    def arr(key: str, dtype: str) -> np.ndarray:
        raw = bytes(row[key])
        if len(raw) != H * W * 2:
            raise RenderError(f"decode_panorama: field {key!r} has {len(raw)} bytes, expected {H * W * 2} "
                              f"for {H}x{W}")
        return np.frombuffer(raw, dtype=dtype).reshape(H, W)

    depth = arr("depth_f16", "<f2").astype(np.float32)
    mat = arr("material_ids_i16", "<i2").astype(np.int16)
    cat = arr("category_ids_i16", "<i2").astype(np.int16)
    cam = np.array([row.get("camera_x", np.nan), row.get("camera_y", np.nan), row.get("camera_z", np.nan)],
                   dtype=np.float64)
    return Panorama(rgb=rgb, depth_m=depth, material_id=mat, category_id=cat, camera_xyz=cam,
                    pitch_deg=float(row.get("pitch_deg", 0.0)))
