"""The ``cmd_<command>`` functions of ``anavi``: one per pipeline stage that prints more than where it wrote
(:func:`cmd_stage` runs the others: their registry entry's flow), and ``scenes import``,
``materials fit``, ``views export``, ``plan`` (the stage or one ``--scene`` query), ``pipeline`` and
``run-deployment`` (``predict`` is :mod:`anavi.cli.predict`).

Each imports its stage's code inside the function (a fast ``anavi --help``; ``tests/code_deps.py`` reads a stage's
code from these imports).
"""

from __future__ import annotations

from pathlib import Path

from anavi.cli import runtime
from anavi.cli.runtime import _facts, _params, _run
from anavi.stages.registry import STAGES


# A stage command returns (its output folder, the facts of this run): main writes the run record.
def cmd_stage(args) -> tuple[str, dict]:
    """``anavi <stage>`` of a stage with no ``cmd_<stage>`` of its own: its registry entry's flow, with the folders
    of its options (:data:`anavi.stages.registry.STAGES`)."""
    from flows.runner import import_dotted

    st = STAGES[args.command]
    folders = {inp.param: getattr(args, inp.option) for inp in st.inputs if inp.cli and inp.flow}
    _run(import_dotted(st.flow), params_path=args.params, out_dir=args.out, **folders)
    print(f"anavi {st.name}: wrote {args.out}")
    return args.out, {}


def cmd_scenes(args) -> tuple[str, dict]:
    from flows.scenes import scenes

    _run(scenes, params_path=args.params, out_dir=args.out, root=str(Path.cwd()))
    print(f"anavi scenes: wrote {args.out}/scenes.parquet")
    return args.out, {}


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


def cmd_materials_fit(args) -> None:
    import math

    from anavi.cli.materials import fit_scene_materials

    params = _params(args)
    r = fit_scene_materials(args.scene, args.source, args.receiver, args.measured, args.out, params.scenes.imports,
                            params.rir, metric=args.metric, table_out=args.table, calls=args.calls, rays=args.rays,
                            max_iter=args.max_iter, tolerance=args.tolerance, frame=args.frame, root=Path.cwd())

    def fmt(v: float, err: float) -> str:
        return f"{v:8.2f}  ({err:+6.1f})" if math.isfinite(v) else "    > IR  (   n/a)"

    print(f"anavi materials fit: {args.scene} ({r['volume_m3']:.1f} m3, {r['area_m2']:.1f} m2 seen from the "
          f"source), {r['checks']} engine checks, {'converged' if r['converged'] else 'NOT converged'}")
    print("  band_hz  measured_s  before_s  (err %)   after_s  (err %)  factor   (> IR: the decay outlasts the "
          "simulated IR)")
    for row in r["rows"]:
        print(f"  {row['band_hz']:7g}  {row['measured_s']:10.2f}  {fmt(row['before_s'], row['before_error_pct'])}  "
              f"{fmt(row['after_s'], row['after_error_pct'])}  {row['factor']:6.3f}")
    if not r["converged"]:
        print(f"  not within --tolerance in every band; the best of the checks is written. The engine's "
              f"rir.rlr.frequency_bands ({params.rir.rlr.frequency_bands}) mix neighbouring octaves (8 resolves "
              "them better); more --calls or --rays lower the noise")
    if r["unreachable"]:
        print(f"  bands {', '.join(f'{b:g}' for b in r['unreachable'])} Hz: the materials cannot absorb enough "
              "(the factor hit its bound)")
    print(f"  wrote {r['out']} (the mapping with fitted coefficients) and {r['table']}")


def cmd_rir(args) -> tuple[str, dict]:
    from flows.rir import rir

    summary = _run(rir, params_path=args.params, poses_dir=args.poses, scenes_dir=args.scenes, out_dir=args.out)
    print(f"anavi rir: wrote {summary['n_rows']} IRs of {summary['n_samples']} samples to {args.out} "
          f"({summary['n_chunks_computed']} chunks computed, {summary['n_chunks_cached']} from cache; "
          f"engine {summary['engine_s']:.0f} s on {summary['workers']} workers in a {summary['fan_out_s']:.0f} s "
          f"fan-out)")
    return args.out, _facts(summary, "n_chunks_cached", "n_chunks_computed", "seconds", "engine_s", "unit_s",
                            "workers", "fan_out_s", "fan_out_vs_engine")


