"""The ``anavi`` command: one subcommand per pipeline stage (argument parsing only).

Each stage subcommand reads ``params.yaml`` (``--params``), runs its Prefect flow and writes its
``data/<stage>/`` folder.  Errors in the input are printed as one line naming the file, row or field,
and the command exits with status 2 leaving no partial output.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

EXIT_BAD_INPUT = 2


def _environment() -> None:
    """Quiet, local defaults for Prefect and DVC (a user's own settings win)."""
    os.environ.setdefault("PREFECT_SERVER_ANALYTICS_ENABLED", "false")
    os.environ.setdefault("DO_NOT_TRACK", "1")
    os.environ.setdefault("DVC_NO_ANALYTICS", "1")
    os.environ.setdefault("PREFECT_HOME", str(Path.cwd() / ".prefect"))
    # Prefect's own logs (task tracebacks) stay quiet: anavi prints one line per error itself.
    os.environ.setdefault("PREFECT_LOGGING_LEVEL", "CRITICAL")
    os.environ.setdefault("PREFECT_LOGGING_TO_API_ENABLED", "false")
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "warning")


def _logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
    )
    for noisy in ("distributed", "trimesh", "matplotlib", "PIL", "asyncio", "httpx", "EventsWorker"):
        logging.getLogger(noisy).setLevel(logging.WARNING)


def _params(args):
    from anavi.config import load_params

    return load_params(args.params)


# ------------------------------------------------------------------------------------------ commands
def cmd_scenes(args) -> None:
    from flows.scenes import run_scenes

    run_scenes(_params(args).scenes, args.out, root=Path.cwd())
    print(f"anavi scenes: wrote {args.out}/scenes.parquet")


def cmd_scenes_import(args) -> None:
    from anavi.config import ImportSpec
    from anavi.stages import import_meshes

    if args.scene_id and len(args.paths) > 1:
        raise ValueError("--scene-id names one scene: give a single PATH with it")
    specs = [
        ImportSpec(path=p, scene_id=args.scene_id, split=args.split, units=args.units,
                   unit_scale=args.unit_scale, up_axis=args.up_axis, mapping=args.mapping,
                   default_category=args.default_category)
        for p in args.paths
    ]
    import_meshes(specs, params_path=args.params, copy_to=args.copy_to, register=not args.dry_run)


def cmd_poses(args) -> None:
    from flows.poses import run_poses

    run_poses(_params(args).poses, args.scenes, args.out)
    print(f"anavi poses: wrote {args.out}")


def cmd_rir(args) -> None:
    from flows.rir import run_rir

    summary = run_rir(_params(args).rir, args.poses, args.scenes, args.out)
    print(f"anavi rir: wrote {summary['n_rows']} IRs of {summary['n_samples']} samples to {args.out} "
          f"({summary['n_chunks_computed']} chunks computed, {summary['n_chunks_cached']} from cache)")


def cmd_labels(args) -> None:
    from flows.labels import run_labels

    summaries = run_labels(_params(args).labels, args.rir, args.out)
    n = sum(s["n_samples"] for s in summaries)
    bad = sum(len(s["rejected"]) for s in summaries)
    print(f"anavi labels: wrote {n} labelled samples to {args.out}" + (f" ({bad} IRs rejected)" if bad else ""))


def cmd_views(args) -> None:
    from flows.views import run_views

    params = _params(args)
    summary = run_views(params.views, params.poses, params.rir.reciprocity, args.scenes, args.poses, args.out)
    print(f"anavi views: wrote {summary['n_views']} panoramas to {args.out} "
          f"({summary['n_chunks_computed']} chunks rendered, {summary['n_chunks_cached']} from cache)")


# ---------------------------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="anavi", description=__doc__.splitlines()[0])
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--traceback", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("scenes", help="build procedural scenes and imported meshes into data/scenes")
    p.add_argument("--out", default="data/scenes")
    p.set_defaults(func=cmd_scenes)
    ssub = p.add_subparsers(dest="scenes_command")
    imp = ssub.add_parser(
        "import",
        help="check real meshes (OBJ/PLY/GLB/STL), copy them under data/imports and list them in "
        "params.yaml scenes.imports so that `dvc repro` builds them",
    )
    imp.add_argument("paths", nargs="+", metavar="PATH")
    imp.add_argument("--split", default="test", choices=["train", "val", "test"])
    imp.add_argument("--units", choices=["m", "cm", "mm", "in", "ft"], default=None)
    imp.add_argument("--unit-scale", type=float, default=None, help="factor to metres (instead of --units)")
    imp.add_argument("--up-axis", default="z", choices=["x", "y", "z", "-x", "-y", "-z"], help="the file's up axis")
    imp.add_argument("--mapping", default=None, help="YAML mapping of the file's names to mpcat40 categories")
    imp.add_argument("--default-category", default="auto",
                     help="category of unmapped names; 'auto' classifies floor/ceiling/wall by normals")
    imp.add_argument("--scene-id", default=None)
    imp.add_argument("--copy-to", default="data/imports", help="folder the meshes are copied into")
    imp.add_argument("--dry-run", action="store_true", help="check and report only; change nothing")
    imp.set_defaults(func=cmd_scenes_import)

    p = sub.add_parser("poses", help="navigability grids and robot/listener samples into data/poses")
    p.add_argument("--scenes", default="data/scenes")
    p.add_argument("--out", default="data/poses")
    p.set_defaults(func=cmd_poses)

    p = sub.add_parser("rir", help="room impulse responses of every robot/listener pair into data/rir")
    p.add_argument("--poses", default="data/poses")
    p.add_argument("--scenes", default="data/scenes")
    p.add_argument("--out", default="data/rir")
    p.set_defaults(func=cmd_rir)

    p = sub.add_parser("labels", help="max-dB labels and acoustic parameters of every IR into data/labels")
    p.add_argument("--rir", default="data/rir")
    p.add_argument("--out", default="data/labels")
    p.set_defaults(func=cmd_labels)

    p = sub.add_parser("views", help="RGB/depth/id panoramas at every robot position into data/views")
    p.add_argument("--scenes", default="data/scenes")
    p.add_argument("--poses", default="data/poses")
    p.add_argument("--out", default="data/views")
    p.set_defaults(func=cmd_views)
    return parser


def main(argv: list[str] | None = None) -> int:
    _environment()
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verbose:
        os.environ["PREFECT_LOGGING_LEVEL"] = "INFO"
    _logging(args.verbose)
    t0 = time.perf_counter()
    try:
        args.func(args)
    except KeyboardInterrupt:
        print(f"anavi {args.command}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, KeyError) as err:
        if args.traceback:
            raise
        msg = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        print(f"anavi {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:
        if args.traceback:
            raise
        msg = str(err).strip().splitlines()[0] if str(err).strip() else ""
        print(f"anavi {args.command}: failed: {type(err).__name__}: {msg} (re-run with --traceback)",
              file=sys.stderr)
        return 1
    logging.getLogger("anavi").info("anavi %s finished in %.1f s", args.command, time.perf_counter() - t0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
