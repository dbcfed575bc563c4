"""`anavi materials fit` and the physics of imported materials.

Engine claims are stated at 3 standard errors of several engine calls (``tests/engine_noise.py``).
Measured (rlr-audio-propagation 0.0.1, 2-core Xeon, 1,000 rays, 1.5 s IRs, 4 calls per check): the
synthetic 6 x 5 x 3 m room (every surface absorption 0.10-0.34 per octave, scattering 0.3) has T30
1.05, 0.81, 0.55, 0.47, 0.36, 0.32 s (125-4000 Hz, standard errors 0.002-0.011 s over 6 calls);
fitted from plaster (absorption 0.02-0.05: every band outlasts the 1.5 s IR) the fit converged in
3 engine checks (Eyring's start was +4 to +22 % long, the engine-calibrated step -3 to +3 %, the
Broyden step -1.8 to +1.5 %); re-imported with the fitted mapping the room's T30 was -2.1 to +1.1 %
off the measurement, and the fitted absorption 0 to +5 % off the truth at 125, 500, 2000, 4000 Hz
but -13 and -9 % at 250 and 1000 Hz: the engine's 4 frequency bands (``rir.rlr.frequency_bands``) mix
neighbouring octaves, so one octave's decay is not set by its own coefficient alone.  The absorption
claim allows for that (15 %); the T30 claim is the issue's 10 %.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf
import yaml

from anavi.acoustics.backends.rlr import RlrBackend
from anavi.acoustics.decay import band_t30
from anavi.acoustics.fit import FitError, read_measurement, room_geometry, scaled_absorption
from anavi.acoustics.material_assignment import MaterialTable, scene_acoustics
from anavi.cli import main
from anavi.config import ImportSpec, MaterialRandomisation, RlrParams, ScenesParams
from anavi.scenes.importer import import_mesh, load_mapping
from anavi.stages.scenes import SceneSpec, build_scene
from tests.engine_noise import assert_consistent, diff_se, mean_se
from tests.support.acoustics import eyring, sabine, schroeder_t20, write_room_obj

ALPHA = [0.10, 0.14, 0.20, 0.26, 0.30, 0.34]
SOURCE, RECEIVER = [1.5, 2.0, 1.2], [4.3, 3.1, 1.6]
GROUPS = {"wall": "Walls", "floor": "Floor", "ceiling": "Ceiling"}
RLR = {"indirect_ray_count": 1000, "max_ir_length_s": 1.5}


def inline_mapping(alpha, scattering) -> dict:
    cats = {"Walls": "wall", "Panel": "wall", "Floor": "floor", "Ceiling": "ceiling"}
    return {"names": {k: {"category": c, "absorption": list(alpha), "scattering": scattering} for k, c in cats.items()}}


def t30_calls(mesh, table, calls, **kw) -> np.ndarray:
    backend = RlrBackend(RlrParams(**{**RLR, **kw}))
    irs = backend.simulate(mesh, table, SOURCE, [RECEIVER], calls=calls)
    return np.array([band_t30(call[0], backend.sample_rate) for call in irs])  # (calls, 6) s


# ------------------------------------------------------------------------------------ physics
def test_imported_inline_shoebox_matches_eyring(tmp_path):
    """A shoebox imported with inline absorption 0.3 (through the scenes and rir stages' code) decays as
    Eyring says: T20 of 4 calls within 12 % (the engine's own error, test_physics) at 3 standard errors."""
    obj = write_room_obj(tmp_path / "box.obj", GROUPS)
    mp = tmp_path / "box.yaml"
    mp.write_text(yaml.safe_dump(inline_mapping([0.3] * 6, 0.5)))
    imp = ImportSpec(path=str(obj), mapping=str(mp), scene_id="box")
    row = build_scene(SceneSpec("box", "test", "imported", -1, imp), ScenesParams(), tmp_path / "scenes")
    mesh, table = scene_acoustics(str(tmp_path / "scenes" / row["mesh_path"]), row["mesh_sha256"],
                                  MaterialRandomisation().model_dump_json(), True, "box")
    assert len(mesh.surfaces) == 4 and np.allclose(table.absorption, 0.3) and np.allclose(table.scattering, 0.5)
    backend = RlrBackend(RlrParams(indirect_ray_count=2000))
    irs = backend.simulate(mesh, table, SOURCE, [RECEIVER], calls=4)
    expected = eyring(90.0, 126.0, 0.3)
    assert sabine(90.0, 126.0, 0.3) > expected
    for band in (None, 1000.0):
        rel = np.array([schroeder_t20(call[0], backend.sample_rate, band) / expected - 1 for call in irs])
        assert_consistent(*mean_se(rel), 0.12, f"T20/Eyring - 1 of the imported inline room, band {band}")


# ------------------------------------------------------------------------------------------ fit
def _project(tmp_path, start: dict, rlr: dict | None = None) -> Path:
    write_room_obj(tmp_path / "room.obj", GROUPS)
    (tmp_path / "start.yaml").write_text(yaml.safe_dump(start))
    params = {"scenes": {"n_scenes": 0, "imports": [{"path": "room.obj", "scene_id": "room",
                                                     "mapping": "start.yaml"}]},
              "rir": {"rlr": rlr or RLR}}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params))
    return tmp_path