def cmd_labels(args) -> tuple[str, dict]:
    from flows.labels import labels

    summaries = _run(labels, params_path=args.params, rir_dir=args.rir, poses_dir=args.poses, out_dir=args.out)
    n = sum(s["n_samples"] for s in summaries)
    bad = sum(len(s["rejected"]) for s in summaries)
    print(f"anavi labels: wrote {n} labelled samples to {args.out}" + (f" ({bad} IRs rejected)" if bad else ""))
    return args.out, {}


def cmd_views(args) -> tuple[str, dict]:
    from flows.views import views

    summary = _run(views, params_path=args.params, scenes_dir=args.scenes, poses_dir=args.poses, out_dir=args.out)
    print(f"anavi views: wrote {summary['n_views']} panoramas to {args.out} "
          f"({summary['n_chunks_computed']} chunks rendered, {summary['n_chunks_cached']} from cache)")
    return args.out, _facts(summary, "n_chunks_cached", "n_chunks_computed", "seconds")


def cmd_recordings(args) -> tuple[str, dict]:
    from flows.recordings import recordings

    summary = _run(recordings, params_path=args.params, manifest=args.manifest, out_dir=args.out, root=str(Path.cwd()))
    extra = f", {summary['comparison']['n_rows']} compared" if "comparison" in summary else ""
    print(f"anavi recordings: wrote {summary['n_ok']} of {summary['n_rows']} recordings to {args.out} "
          f"({summary['n_errors']} errors, {len(summary['flagged'])} flagged, "
          f"{summary['n_action_profiles']} action profiles{extra}; see {args.out}/summary.json)")
    return args.out, _facts(summary, "seconds")


def cmd_maps(args) -> tuple[str, dict]:
    from flows.maps import maps

    summary = _run(maps, params_path=args.params, scenes_dir=args.scenes, poses_dir=args.poses, out_dir=args.out)
    print(f"anavi maps: wrote {summary['n_maps']} maps of {summary['n_scenes']} test scenes "
          f"({summary['n_cells']} cells with panoramas) to {args.out} in {summary['seconds']:.0f} s "
          f"({summary['n_units_cached']} of {summary['n_units']} units from cache)")
    return args.out, _facts(summary, "n_units_cached", "n_units_computed", "timings", "plan_s", "seconds")


def cmd_pretrain(args) -> tuple[str, dict]:
    if runtime._API is not None:  # a configured Prefect API: the pretrain flow, seen in the UI
        from flows.pretrain import pretrain

        s = _run(pretrain, params_path=args.params, views_dir=args.views, out_dir=args.out,
                 progress=not args.no_progress)
    else:  # the function the flow runs, without starting a temporary server (see flows/pretrain.py)
        from flows.pretrain import run_pretrain

        s = run_pretrain(_params(args).pretrain, args.views, args.out, progress=not args.no_progress)
    m = s["metrics"]
    print(f"anavi pretrain: {s['n_train_panoramas']} panoramas; validation from RGB alone: depth MAE "
          f"{m['val_depth_mae_m']:.2f} m (trivial {m['val_depth_mae_m_trivial']:.2f} m), category accuracy "
          f"{m['val_category_acc']:.3f} (trivial {m['val_category_acc_trivial']:.3f}); wrote {args.out}/encoder.pt")
    return args.out, _facts(s, "seconds")


def cmd_train(args) -> tuple[str, dict]:
    out = args.out or f"{STAGES['train'].out}/{args.model}"
    if runtime._API is not None:  # a configured Prefect API: the train flow, seen in the UI
        from flows.train import train

        s = _run(train, model=args.model, params_path=args.params, labels_dir=args.labels, views_dir=args.views,
                 out_dir=out, device=args.device, progress=not args.no_progress)
    else:  # the function the flow runs, without starting a temporary server (see flows/train.py)
        from anavi.stages.train import train_run

        s = train_run(args.model, _params(args).train, Path(args.labels).resolve(), Path(args.views).resolve(),
                      Path(out).resolve(), device=args.device, progress=not args.no_progress)
    print(f"anavi train: {args.model} ({s['model']}) best epoch {s['best_epoch']}, val MAE "
          f"{s['best_val_mae_db']:.2f} dB on {s['n_val']} samples; wrote {out}/best.pt")
    return out, _facts(s, "resumed", "epochs_run", "train_samples_per_s", "seconds_data", "seconds_train",
                       "epoch_seconds")


def cmd_views_export(args) -> None:
    from anavi.stages.views import export_view

    written = export_view(args.views, args.scene_id, args.pose_id, args.out)
    print(f"anavi views export: wrote {len(written)} files of {args.pose_id} to {args.out}: "
          + ", ".join(p.name for p in written))


