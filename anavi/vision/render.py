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

The light positions come from :mod:`anavi.vision.lights`; the :class:`Panorama` and its byte encoding (the
``views`` row) are in :mod:`anavi.vision.panorama`.

Rays that hit nothing get a pale sky colour, ``inf`` depth and id ``-1``.  A camera outside the mesh's
bounding box, inside a solid (most first hits are back faces) or outside the building (most rays miss)
raises :class:`RenderError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from trimesh.ray.ray_pyembree import RayMeshIntersector

from anavi.config import ViewsParams
from anavi.semantics.categories import MPCAT40
from anavi.semantics.mesh import MeshError, SceneMesh
from anavi.vision.camera import N_VIEWS, panorama_rays
from anavi.vision.lights import lights_from_mesh
from anavi.vision.panorama import Panorama, RenderError
from anavi.vision.textures import dominant_axis, surface_albedo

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


@dataclass(frozen=True)
class _Draw:
    """The randomised quantities of one panorama."""

    dz_m: float = 0.0
    pitch_deg: float = 0.0
    intensity: float = 1.0
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)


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
        Ceiling light positions, m (e.g. :func:`anavi.vision.lights.ceiling_lights` of the layout).  None
        derives them from the mesh (:func:`anavi.vision.lights.lights_from_mesh`).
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
