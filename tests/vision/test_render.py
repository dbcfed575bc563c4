"""Renderer: analytic depth and ids in a box room, byte round trip, bad input, domain randomisation."""

import io

import numpy as np
import pytest
from PIL import Image

from anavi.config import ScenesParams, ViewRandomisation, ViewsParams
from anavi.scenes.geometry import BoxSet
from anavi.scenes.layout import SceneLayout
from anavi.scenes.procedural import generate_scene
from anavi.semantics.categories import category_id
from anavi.semantics.materials import MATERIAL_NAMES, material_id
from anavi.semantics.mesh import SceneMesh
from anavi.vision.camera import azimuth_to_column, panorama_rays
from anavi.vision.contact_sheet import contact_sheet
from anavi.vision.lights import ceiling_lights, lights_from_mesh
from anavi.vision.panorama import Panorama, RenderError, decode_panorama, encode_panorama
from anavi.vision.render import Renderer

LX, LY, LZ = 4.0, 3.0, 2.5  # interior of the box room, m
T = 0.2  # slab thickness, m
# (plane axis, plane coordinate, category, material) of the six interior faces
PLANES = [
    (0, 0.0, "wall", "brick"), (0, LX, "wall", "gypsum_board"),
    (1, 0.0, "wall", "plaster"), (1, LY, "wall", "concrete"),
    (2, 0.0, "floor", "wood_floor"), (2, LZ, "ceiling", "plasterboard_ceiling"),
]


def box_room(ceiling: bool = True, extra: list[tuple] = ()) -> SceneMesh:
    """Room ``[0, LX] x [0, LY] x [0, LZ]`` bounded by solid slabs (normals face the air)."""
    boxes = BoxSet()
    boxes.add((-T, -T, -T), (LX + T, LY + T, 0), "floor", "wood_floor")
    if ceiling:
        boxes.add((-T, -T, LZ), (LX + T, LY + T, LZ + T), "ceiling", "plasterboard_ceiling")
    boxes.add((-T, -T, 0), (0, LY + T, LZ), "wall", "brick")
    boxes.add((LX, -T, 0), (LX + T, LY + T, LZ), "wall", "gypsum_board")
    boxes.add((0, -T, 0), (LX, 0, LZ), "wall", "plaster")
    boxes.add((0, LY, 0), (LX, LY + T, LZ), "wall", "concrete")
    for lo, hi, cat, mat in extra:
        boxes.add(lo, hi, cat, mat)
    return boxes.to_mesh()


def analytic_first_plane(cam, dirs, ceiling=True):
    """Distance (N,) to the first interior plane along each ray, the plane index (N,) (-1: the ray leaves
    through the open top when there is no ceiling) and the distance to the second plane (N,)."""
    dist = np.full((len(dirs), len(PLANES)), np.inf)
    for i, (axis, coord, _, _) in enumerate(PLANES):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (coord - cam[axis]) / dirs[:, axis]
        dist[:, i] = np.where(t > 0, t, np.inf)
    order = np.argsort(dist, axis=1)
    rows = np.arange(len(dirs))
    first, d, second = order[:, 0], dist[rows, order[:, 0]], dist[rows, order[:, 1]]
    if not ceiling:
        gone = first == 5
        first = np.where(gone, -1, first)
        d = np.where(gone, np.inf, d)
    return d, first, second


PARAMS = ViewsParams(width_px=33, height_px=33)
CAM = np.array([1.3, 1.1, 1.5])


@pytest.fixture(scope="module")
def room_pano():
    return Renderer(box_room(), PARAMS).render(CAM)


def test_depth_at_wall_normals_is_the_distance(room_pano):
    p = room_pano
    assert p.rgb.shape == (33, 132, 3) and p.rgb.dtype == np.uint8
    assert p.depth_m.shape == (33, 132) and p.depth_m.dtype == np.float32
    mid = 16  # odd size: the middle row and column look exactly horizontally at the view yaw
    for az, dist in ((0, LX - CAM[0]), (90, LY - CAM[1]), (180, CAM[0]), (270, CAM[1])):
        col = round(float(azimuth_to_column(az, 33)))
        assert p.depth_m[mid, col] == pytest.approx(dist, abs=0.01)


