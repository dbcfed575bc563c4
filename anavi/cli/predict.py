"""``anavi predict``: a trained model's max dB at a listener from a panorama given as files (or a dataset sample),
with the image and depth readers, the argument checks and the ``--grid`` heatmap over directions x distances.
"""

from __future__ import annotations

import sys
from pathlib import Path

from anavi.cli.runtime import _params
from anavi.stages.registry import STAGES


def _read_panorama(path: str):
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im = im.convert("RGB")
            if im.width % 4:  # four 90-degree views side by side: the width must split in four
                im = im.resize((max(4, round(im.width / 4) * 4), im.height), Image.Resampling.BILINEAR)
            return np.asarray(im, dtype=np.uint8).copy()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such panorama file") from None
    except (UnidentifiedImageError, OSError) as err:
        raise ValueError(f"{path}: cannot decode the panorama image ({type(err).__name__})") from None


def _read_depth(path: str):
    """Depth panorama in m: ``.npy`` (m, inf: no hit) or a 16-bit PNG (mm, 0: no hit)."""
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    try:
        if path.endswith(".npy"):
            d = np.load(path, allow_pickle=False)
            if not np.issubdtype(d.dtype, np.number):
                raise ValueError(f"{path}: depth must be numbers (m), got dtype {d.dtype}")
            return d.astype(np.float64)
        with Image.open(path) as im:
            mm = np.asarray(im, dtype=np.float64)
        return np.where(mm > 0, mm / 1000.0, np.inf) if mm.ndim == 2 else mm  # 0 mm: no hit
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such depth file") from None
    except (UnidentifiedImageError, OSError, ValueError) as err:
        if str(err).startswith(path):
            raise
        raise ValueError(f"{path}: cannot read the depth panorama ({type(err).__name__})") from None


def _predict_args(args) -> None:
    """One-line errors for arguments that are wrong whatever the model (checked before it loads)."""
    import math

    for name, v in (("--direction", args.direction), ("--distance", args.distance),
                    ("--grid-min-distance", args.grid_min_distance), ("--grid-max-distance", args.grid_max_distance)):
        if v is not None and not math.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v}")
    for name, v in (("--distance", args.distance), ("--grid-min-distance", args.grid_min_distance),
                    ("--grid-max-distance", args.grid_max_distance)):
        if v is not None and v < 0:
            raise ValueError(f"{name} must be >= 0 m, got {v:g}")
    for name, v in (("--grid-directions", args.grid_directions), ("--grid-distances", args.grid_distances)):
        if v < 1:
            raise ValueError(f"{name} must be at least 1, got {v}")
    if args.sample_id is not None:
        given = [o for o, v in (("--panorama", args.panorama), ("--depth", args.depth),
                                ("--direction", args.direction), ("--distance", args.distance)) if v is not None]
        if given:
            raise ValueError(f"--sample-id takes the panorama, direction and distance from the dataset: "
                             f"drop {', '.join(given)}")
    elif args.grid is None and (args.direction is None or args.distance is None):
        raise ValueError("give --direction DEG and --distance M, --grid PNG, or --sample-id ID")
    if args.model is None and args.checkpoint is None:
        raise ValueError("give a MODEL key of params train.models or --checkpoint PATH")


def _grid_distances(args, train_range):
    """The grid's distances, m: ``--grid-distances`` evenly from the minimum to the maximum distance (one: the
    minimum); the span defaults to the model's training distances (inwards to 0.1 m), else 0-10 m."""
    import math

    import numpy as np

    lo, hi = 0.0, 10.0
    if train_range is not None:
        a, b = train_range.distance_m
        lo, hi = math.ceil(a * 10 - 1e-9) / 10, math.floor(b * 10 + 1e-9) / 10
        lo, hi = (lo, hi) if hi > lo else (a, b)
    lo = args.grid_min_distance if args.grid_min_distance is not None else lo
    hi = args.grid_max_distance if args.grid_max_distance is not None else hi
    if args.grid_distances > 1 and hi <= lo:
        raise ValueError(f"--grid-max-distance ({hi:g} m) must exceed --grid-min-distance ({lo:g} m) "
                         f"for {args.grid_distances} distances")
    return np.linspace(lo, hi, args.grid_distances)