def _fit_cli(tmp_path, *args) -> int:
    old = Path.cwd()
    os.chdir(tmp_path)
    try:
        return main(["--params", "params.yaml", "materials", "fit", "room", *args])
    finally:
        os.chdir(old)


START = {"names": {"Walls": {"category": "wall", "material": "plaster", "scattering": 0.3}, "Panel": "wall",
                   "Floor": "floor", "Ceiling": "ceiling"},
         "categories": {c: {"material": "plaster", "scattering": 0.3} for c in ("wall", "floor", "ceiling")}}


def test_fit_recovers_a_synthetic_room(tmp_path, capsys):
    """The engine's own T30 at known absorption is the 'measurement'; the fit starts from plaster
    (T30 several times too long) and must end within 10 % of the measured T30 per octave, and the
    fitted absorption within 15 % of the truth (the engine's band mixing, see the module docstring;
    errors propagated from the T30 standard errors), both at 3 standard errors of the engine calls."""
    obj = write_room_obj(tmp_path / "truth.obj", GROUPS)
    (tmp_path / "truth.yaml").write_text(yaml.safe_dump(inline_mapping(ALPHA, 0.3)))
    truth, _, _ = import_mesh(obj, ImportSpec(path=str(obj)), load_mapping(tmp_path / "truth.yaml"), "truth")
    measured = t30_calls(truth, MaterialTable.for_mesh(truth), calls=6)
    (tmp_path / "measured.yaml").write_text(yaml.safe_dump({"t30": {int(b): float(t) for b, t in
                                                                    zip((125, 250, 500, 1000, 2000, 4000),
                                                                        measured.mean(axis=0))}}))
    _project(tmp_path, START)
    assert _fit_cli(tmp_path, "--source", ",".join(map(str, SOURCE)), "--receiver", ",".join(map(str, RECEIVER)),
                    "--measured", "measured.yaml", "--out", "fitted.yaml") == 0
    out = capsys.readouterr().out
    assert "anavi materials fit: room" in out and "wrote fitted.yaml" in out
    table = (tmp_path / "fitted.fit.csv").read_text().splitlines()
    assert table[0].startswith("band_hz,measured_s,before_s") and len(table) == 7
    fitted_text = (tmp_path / "fitted.yaml").read_text()
    assert fitted_text.startswith("# fitted by `anavi materials fit` to T30")
    fitted = load_mapping(tmp_path / "fitted.yaml")
    entries = [fitted.names["Walls"], *fitted.categories.values()]
    assert all(e.material == "plaster" and e.scattering == (0.3,) * 6 for e in entries)  # kept from the start
    assert fitted.names["Panel"].category == "wall" and not fitted.names["Panel"].pinned  # category only: as it was

    # re-import with the fitted mapping: the simulation matches the measurement
    spec = ImportSpec(path=str(tmp_path / "room.obj"))
    mesh, _, report = import_mesh(tmp_path / "room.obj", spec, fitted, "room")
    assert all(r.how in ("mapping", "categories") for r in report.materials)
    after = t30_calls(mesh, MaterialTable.for_mesh(mesh), calls=6)
    d, se = diff_se(after, measured)
    rel, rel_se = d / measured.mean(axis=0), se / measured.mean(axis=0)
    assert_consistent(rel, rel_se, 0.10, "fitted T30 / measured T30 - 1 per octave")

    # the fitted absorption is the truth's (one material everywhere: the factor is identifiable)
    alpha = np.array(entries[0].absorption)
    gain = -(1 - alpha) * np.log1p(-alpha) / alpha  # |d ln alpha / d ln T| of Eyring
    assert_consistent(alpha / np.array(ALPHA) - 1, gain * rel_se, 0.15, "fitted / true absorption - 1")