def test_depth_and_ids_match_analytic_planes(room_pano):
    p = room_pano
    dirs = panorama_rays(33, 33).reshape(-1, 3)
    d, first, second = analytic_first_plane(CAM, dirs)
    assert (first >= 0).all()
    assert np.abs(p.depth_m.reshape(-1) - d).max() < 0.01
    clear = second - d > 1e-3  # away from the room's edges, where two planes tie
    cats = np.array([category_id(c) for _, _, c, _ in PLANES])
    mats = np.array([material_id(m) for _, _, _, m in PLANES])
    assert (p.category_id.reshape(-1)[clear] == cats[first[clear]]).all()
    assert (p.material_id.reshape(-1)[clear] == mats[first[clear]]).all()
    assert p.material_id.dtype == np.int16 and p.category_id.dtype == np.int16


def test_misses_are_minus_one_and_inf():
    p = Renderer(box_room(ceiling=False), PARAMS).render(CAM)
    dirs = panorama_rays(33, 33).reshape(-1, 3)
    _, first, second = analytic_first_plane(CAM, dirs, ceiling=False)
    miss = first < 0
    assert 0.05 < miss.mean() < 0.5
    d_any, _, _ = analytic_first_plane(CAM, dirs)  # distance to the plane hit, open top included
    clear = second - d_any > 1e-3
    got_miss = p.category_id.reshape(-1) == -1
    assert (got_miss[clear] == miss[clear]).all()
    assert (p.material_id.reshape(-1)[got_miss] == -1).all()
    assert np.isinf(p.depth_m.reshape(-1)[got_miss]).all()
    assert np.isfinite(p.depth_m.reshape(-1)[~got_miss]).all()


def test_image_is_lit_and_textured(room_pano):
    rgb = room_pano.rgb.astype(float)
    assert 40 < rgb.mean() < 235  # neither black nor washed out
    ids = room_pano.material_id
    flat = Renderer(box_room(), PARAMS.model_copy(update={"textures": False})).render(CAM)
    diff = np.abs(rgb - flat.rgb.astype(float)).sum(axis=-1)
    # bricks (mortar, per-brick tones) and planks change the image; smooth gypsum board does not
    assert diff[ids == material_id("brick")].mean() > 3
    assert diff[ids == material_id("wood_floor")].mean() > 3
    assert diff[ids == material_id("gypsum_board")].max() == 0
    # lighting: the walls are not uniformly lit (inverse-square falloff from the ceiling light)
    assert flat.rgb[ids == material_id("gypsum_board")].astype(float).std(axis=0).mean() > 2


def test_encode_decode_round_trip(room_pano):
    p = room_pano
    row = encode_panorama(p, png_compress_level=6)
    assert row["height_px"] == 33 and row["width_px"] == 132
    assert len(row["depth_f16"]) == len(row["material_ids_i16"]) == len(row["category_ids_i16"]) == 33 * 132 * 2
    assert row["camera_z"] == pytest.approx(1.5)
    q = decode_panorama(row)
    assert np.array_equal(q.rgb, p.rgb) and q["rgb"] is q.rgb  # attribute or mapping access
    assert np.array_equal(q.material_id, p.material_id) and np.array_equal(q.category_id, p.category_id)
    assert q.depth_m.dtype == np.float32
    assert np.abs(q.depth_m / p.depth_m - 1).max() < 1e-3
    # inf (no hit) survives float16
    p2 = Panorama(p.rgb, np.where(p.depth_m > 3, np.inf, p.depth_m).astype(np.float32), p.material_id,
                  p.category_id, p.camera_xyz)
    q2 = decode_panorama(encode_panorama(p2, 1))
    assert np.array_equal(np.isinf(q2.depth_m), np.isinf(p2.depth_m))
    # the PNG really is the image
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(row["rgb_png"]))), p.rgb)


@pytest.mark.parametrize("field, value", [
    ("depth_f16", b"\x00" * 10),
    ("rgb_png", b"not a png"),
    ("material_ids_i16", b""),
    ("category_ids_i16", b"\x00" * (33 * 132 * 2 + 2)),
])
def test_decode_bad_bytes_names_the_field(room_pano, field, value):
    row = encode_panorama(room_pano, 1)
    row[field] = value
    with pytest.raises(RenderError, match=field) as err:
        decode_panorama(row)
    assert "\n" not in str(err.value)


def test_decode_missing_field():
    with pytest.raises(RenderError, match="depth_f16"):
        decode_panorama({"height_px": 1, "width_px": 4, "rgb_png": b"", "material_ids_i16": b"",
                         "category_ids_i16": b""})


def _one_line(err):
    msg = str(err.value)
    assert "\n" not in msg and msg
    return msg


def test_camera_outside_the_bounds():
    r = Renderer(box_room(), PARAMS)
    with pytest.raises(RenderError, match="outside the mesh bounds") as err:
        r.render([10.0, 1.0, 1.5])
    assert "10.000" in _one_line(err)
    with pytest.raises(RenderError, match="finite"):
        r.render([np.nan, 1.0, 1.5])