def cmd_predict(args) -> None:
    import warnings

    _predict_args(args)
    from anavi.models.inputs import OutOfRangeWarning, check_depth, check_panorama
    from anavi.models.nets import DEPTH_MODELS, IMAGE_MODELS, image_channels
    from anavi.models.predict import load_checkpoint, predict_one

    expect = _params(args).train.spec(args.model).name if args.model else None
    actions = _read_actions(args.action, args.recordings) if args.action else []
    path = args.checkpoint or f"{STAGES['train'].out}/{args.model}/best.pt"
    model, spec = load_checkpoint(path, expect_name=expect)
    if actions and getattr(model, "gain_head", None) is None:
        from anavi.models.gains import GAIN_HEAD_MODELS

        raise ValueError(f"--action: model {spec.name} has no gain head (models with one: "
                         f"{', '.join(GAIN_HEAD_MODELS)}); retrain it or choose another model")
    dists = _grid_distances(args, model.train_range) if args.grid else None  # checked before anything is printed
    visual = spec.name in IMAGE_MODELS
    needs_rgb = visual and image_channels(spec.name) != 1
    needs_depth = spec.name in DEPTH_MODELS
    aspect = spec.image_width / spec.image_height
    sample = None
    if args.sample_id is not None:
        from anavi.models.data import load_sample

        sample, view = load_sample(args.labels, args.views if visual or args.grid else None, args.sample_id)
        pano = None
        if view is not None:
            from anavi.vision import decode_panorama

            pano = decode_panorama(view)
        rgb, depth = (pano.rgb, pano.depth_m) if pano is not None else (None, None)
        direction, distance = float(sample["direction_deg"]), float(sample["distance_m"])
    else:
        if needs_rgb and not args.panorama:
            raise ValueError(f"model {spec.name} needs --panorama FILE")
        if needs_depth and not args.depth:
            raise ValueError(f"model {spec.name} needs --depth FILE (.npy metres or 16-bit PNG millimetres)")
        # an input the model does not read is an error, unless --grid draws it under the heatmap
        if args.depth and not needs_depth and (args.panorama or not args.grid):
            raise ValueError(f"--depth {args.depth}: model {spec.name} does not read depth (models that do: "
                             f"{', '.join(DEPTH_MODELS)}); drop --depth")
        if args.panorama and not needs_rgb and not args.grid:
            raise ValueError(f"--panorama {args.panorama}: model {spec.name} does not read an RGB panorama; "
                             "drop --panorama (or add --grid to draw the predictions over it)")
        rgb = _read_panorama(args.panorama) if args.panorama else None
        if rgb is not None:
            check_panorama(rgb, aspect, args.panorama)
        depth = _read_depth(args.depth) if args.depth else None
        if depth is not None:
            check_depth(depth, aspect, args.depth)
        direction, distance = args.direction, args.distance
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", OutOfRangeWarning)
        if direction is not None and distance is not None:
            d = direction % 360.0
            db = predict_one((model, spec), rgb if needs_rgb else None, d, distance,
                             depth_m=depth if needs_depth else None)
            if sample is not None:
                print(f"{db:.2f} dB predicted, label {sample['max_db']:.2f} dB (error {db - sample['max_db']:+.2f} dB): "
                      f"{spec.name} on sample {args.sample_id} (split {sample['split']}, scene {sample['scene_id']}, "
                      f"direction {d:.1f} deg, distance {distance:.2f} m); {MAX_DB_MEANING}")
            else:
                note = f" (direction {direction:g} taken as {d:g})" if d != direction else ""
                print(f"{db:.2f} dB max dB ({MAX_DB_MEANING}; {spec.name} at direction {d:g} deg, distance "
                      f"{distance:g} m){note}")
            for name, profile in actions:
                _print_action(name, profile, (model, spec), rgb if needs_rgb else None, d, distance,
                              depth if needs_depth else None)
        if args.grid:
            image = rgb if rgb is not None else depth  # what the picture shows above the heatmap
            _predict_grid_picture(args, (model, spec), path, image, dists, rgb if needs_rgb else None,
                                  depth if needs_depth else None)
    said = set()
    for w in caught:
        if issubclass(w.category, OutOfRangeWarning):
            if str(w.message) not in said:
                print(f"anavi predict: warning: {w.message}", file=sys.stderr)
            said.add(str(w.message))
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