def _xy_arg(text: str, name: str, extra: int = 0) -> list[float]:
    """``x,y`` (plus up to ``extra`` more numbers) of a plan option, as floats; ValueError naming the option."""
    parts = [t.strip() for t in str(text).split(",")]
    try:
        vals = [float(t) for t in parts]
    except ValueError:
        vals = []
    if not 2 <= len(vals) <= 2 + extra:
        form = "x,y" + ",weight" * extra
        raise ValueError(f"{name} must be {form} (numbers, m), got {text!r}")
    return vals


def cmd_plan(args) -> tuple[str, dict] | None:
    if args.scene is None:
        if any(v for v in (args.start, args.goal, args.listener)):
            raise ValueError("--start, --goal and --listener plan one query: give --scene too")
        from flows.plan import plan

        out = args.out or STAGES["plan"].out
        s = _run(plan, params_path=args.params, poses_dir=args.poses, maps_dir=args.maps, train_dir=args.train,
                 recordings_dir=args.recordings, out_dir=out)
        parts = [f"{k} {v['d_exposure_db_mean']:+.1f} dB exposure, {v['time_overhead_pct_mean']:+.0f}% time"
                 for k, v in s["sources"].items()]
        print(f"anavi plan: {s['n_triples']} triples judged by the simulator at lambda {s['noise_lambda']:g}: "
              + "; ".join(parts) + f"; wrote {out}")
        return out, _facts(s, "seconds", "timings")
    from anavi.planning import Listener
    from anavi.stages.plan import plan_query

    params = _params(args)
    if args.start is None or args.goal is None or not args.listener:
        raise ValueError("a plan query needs --start x,y, --goal x,y and at least one --listener x,y[,weight]")
    listeners = []
    for k, text in enumerate(args.listener):
        v = _xy_arg(text, f"--listener {k}", extra=1)
        listeners.append(Listener((v[0], v[1]), v[2] if len(v) > 2 else 1.0, None, f"L{k}"))
    lam = None
    if args.noise_lambda is not None:
        try:
            lam = float(args.noise_lambda)
        except ValueError:
            raise ValueError(f"--lambda must be a number, got {args.noise_lambda!r}") from None
    limit = None
    if args.limit is not None:
        try:
            limit = float(args.limit)
        except ValueError:
            raise ValueError(f"--limit must be a number (dB), got {args.limit!r}") from None
    picture = args.out or f"plan-{args.scene}.png"
    q = plan_query(args.scene, _xy_arg(args.start, "--start"), _xy_arg(args.goal, "--goal"), listeners, params.plan,
                   max_step_m=params.poses.max_step_m, listener_height_m=params.poses.listener_height_m,
                   cost=args.cost, noise_lambda=lam, preset=args.preset, limit_db=limit, poses_dir=args.poses,
                   maps_dir=args.maps, train_dir=args.train, recordings_dir=args.recordings, picture=picture)
    what = f"preset {q['preset']}" if q["preset"] else f"lambda {q['noise_lambda']:g}"
    unit = q["level_unit"]
    lim = f", limit {q['limit_db']:g} {unit}" if q["limit_db"] is not None else ""
    sound = f" (the listener's {unit} of {params.plan.action})" if unit == "dB(A)" else " (the paper's dB arithmetic)"
    print(f"anavi plan: {args.scene}, {q['source']} cost, {what}{lim}{sound}")
    for name in ("shortest", "quiet"):
        p, n = q[name], q["noise"][name]
        shares = ", ".join(f"{k} {100 * v:.0f}%" for k, v in p.action_shares().items() if v > 0)
        lv = "; ".join(f"{li.name}: exposure {e:.1f} dB, Leq {lq:.1f} {unit}, peak {pk:.1f} {unit}"
                       for li, e, lq, pk in zip(q["listeners"], n.exposure_db, n.leq_db, n.peak_db))
        print(f"  {name:8s} {p.time_s:6.1f} s {p.length_m:5.1f} m ({shares}) | {lv}")
    print(f"  wrote {picture}")


def cmd_actions(args) -> None:
    """``anavi actions``: the action profiles with their octave spectra (:func:`anavi.recordings.format_actions`)."""
    from anavi.recordings.profiles import format_actions, read_action_profiles

    print(format_actions(read_action_profiles(args.recordings)).rstrip())