def test_fit_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    _project(tmp_path, START)
    (tmp_path / "m.yaml").write_text("t30: {125: 1.0, 500: 0.8}\n")
    good = ["--receiver", "4.3,3.1,1.6", "--measured", "m.yaml", "--out", "fitted.yaml"]
    cases = [
        (["--source", "1.5,2.0,9.0", *good], "--source: [1.5, 2.0, 9.0] lies outside the mesh bounds"),
        (["--source", "1.5,2.0,1.2", "--receiver", "0.1,2.0,1.2", *good[2:]],
         "--receiver: [0.1, 2.0, 1.2] lies inside a solid"),
        (["--source", "1.5,2", *good], "--source must be x,y,z"),
    ]
    sf.write(tmp_path / "silent.wav", np.zeros(8000), 16000)
    cases.append((["--source", "1.5,2.0,1.2", "--receiver", "4.3,3.1,1.6", "--measured", "silent.wav", "--out",
                   "fitted.yaml"], "silent.wav: the recording is silent"))
    for args, needle in cases:
        assert _fit_cli(tmp_path, *args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err
    old = Path.cwd()
    os.chdir(tmp_path)
    try:
        assert main(["--params", "params.yaml", "materials", "fit", "lab", "--source", "1,1,1", *good]) == 2
    finally:
        os.chdir(old)
    assert "scene 'lab' is not in params scenes.imports (imported scenes: room)" in capsys.readouterr().err
    assert not (tmp_path / "fitted.yaml").exists() and not (tmp_path / "fitted.fit.csv").exists()


# ---------------------------------------------------------------------------------- measurements
def _decay(fs: int, t60: float, seconds: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fs)) / fs
    x = rng.standard_normal(len(t)) * 10 ** (-3 * t / t60)
    x[0] = 1.0
    return x


def test_measurements_from_yaml_csv_and_wav(tmp_path):
    (tmp_path / "a.yaml").write_text("t20: {125: 1.9, 4000: 1.4, 500: 1.7}\n")
    m = read_measurement(tmp_path / "a.yaml")
    assert m.metric == "t20" and m.bands_hz == (125.0, 500.0, 4000.0) and m.times_s == (1.9, 1.7, 1.4)
    (tmp_path / "b.yaml").write_text("T30: [1.9, 1.8, 1.7, 1.6, 1.5, null]\n")
    assert read_measurement(tmp_path / "b.yaml").bands_hz == (125.0, 250.0, 500.0, 1000.0, 2000.0)
    (tmp_path / "c.csv").write_text("band_hz,t30_s\n250,1.2\n1000,1.0\n")
    assert read_measurement(tmp_path / "c.csv").times_s == (1.2, 1.0)
    sf.write(tmp_path / "rir.wav", 0.5 * _decay(16000, 0.8, 2.0), 16000)
    w = read_measurement(tmp_path / "rir.wav")
    assert w.metric == "t30" and len(w.bands_hz) == 6
    # an exponential decay of T60 0.8 s: 500-4000 Hz within 5 %; the 125/250 Hz octave filters' own
    # ringing lengthens it (measured +14 % / +9 %)
    np.testing.assert_allclose(w.times_s[2:], 0.8, rtol=0.05)
    np.testing.assert_allclose(w.times_s[:2], 0.8, rtol=0.2)