def test_camera_inside_a_solid():
    chest = ((2.5, 2.0, 0.0), (3.5, 2.8, 1.0), "chest_of_drawers", "thick_wood")
    r = Renderer(box_room(extra=[chest]), PARAMS)
    with pytest.raises(RenderError, match="inside a solid") as err:
        r.render([-0.1, 1.5, 1.5])  # inside the -x wall slab
    assert "(-0.100, 1.500, 1.500)" in _one_line(err)
    with pytest.raises(RenderError, match="inside a solid"):
        r.render([3.0, 2.4, 0.5])  # inside the chest
    r.render([1.0, 1.0, 0.5])  # next to it is fine


def test_errors_name_the_caller_context():
    r = Renderer(box_room(), PARAMS)
    with pytest.raises(RenderError, match=r"^scene box: render: camera at \(10.000"):
        r.render_many(np.array([CAM, [10.0, 1.0, 1.5]]), where="scene box")
    with pytest.raises(RenderError, match="cameras_xyz must be"):
        r.render_many(np.zeros((2, 2)))


def test_camera_outside_the_building():
    shed = ((9.0, 0.0, 0.0), (10.0, 1.0, 2.0), "misc", "concrete")  # stretches the bounding box
    r = Renderer(box_room(extra=[shed]), PARAMS)
    with pytest.raises(RenderError, match="outside the scene") as err:
        r.render([7.0, 1.0, 1.5])
    _one_line(err)


def test_degenerate_mesh_and_bad_sizes():
    flat = SceneMesh(np.zeros((3, 3)), np.array([[0, 1, 2]]), np.array([1]), np.array([0]))
    with pytest.raises(RenderError, match="degenerate"):
        Renderer(flat, PARAMS)
    with pytest.raises(ValueError):
        ViewsParams(width_px=0)
    with pytest.raises(ValueError):
        ViewsParams(height_px=-4)
    bad = ViewsParams.model_construct(**{**PARAMS.model_dump(), "width_px": 0})
    with pytest.raises(RenderError, match="width_px"):
        Renderer(box_room(), bad)
    with pytest.raises(RenderError, match="lights_xyz"):
        Renderer(box_room(), PARAMS, lights_xyz=np.zeros((2, 2)))


def _randomised(**kw):
    rnd = ViewRandomisation(enabled=True, **kw)
    return PARAMS.model_copy(update={"randomisation": rnd})


def test_randomisation_on_and_off():
    mesh = box_room()
    off = Renderer(mesh, PARAMS)
    a = off.render(CAM, np.random.default_rng(1))
    b = off.render(CAM, np.random.default_rng(2))
    c = off.render(CAM)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.rgb, c.rgb)
    assert np.array_equal(a.depth_m, b.depth_m) and a.pitch_deg == 0.0
    on = Renderer(mesh, _randomised())
    x = on.render(CAM, np.random.default_rng(1))
    y = on.render(CAM, np.random.default_rng(2))
    assert not np.array_equal(x.rgb, y.rgb)
    assert x.pitch_deg != y.pitch_deg and x.camera_xyz[2] != y.camera_xyz[2]
    assert abs(x.camera_xyz[2] - CAM[2]) <= 0.05 and abs(x.pitch_deg) <= 3.0
    again = on.render(CAM, np.random.default_rng(1))
    assert np.array_equal(x.rgb, again.rgb)  # the rng alone decides
    # render_many (in batches of Renderer.BATCH cameras) draws camera by camera like successive renders
    cams = CAM + np.array([[0.1 * i, 0.2 * (i % 3), 0.0] for i in range(Renderer.BATCH + 2)])
    many = on.render_many(cams, np.random.default_rng(5))
    rng = np.random.default_rng(5)
    single = [on.render(c, rng) for c in cams]
    assert len(many) == len(cams)
    for m, s in zip(many, single):
        assert np.array_equal(m.rgb, s.rgb) and np.array_equal(m.depth_m, s.depth_m)
        assert m.camera_xyz == pytest.approx(s.camera_xyz)