def cmd_evaluate(args) -> tuple[str, dict]:
    from flows.evaluate import evaluate

    m = _run(evaluate, params_path=args.params, labels_dir=args.labels, views_dir=args.views, poses_dir=args.poses,
             train_dir=args.train, maps_dir=args.maps, scenes_dir=args.scenes, rir_dir=args.rir,
             recordings_dir=args.recordings, out_dir=args.out)
    print(f"anavi evaluate: {len(m['models'])} models on {m.get('n_pairs')} {_params(args).evaluate.split} pairs "
          f"({m['n_scenes']} scenes){_claims_line(m)}; wrote {args.out}/metrics.json")
    li = m.get("listener")
    if li:
        parts = [f"{a} shortcut {e['shortcut']['mae_db']:.2f} dB" + (
            f", {li['best']} {e['models'][li['best']]['mae_laeq_db']:.2f} dB" if li.get("best") in e["models"] else "")
            for a, e in li["actions"].items() if "shortcut" in e]
        print(f"  listener dB(A), LAeq MAE against exact convolution: {'; '.join(parts)}")
    return args.out, m.get("run", {})


def _claims_line(m: dict) -> str:
    """``; reference R: model R [low, high] verdict, ...`` of the pre-registered claims (empty without them)."""
    cl = m.get("claims")
    if not cl:
        return ""
    parts = [f"{r} R {c['ratio']:.3f} [{c['ci95'][0]:.3f}, {c['ci95'][1]:.3f}] {c['verdict'].replace('_', ' ')}"
             for r, c in cl["all_pairs"]["comparisons"].items() if c["ci95"][0] is not None]
    return f"; reference {cl['reference']} (chosen on val)" + (": " + ", ".join(parts) if parts else "")


def cmd_ablations(args) -> None:
    from flows.ablations import ablations

    r = _run(ablations, params_path=args.params, overlay_path=args.overlay, labels_dir=args.labels,
             views_dir=args.views, poses_dir=args.poses, train_dir=args.train, out_dir=args.out,
             progress=not args.no_progress)
    others = (r["metrics"].get("claims") or {}).get("others") or {}
    ref = (r["metrics"].get("claims") or {}).get("reference")
    print(f"anavi ablations: {len(r['models'])} models trained and evaluated against {ref}: "
          + ", ".join(f"{k} R {others[k]['ratio']:.3f}" for k in r["models"] if k in others)
          + f"; wrote {args.out}/evaluate (run `anavi report` to add them to the report)")


def cmd_report(args) -> tuple[str, dict]:
    from flows.report import report

    w = _run(report, params_path=args.params, evaluate_dir=args.evaluate, train_dir=args.train,
             recordings_dir=args.recordings, plan_dir=args.plan, labels_dir=args.labels, pretrain_dir=args.pretrain,
             ablations_dir=args.ablations, out_dir=args.out)
    print(f"anavi report: {len(w['sections'])} sections, {len(w['figures'])} figures; "
          f"open {Path(args.out) / w['report_html']} (markdown: {Path(args.out) / w['report_md']})")
    return args.out, _facts(w, "seconds")


def cmd_pipeline(args) -> None:
    from flows.pipeline import pipeline

    if Path(args.params).resolve() != Path("params.yaml").resolve():
        raise ValueError(f"--params {args.params}: the pipeline runs dvc.yaml, which reads params.yaml")
    s = _run(pipeline, root=str(Path.cwd()), stages=args.stages or None, force=args.force)
    ran = [name for r in s["stages"].values() for name in r["ran"]]
    print(f"anavi pipeline: {len(s['stages'])} stages in {s['seconds']:.0f} s; DVC ran "
          f"{len(ran)} ({', '.join(ran) or 'all up to date'})")


def cmd_run_deployment(args) -> None:
    from flows.deployments import parse_parameters, run_deployment

    state = run_deployment(args.name, parse_parameters(args.param), timeout_s=args.timeout)
    print(f"anavi run-deployment: {args.name}: flow run {state['flow_run_name']} {state['state']}"
          + (f" ({state['message']})" if state["message"] else "") + f"; {state['url']}")
    if not state["final"]:
        raise RuntimeError(f"flow run {state['flow_run_name']} is still {state['state']} after {args.timeout:g} s "
                           "(is a worker of its work pool running?)")
    if state["state"] != "COMPLETED":
        raise RuntimeError(f"flow run {state['flow_run_name']} ended {state['state']}: {state['message']}")


def cmd_schema(args) -> None:
    from anavi.schema_docs import describe_table, list_tables

    print(list_tables() if args.table is None else describe_table(args.table))