#: what the paper's label printed by ``predict`` is (and is not)
MAX_DB_MEANING = "the paper's label: the IR spectrum's maximum + 120 dB, not a level at the listener"


def _read_actions(names: list[str], recordings_dir: str) -> list[tuple[str, dict]]:
    """``(name, profile row)`` of each ``--action`` from ``recordings_dir/action_profiles.parquet`` (calibrated
    profiles with an octave spectrum); a one-line error for a missing file or an unknown name (lists the known)."""
    from anavi.recordings.profiles import action_name, read_action_profiles

    prof = read_action_profiles(recordings_dir)
    rows = {action_name(r): r for r in prof.to_dict("records")
            if r.get("level_unit") == "dB SPL"}
    out = []
    for name in names:
        if name not in rows:
            raise ValueError(f"--action: unknown action {name!r} (known: {', '.join(rows) or 'none'}; "
                             "see `anavi actions`)")
        out.append((name, rows[name]))
    return out


def _print_action(name: str, profile: dict, checkpoint, rgb, direction: float, distance: float, depth) -> None:
    """The listener's predicted LAeq and LAFmax of one recorded action, dB(A), with what they are."""
    import numpy as np

    from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_tag, shortcut_level_db
    from anavi.models.predict import predict_one_gains

    gains = predict_one_gains(checkpoint, rgb, direction, distance, depth_m=depth)
    band = np.array([float(profile[f"band_laeq_1m_db_{band_tag(fc)}"]) for fc in GAIN_BANDS_HZ])
    laeq = float(shortcut_level_db(band, gains))
    lafmax = float(profile["lafmax_1m_db"]) + laeq - float(profile["laeq_1m_db"])
    print(f"{laeq:.1f} dB(A) LAeq, {lafmax:.1f} dB(A) LAFmax at the listener: {name} "
          f"({float(profile['laeq_1m_db']):.1f} dB(A) LAeq at 1 m; a steady-state octave-band estimate of the room's "
          f"effect on the recorded action, from {checkpoint[1].name}'s predicted gains)")


def _predict_grid_picture(args, checkpoint, path: str, image, dists, rgb, depth) -> None:
    """``--grid``: the heatmap over ``image`` (RGB or depth panorama, or None) at distances ``dists`` (m) from the
    model inputs ``rgb`` / ``depth``, and a table at round bearings."""
    import warnings

    import numpy as np

    from anavi.io import atomic_write_bytes
    from anavi.models.inputs import OutOfRangeWarning
    from anavi.models.pictures import grid_directions, prediction_grid_png
    from anavi.models.predict import predict_grid

    spec = checkpoint[1]
    width = max(1, round(image.shape[1] / 4)) if image is not None else 256
    dirs = grid_directions(width, args.grid_directions)
    grid = predict_grid(checkpoint, rgb, dirs, dists, depth_m=depth)
    span = f"{dists[0]:g} m" if len(dists) == 1 else f"{dists[0]:g}-{dists[-1]:g} m"
    source = f"sample {args.sample_id}" if args.sample_id else (args.panorama or args.depth or "no image")
    title = f"{spec.name}: predicted max dB at a listener {span} away\n{source} ({path})"
    atomic_write_bytes(Path(args.grid), prediction_grid_png(image, width, dists, grid, title))
    print(f"grid of {len(dirs)} directions x {len(dists)} distances ({span}): "
          f"{grid.min():.1f}-{grid.max():.1f} dB; wrote {args.grid}")
    rows = sorted({int(np.argmin(np.abs(dists - x))) for x in (1, 2, 4, 6, 8, 10)})
    bearings = np.arange(0.0, 360.0, 45.0)  # the table: round bearings, predicted exactly there
    with warnings.catch_warnings():  # the grid above has warned about these distances and directions already
        warnings.simplefilter("ignore", OutOfRangeWarning)
        table = predict_grid(checkpoint, rgb, bearings, dists[rows], depth_m=depth)
    print("  dist(m) \\ dir(deg) " + " ".join(f"{d:6.0f}" for d in bearings))
    for k, r in enumerate(rows):
        print(f"  {dists[r]:18.2f} " + " ".join(f"{v:6.1f}" for v in table[:, k]))