def test_pitch_jitter_shifts_the_horizon():
    mesh = box_room()
    r = Renderer(mesh, _randomised(pitch_jitter_deg=10.0, camera_height_jitter_m=0.0))
    p = r.render(CAM, np.random.default_rng(3))
    assert abs(p.pitch_deg) > 1.0
    # depth is consistent with the pitched rays
    dirs = panorama_rays(33, 33, p.pitch_deg).reshape(-1, 3)
    d, _, _ = analytic_first_plane(p.camera_xyz, dirs)
    assert np.abs(p.depth_m.reshape(-1) - d).max() < 0.01
    # the horizon (where wall hits are at camera height) moves by f tan(pitch) rows in every view
    f = 33 / 2
    for col in (16, 49, 82, 115):
        z = p.camera_xyz[2] + p.depth_m[:, col] * panorama_rays(33, 33, p.pitch_deg)[:, col, 2]
        above = z - p.camera_xyz[2]  # decreasing with the row
        row = np.interp(0.0, above[::-1], np.arange(33)[::-1].astype(float))  # pixel-centre index
        assert row + 0.5 == pytest.approx(33 / 2 + f * np.tan(np.radians(p.pitch_deg)), abs=0.05)


def test_lights():
    mesh = box_room()
    lights = lights_from_mesh(mesh)
    assert len(lights) >= 1
    assert (lights[:, 2] == pytest.approx(LZ - 0.2))
    assert ((lights[:, 0] > 0) & (lights[:, 0] < LX) & (lights[:, 1] > 0) & (lights[:, 1] < LY)).all()
    # a light makes the floor under it brighter than with ambient light only
    lit = Renderer(mesh, PARAMS, lights_xyz=np.array([[1.3, 1.1, 2.3]])).render(CAM)
    dark = Renderer(mesh, PARAMS, lights_xyz=np.zeros((0, 3))).render(CAM)
    floor = lit.category_id == category_id("floor")
    assert lit.rgb[floor].mean() > dark.rgb[floor].mean() + 20
    mesh, layout = generate_scene(ScenesParams(), "home", "home_0001", 1)
    cl = ceiling_lights(mesh, layout)
    assert len(cl) >= len(layout.rooms)
    rooms = layout.room_at(cl[:, 0], cl[:, 1])
    assert (rooms >= 0).all()
    assert cl[:, 2] == pytest.approx(np.array([layout.rooms[i].ceiling_z - 0.2 for i in rooms]))
    # lights derived from the mesh alone: every room's ceiling slab gets one
    ml = lights_from_mesh(mesh)
    assert set(layout.room_at(ml[:, 0], ml[:, 1]).tolist()) == set(range(len(layout.rooms)))
    # a layout without rooms (imported scenes) falls back to the mesh
    assert np.array_equal(ceiling_lights(mesh, SceneLayout("x", "imported")), ml)
    with pytest.raises(RenderError, match="layout with rooms or a mesh"):
        ceiling_lights(None, None)


def test_procedural_scene_and_contact_sheet():
    mesh, layout = generate_scene(ScenesParams(), "home", "home_0001", 1)
    r = Renderer(mesh, ViewsParams(width_px=32, height_px=32), ceiling_lights(mesh, layout))
    room = layout.rooms[1]
    pano = r.render([(room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2, 1.5])
    assert (pano.category_id >= 0).all()  # a closed building: every ray hits something
    cats = set(np.unique(pano.category_id).tolist())
    assert {category_id("floor"), category_id("wall"), category_id("ceiling")} <= cats
    png = contact_sheet([("home_0001", pano.rgb)], [("ego", pano.rgb[:, :32])])
    img = Image.open(io.BytesIO(png))
    assert img.format == "PNG" and img.size[0] >= 128 and img.size[1] > 64
    with pytest.raises(ValueError, match="nothing|no panoramas"):
        contact_sheet([], None)


def test_material_names_cover_the_room():
    assert all(m in MATERIAL_NAMES for _, _, _, m in PLANES)


def test_shadow_rays_darken_only_what_is_hidden_from_the_light():
    pillar = ((2.0, 0.9, 0.0), (2.4, 1.3, 2.0), "column", "concrete")
    mesh = box_room(extra=[pillar])
    light = np.array([[1.0, 1.1, 2.3]])
    cam = np.array([3.6, 2.6, 1.5])
    plain = Renderer(mesh, PARAMS, lights_xyz=light).render(cam)
    shaded = Renderer(mesh, PARAMS, lights_xyz=light, shadows=True).render(cam)
    assert np.array_equal(plain.depth_m, shaded.depth_m)
    diff = shaded.rgb.astype(int) - plain.rgb.astype(int)
    changed = (diff != 0).any(axis=-1)
    assert changed.sum() > 5 and (diff <= 0).all()
    # the darkened pixels are on the far side of the pillar from the light
    pts = cam + shaded.depth_m[..., None] * panorama_rays(33, 33)
    assert (pts[changed][:, 0] > 2.0 - 1e-6).all()
