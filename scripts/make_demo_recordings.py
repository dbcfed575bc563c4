"""Generate the synthetic demo session of the ``recordings`` stage: ``data/recordings_demo/``.

    python scripts/make_demo_recordings.py [--out data/recordings_demo] [--seed 0]

The embedded default's ``recordings.manifest`` points at this session, so that ``dvc repro`` exercises the
whole stage without real audio.  Everything is synthetic but physically consistent, and the output is
deterministic (seeded; the WAV, PNG and CSV bytes are identical on every run):

* Room: a 7 x 4 x 2.6 m "bedroom" (+x east, +y north), the robot's loudspeaker at (5.5, 2.0, 0.3) m.
  Sound travels through pyroomacoustics image-source RIRs (order 12, no ray tracing, so no randomness)
  with carpet floor, acoustic-tile ceiling and plaster walls.
* Robot sounds (dry, 16 kHz mono): Hello Robot Stretch moving forward fast/slow (motor whine with gear
  noise and wheel rumble: tonal, loudest octave 500 Hz), Unitree Go2 running/walking (footfall impacts at the
  gait rate with motor whine), and a robot vacuum cleaning (``vacuum``/``clean``/``normal``, two takes: a
  broadband fan and brush hiss, most of its energy between 1 and 4 kHz, with a faint brush-roll rumble), so
  that the action profiles' octave spectra differ clearly.  Levels at the origin microphone (25 cm above the
  speaker, the paper's "0 m, origin") near the paper's source levels (Stretch fast ~76 dB, Go2 running ~98 dB
  LAFmax; the vacuum 72 dB LZeq, i.e. ~61 dB(A) at 1 m, a quiet robot vacuum).  Every source row gives
  ``mic_distance_m`` 0.25 (the origin microphone's distance from the speaker), so that the action profiles
  bring the takes to 1 m by the free-field law (-12.04 dB).
* Protocol as the paper: the operator's footsteps, "Action" (a two-syllable speech-like burst), the robot
  sound, "Cut", footsteps.  Speech is a formant-filtered pulse train band-limited to 300-3400 Hz.
  One recording has no markers (energy trimming), one has explicit trim bounds in the manifest.
* Calibration: ``cal_phone_a.wav`` is a 94 dB SPL 1 kHz calibrator recorded by phone A (94 dB SPL reads
  -32 dBFS RMS); phone B recordings carry a sensitivity offset (dB SPL = dBFS + 114); one recording is
  uncalibrated (levels in dBFS, flagged).
* ``panorama.png``: a 64 x 256 anavi panorama of the room from the robot (Embree render; left edge at 45
  degrees, clockwise), used with the heuristic model by the stage's comparison table.
* Background: pink noise at 32 dB SPL.  Files are 16-bit PCM WAV, about 2.4 MB in all.
* Randomness: one generator seeded with ``--seed`` draws everything of the Stretch and Go2 recordings, in
  manifest order; the vacuum takes (added later) draw from their own generator (``[seed, 1]``), so that the
  older files keep their bytes.

The true robot-sound bounds (dry sound, before the room's reverberation) are in each row's ``notes``.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path

import numpy as np
import soundfile as sf
from scipy import signal

FS = 16000
P_REF = 20e-6
ROOM = (7.0, 4.0, 2.6)
ROBOT = (5.5, 2.0, 0.3)
ORIGIN_MIC = (5.5, 2.0, 0.55)  # the phone on the speaker: "0 m, origin"
MIC_Z = 1.0
OFFSET_A, OFFSET_B = 126.0, 114.0  # dB SPL - dBFS of phone A (tone calibrated) and phone B (sensitivity)
BACKGROUND_DB = 32.0
SPEECH_DB = 66.0  # LZeq of the spoken markers at the origin microphone
DURATION_S = 4.8

# robot, action, speed, velocity m/s, LZeq at the origin microphone (dB SPL)
ACTIONS = {
    ("stretch", "move_forward", "fast"): (0.3, 76.5),
    ("stretch", "move_forward", "slow"): (0.1, 68.5),
    ("go2", "run", "fast"): (2.5, 94.6),
    ("go2", "walk", "normal"): (1.0, 87.5),
    ("vacuum", "clean", "normal"): (0.25, 72.0),
}
MIC_DISTANCE_M = ORIGIN_MIC[2] - ROBOT[2]  # the origin microphone above the speaker: 0.25 m
# listener positions: (direction phrase, east offset, north offset, line of sight, outside the room)
POSITIONS = {"0.5m S": (0.0, -0.5, True, False), "1m N": (0.0, 1.0, True, False), "5m W": (-5.0, 0.0, True, False),
             "2m W": (-2.0, 0.0, True, False)}


def pink(n: int, rng: np.random.Generator) -> np.ndarray:
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.arange(spec.size, dtype=float)
    f[0] = 1.0
    spec /= np.sqrt(f)
    spec[0] = 0.0
    x = np.fft.irfft(spec, n)
    return x / np.sqrt(np.mean(x**2))


def bandpass(x: np.ndarray, lo: float, hi: float, order: int = 4) -> np.ndarray:
    return signal.sosfilt(signal.butter(order, [lo, hi], btype="band", fs=FS, output="sos"), x)


def fades(x: np.ndarray, fade_s: float = 0.02) -> np.ndarray:
    n = x.size
    t = np.arange(n) / FS
    return x * np.clip(np.minimum(t, t[-1] - t) / fade_s, 0.0, 1.0)


def stretch_sound(duration_s: float, fast: bool, rng: np.random.Generator) -> np.ndarray:
    """Wheeled robot: motor whine (with harmonics and wobble), gear noise, wheel rumble."""
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    f_m = (620.0 if fast else 380.0) * (1 + 0.01 * np.sin(2 * np.pi * 0.7 * t))
    phase = 2 * np.pi * np.cumsum(f_m) / FS
    whine = sum(np.sin(k * phase) / k**1.5 for k in (1, 2, 3, 4))
    gear = bandpass(pink(n, rng), 200.0, 4000.0) * (1 + 0.3 * np.sin(2 * np.pi * (9.0 if fast else 4.0) * t))
    rumble = signal.sosfilt(signal.butter(2, 100.0, fs=FS, output="sos"), rng.standard_normal(n)) * 6.0
    return fades(0.5 * whine + gear / np.std(gear) + rumble)


def go2_sound(duration_s: float, running: bool, rng: np.random.Generator) -> np.ndarray:
    """Legged robot: footfall impacts at the gait rate plus motor whine modulated by the gait."""
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    rate = 5.5 if running else 3.2
    x = np.zeros(n)
    k = int(0.025 * FS)
    decay = np.exp(-np.arange(k) / (0.006 * FS))
    for t0 in np.arange(0.05, duration_s - 0.05, 1.0 / rate):
        i = int((t0 + rng.uniform(-0.01, 0.01)) * FS)
        burst = signal.sosfilt(signal.butter(2, 2500.0, fs=FS, output="sos"), rng.standard_normal(k)) * decay
        x[i:i + k] += burst[: n - i] * (4.0 if running else 2.5) * rng.uniform(0.8, 1.2)
    f_m = 1100.0 if running else 800.0
    whine = (np.sin(2 * np.pi * f_m * t) + 0.4 * np.sin(4 * np.pi * f_m * t)) * (0.6 + 0.4 * np.sin(2 * np.pi * rate * t))
    hiss = bandpass(pink(n, rng), 500.0, 6000.0)
    return fades(x + 0.15 * whine + 0.15 * hiss)


def vacuum_sound(duration_s: float, rng: np.random.Generator) -> np.ndarray:
    """Robot vacuum cleaning: fan and brush hiss (band noise 1-4 kHz), a fan blade-pass tone, a faint rumble."""
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    hiss = bandpass(rng.standard_normal(n), 1000.0, 4000.0, order=6)
    hiss /= np.std(hiss)
    f_b = 2350.0 * (1 + 0.004 * np.sin(2 * np.pi * 0.5 * t))
    blade = 0.35 * np.sin(2 * np.pi * np.cumsum(f_b) / FS)
    roll = signal.sosfilt(signal.butter(2, 250.0, fs=FS, output="sos"), rng.standard_normal(n))
    roll *= 0.12 * (1 + 0.5 * np.sin(2 * np.pi * 23.0 * t)) / np.std(roll)
    return fades(hiss + blade + roll)


def syllable(duration_s: float, f0: float, formants: tuple[float, ...], rng: np.random.Generator) -> np.ndarray:
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    f = f0 * (1 + 0.08 * (0.5 - t / duration_s))  # falling intonation
    phase = np.cumsum(f) / FS
    pulses = (np.diff(np.floor(phase), prepend=0.0) > 0).astype(float)
    x = 0.03 * rng.standard_normal(n)
    for fc in formants:
        b, a = signal.iirpeak(fc, 6.0, FS)
        x = x + signal.lfilter(b, a, pulses)
    x = bandpass(x, 300.0, 3400.0)
    return x * np.sin(np.pi * t / duration_s) ** 0.6


def word(name: str, rng: np.random.Generator) -> np.ndarray:
    """'Action' (two syllables with a stop between) or 'Cut' (one syllable)."""
    gap = np.zeros(int(0.06 * FS))
    if name == "action":
        x = np.concatenate([syllable(0.2, 125.0, (750.0, 1700.0, 2500.0), rng), gap,
                            syllable(0.22, 118.0, (520.0, 1500.0, 2500.0), rng)])
    else:
        x = syllable(0.28, 122.0, (640.0, 1200.0, 2400.0), rng)
    return x / np.sqrt(np.mean(x**2))


def thump(rng: np.random.Generator) -> np.ndarray:
    """A footstep of the operator: a 60 ms low-frequency knock."""
    k = int(0.06 * FS)
    x = signal.sosfilt(signal.butter(2, 180.0, fs=FS, output="sos"), rng.standard_normal(k))
    return x * np.exp(-np.arange(k) / (0.015 * FS)) / 0.05


class Room:
    """Image-source RIRs of the demo bedroom (pyroomacoustics, deterministic)."""

    def __init__(self) -> None:
        import pyroomacoustics as pra

        self.pra = pra
        self.materials = {"floor": pra.Material(0.3), "ceiling": pra.Material(0.45), "east": pra.Material(0.08),
                          "west": pra.Material(0.08), "north": pra.Material(0.12), "south": pra.Material(0.12)}
        self._cache: dict[tuple, np.ndarray] = {}

    def rir(self, mic: tuple[float, float, float]) -> np.ndarray:
        if mic not in self._cache:
            room = self.pra.ShoeBox(ROOM, fs=FS, materials=self.materials, max_order=12, air_absorption=False)
            room.add_source(ROBOT)
            room.add_microphone(np.array(mic)[:, None])
            room.compute_rir()
            self._cache[mic] = np.asarray(room.rir[0][0], dtype=np.float64)
        return self._cache[mic]


def rms_db(x: np.ndarray) -> float:
    return 20 * np.log10(np.sqrt(np.mean(x**2)) / P_REF)


def recording(room: Room, mic: tuple[float, float, float], sound: np.ndarray, level_db: float, start_s: float,
              markers: bool, rng: np.random.Generator, offset_db: float) -> np.ndarray:
    """One recording at ``mic`` as digital samples (full scale) of a phone with ``offset_db``.

    ``sound`` is scaled so that its LZeq at the origin microphone would be ``level_db``; the room's RIR to
    ``mic`` then sets its level there.
    """
    n = int(DURATION_S * FS)
    ref, here = room.rir(ORIGIN_MIC), room.rir(mic)

    def placed(dry: np.ndarray, t0: float, lz: float) -> np.ndarray:
        g = 10 ** (lz / 20) * P_REF / np.sqrt(np.mean(signal.fftconvolve(dry, ref) ** 2))
        wet = signal.fftconvolve(dry, here) * g
        out = np.zeros(n)
        i = int(t0 * FS)
        out[i:i + wet.size] = wet[: n - i]
        return out

    p = placed(sound, start_s, level_db)
    if markers:
        p += placed(word("action", rng), start_s - 0.9, SPEECH_DB)
        p += placed(word("cut", rng), start_s + sound.size / FS + 0.45, SPEECH_DB - 1.0)
    for t0 in (0.12, DURATION_S - 0.3):  # the operator walking back to the phone and away
        k = thump(rng)
        i = int(t0 * FS)
        p[i:i + k.size] += k[: n - i] * P_REF * 10 ** (55.0 / 20)
    p += pink(n, rng) * P_REF * 10 ** (BACKGROUND_DB / 20)
    return p / (P_REF * 10 ** (offset_db / 20))


def wav_bytes(x: np.ndarray) -> bytes:
    buf = io.BytesIO()
    if np.abs(x).max() >= 1.0:
        raise SystemExit("demo recording would clip: lower its level")
    sf.write(buf, x, FS, format="WAV", subtype="PCM_16")
    return buf.getvalue()


def render_panorama(out: Path) -> None:
    """A 64 x 256 panorama of the demo room from the robot (anavi's renderer)."""
    from PIL import Image

    from anavi.config import ViewsParams
    from anavi.scenes.analytic_boxes import boxes_mesh, shell_boxes
    from anavi.vision.render import Renderer

    lx, ly, h = ROOM
    boxes = shell_boxes(0, 0, lx, ly, h, floor="carpet", wall="gypsum_board", ceiling="acoustic_tile")
    boxes += [((0.2, 2.3, 0.0), (2.2, 3.8, 0.6), "bed", "bedding"),
              ((6.3, 3.3, 0.0), (6.9, 3.9, 0.75), "table", "thick_wood"),
              ((3.0, 0.05, 0.0), (4.6, 0.6, 2.0), "shelving", "books")]
    mesh = boxes_mesh(boxes)
    pano = Renderer(mesh, ViewsParams(width_px=64, height_px=64)).render(np.array([ROBOT[0], ROBOT[1], 1.5]))
    buf = io.BytesIO()
    Image.fromarray(pano.rgb).save(buf, format="PNG", optimize=True)
    out.write_bytes(buf.getvalue())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="data/recordings_demo")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    room = Room()
    rows: list[dict] = []

    # the calibrator on phone A: 94 dB SPL at 1 kHz reads -32 dBFS RMS (with the phone's handling noise)
    t = np.arange(int(2.0 * FS)) / FS
    tone = np.sqrt(2) * 10 ** ((94.0 - OFFSET_A) / 20) * np.sin(2 * np.pi * 1000.0 * t)
    tone = fades(tone, 0.05) + pink(t.size, rng) * 10 ** ((40.0 - OFFSET_A) / 20)
    (out / "cal_phone_a.wav").write_bytes(wav_bytes(tone))

    base = {"session": "demo_bedroom", "line_of_sight": "", "outside_room": "", "calibration_file": "",
            "calibration_level_db": "", "calibration_hz": "", "calibration_offset_db": "", "trim_start_s": "",
            "trim_end_s": "", "panorama": ""}
    tone_cal = {"device": "phone_a", "calibration": "tone", "calibration_file": "cal_phone_a.wav",
                "calibration_level_db": "94", "calibration_hz": "1000"}

    def add(rid: str, key: tuple, take: int, role: str, position: str | None, device: dict, markers: bool = True,
            explicit_trim: bool = False, jitter_db: float = 0.0, gen: np.random.Generator | None = None) -> None:
        gen = rng if gen is None else gen
        robot, action, speed = key
        vel, level = ACTIONS[key]
        dur = 2.0 + gen.uniform(-0.1, 0.1)
        start = 1.45 + gen.uniform(-0.08, 0.08)
        if robot == "stretch":
            sound = stretch_sound(dur, speed == "fast", gen)
        elif robot == "go2":
            sound = go2_sound(dur, action == "run", gen)
        else:
            sound = vacuum_sound(dur, gen)
        if position is None:
            mic, direction, dist, los, outside = ORIGIN_MIC, "0m, origin", "0", "", ""
        else:
            dx, dy, los_b, out_b = POSITIONS[position]
            mic = (ROBOT[0] + dx, ROBOT[1] + dy, MIC_Z)
            direction, dist = position, f"{np.hypot(dx, dy):g}"
            los, outside = ("yes" if los_b else "no"), ("yes" if out_b else "no")
        offset = OFFSET_A if device["device"] == "phone_a" else OFFSET_B
        x = recording(room, mic, sound, level + jitter_db, start, markers, gen, offset)
        (out / f"{rid}.wav").write_bytes(wav_bytes(x))
        row = {**base, **device, "recording_id": rid, "file": f"{rid}.wav", "role": role, "robot": robot,
               "action": action, "speed": speed, "take": str(take), "velocity_m_s": f"{vel:g}", "distance_m": dist,
               "direction": direction, "line_of_sight": los, "outside_room": outside, "synthetic": "yes",
               "mic_distance_m": f"{MIC_DISTANCE_M:g}" if role == "source" else "",
               "notes": f"synthetic: dry robot sound {start:.3f}-{start + dur:.3f} s"
                        + ("" if markers else ", no spoken markers")}
        if explicit_trim:
            row.update(trim_start_s=f"{start:.2f}", trim_end_s=f"{start + dur:.2f}")
        if role == "listener":
            row["panorama"] = "panorama.png"
        rows.append(row)

    fast, slow = ("stretch", "move_forward", "fast"), ("stretch", "move_forward", "slow")
    run, walk = ("go2", "run", "fast"), ("go2", "walk", "normal")
    add("src_stretch_fast_1", fast, 1, "source", None, tone_cal)
    add("src_stretch_fast_2", fast, 2, "source", None, tone_cal, jitter_db=0.6)
    add("src_stretch_slow_1", slow, 1, "source", None, tone_cal, explicit_trim=True)
    add("src_go2_run_1", run, 1, "source", None, tone_cal)
    add("src_go2_run_2", run, 2, "source", None, tone_cal, jitter_db=-0.5)
    add("src_go2_walk_1", walk, 1, "source", None, tone_cal, markers=False)
    for pos in ("0.5m S", "1m N", "5m W"):
        tag = pos.replace(" ", "-")
        add(f"lst_stretch_fast_{tag}", fast, 1, "listener", pos, tone_cal)
    phone_b = {"device": "phone_b", "calibration": "offset", "calibration_offset_db": f"{OFFSET_B:g}"}
    for pos in ("0.5m S", "1m N", "5m W"):
        tag = pos.replace(" ", "-")
        add(f"lst_go2_run_{tag}", run, 1, "listener", pos, phone_b)
    add("lst_go2_run_2mw_uncal", run, 1, "listener", "2m W", {"device": "phone_a", "calibration": "none"})
    vacuum, vac_rng = ("vacuum", "clean", "normal"), np.random.default_rng([args.seed, 1])
    add("src_vacuum_clean_1", vacuum, 1, "source", None, tone_cal, gen=vac_rng)
    add("src_vacuum_clean_2", vacuum, 2, "source", None, tone_cal, jitter_db=0.4, gen=vac_rng)

    render_panorama(out / "panorama.png")
    cols = ["recording_id", "file", "session", "role", "robot", "action", "speed", "take", "velocity_m_s",
            "distance_m", "mic_distance_m", "direction", "line_of_sight", "outside_room", "device", "calibration", "calibration_file",
            "calibration_level_db", "calibration_hz", "calibration_offset_db", "trim_start_s", "trim_end_s",
            "panorama", "synthetic", "notes"]
    buf = io.StringIO()
    buf.write("# Synthetic demo session of the recordings stage, written by scripts/make_demo_recordings.py "
              f"(seed {args.seed}); see that script.\n")
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    (out / "manifest.csv").write_text(buf.getvalue())
    (out / "README.md").write_text(
        "# Synthetic demo session of the `recordings` stage\n\n"
        "Generated by `python scripts/make_demo_recordings.py` (deterministic; the script's docstring says how): a "
        "synthetic 7 x 4 m bedroom, Stretch, Go2 and robot-vacuum action sounds between spoken \"Action\"/\"Cut\" "
        "markers, a 94 dB SPL calibration tone, a panorama from the robot.  The actions' spectra differ: the "
        "Stretch's motor whine (620 Hz and harmonics) and wheel rumble put its loudest octave at 500 Hz and more of "
        "its unweighted energy below 1 kHz than above, the vacuum's fan and brushes nearly all of theirs between 1 "
        "and 4 kHz.  Source takes are recorded 0.25 m from the robot's loudspeaker (`mic_distance_m`); "
        "the action profiles bring them to 1 m by the free-field law.  `manifest.csv` lists the recordings "
        "(columns: `anavi/schemas.py` `RECORDINGS_MANIFEST`).  Not real audio: replace `recordings.manifest` in "
        "`params.yaml` with a manifest of real recordings.\n")
    total = sum(p.stat().st_size for p in out.iterdir())
    print(f"wrote {len(rows)} recordings + calibration tone + panorama to {out} ({total / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