@pytest.mark.parametrize("name, content, needle", [
    ("bad.yaml", "t30: {300: 1.0}\n", "bad.yaml: t30.300: band 300 Hz is not one of"),
    ("bad.yaml", "t30: {500: -1}\n", "bad.yaml: t30.500: decay time -1 s"),
    ("bad.yaml", "t30: [1, 2]\n", "bad.yaml: t30: a list needs 6 values"),
    ("bad.yaml", "t30: {500: 1}\nt20: {500: 1}\n", "give exactly one of t30, t20"),
    ("bad.csv", "band_hz,rt_s\n500,1\n", "needs exactly one of the columns t30_s, t20_s"),
    ("bad.csv", "band_hz,t30_s\n500,abc\n", "bad.csv: row 2, t30_s: expected a decay time"),
    ("bad.txt", "500 1\n", "unsupported measurement file"),
])
def test_bad_measurement_tables(tmp_path, name, content, needle):
    (tmp_path / name).write_text(content)
    with pytest.raises(FitError) as err:
        read_measurement(tmp_path / name)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_silent_or_short_recordings_are_rejected(tmp_path):
    sf.write(tmp_path / "silent.wav", np.zeros(16000), 16000)
    with pytest.raises(FitError, match=r"silent.wav: the recording is silent"):
        read_measurement(tmp_path / "silent.wav")
    sf.write(tmp_path / "short.wav", 0.5 * _decay(16000, 2.0, 0.3), 16000)  # cut long before -35 dB
    with pytest.raises(FitError, match=r"short.wav: the 125 Hz band does not decay 35 dB .* \(try --metric t20\)"):
        read_measurement(tmp_path / "short.wav")
    with pytest.raises(FitError, match="gives t30 but --metric is t20"):
        (tmp_path / "a.yaml").write_text("t30: {500: 1}\n")
        read_measurement(tmp_path / "a.yaml", "t20")


def test_room_geometry_and_scaling():
    from anavi.scenes.analytic_boxes import shoebox

    mesh = shoebox(6, 5, 3)
    geo = room_geometry(mesh, SOURCE)
    assert geo.escaped == 0.0 and geo.volume_m3 == pytest.approx(90.0, rel=0.01)
    assert 126.0 <= geo.area_m2 <= 140.0  # the room's 126 m2 plus the slab parts under the walls
    a = np.array([[0.0, 0.1, 0.5, 0.9]] * 2)
    np.testing.assert_allclose(scaled_absorption(a, np.ones(4)), a, atol=1e-9)
    out = scaled_absorption(a, np.array([2.0, 2.0, 2.0, 2.0]))
    np.testing.assert_allclose(out[0], [0.0, 0.19, 0.75, 0.99], atol=1e-9)
    assert (out < 1).all()


def test_file_frame_positions_follow_the_import_transform():
    """``--frame file``: a point in the mesh file's units and axes lands where the import put it."""
    from anavi.cli.materials import to_scene_frame

    stl = Path(__file__).resolve().parents[1] / "data" / "meshes" / "pra_INRIA_MUSIS.stl"
    import trimesh

    raw = trimesh.load(stl, process=False)
    mesh, _, report = import_mesh(stl, ImportSpec(path=str(stl), units="mm"), None, "musis")
    for v in np.asarray(raw.vertices)[:5]:
        p = to_scene_frame(v, report)
        assert np.min(np.linalg.norm(mesh.vertices - p, axis=1)) < 1e-6
