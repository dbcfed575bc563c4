"""What vision adds, and what it costs: an ablation of the image models on a built project.

On a project built by ``make repro`` (``data/labels``, ``data/views``, ``data/pretrain``, ``data/evaluate``;
default: the repository's own ``data/``), trains model variants on the train split (early stopping on the val
split) with ``--seeds`` seeds each and scores them on the test split against the claims' reference (the
distance-only model of lowest validation MAE that ``evaluate`` chose, its test predictions read from
``data/evaluate/predictions.parquet``) with the claims' statistics (:mod:`anavi.evaluation.claims`): the MAE
ratio R of the seed with the best validation loss, its studentised scene-bootstrap 95 % interval, the exact
sign-flip p value over scenes and k of N scenes better, on all test pairs and on the pairs without line of
sight; a pair and its reciprocal copy are one unit.  The variants are not pre-registered: no Holm family,
no verdicts.

* architecture: the paper's global-feature ANP (``pano``, ``pano_depth``) vs the direction-aware ``look_*``;
* weights: the encoder at its seeded random initialisation (``none``) vs pretrained on the renders (``sim``,
  the pretrain stage's ``encoder.pt``); both frozen;
* auxiliary geometry targets (``look_*``): ``aux_weight`` 0.3 vs 0;
* data size: the look RGB-D model on 1/3 of the train scenes.

It also times the pretrain stage's encoder: training steps per second at the pretrain resolution and
frozen-feature extraction.

Run from the repository root: ``.venv/bin/python benchmarks/bench_vision.py [--project DIR] [--seeds 3]``
(about 20 minutes on 2 cores with 3 seeds; features of ``sim`` encoders come from the project's cache);
``--quick`` for a smoke run (printed only).  Writes the ``vision`` section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _results import machine, update_section  # noqa: E402


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


LOOK = {"epochs": 30, "patience": 10, "batch_size": 128, "lr": 0.003, "lr_step_epochs": 6, "lr_gamma": 0.5}
PAPER = {"epochs": 60, "patience": 15}
VARIANTS = [  # (row name, spec fields)
    ("pano, sim", {"name": "pano", "weights": "sim", **PAPER}),
    ("pano_depth, sim", {"name": "pano_depth", "weights": "sim", **PAPER}),
    ("look_rgb, sim, aux", {"name": "look_rgb", "weights": "sim", "aux_weight": 0.3, **LOOK}),
    ("look_rgb, sim, no aux", {"name": "look_rgb", "weights": "sim", **LOOK}),
    ("look_depth, random, aux", {"name": "look_depth", "weights": "none", "aux_weight": 0.3, **LOOK}),
    ("look_depth, sim, aux", {"name": "look_depth", "weights": "sim", "aux_weight": 0.3, **LOOK}),
    ("look_depth, sim, no aux", {"name": "look_depth", "weights": "sim", **LOOK}),
    ("look_rgbd, sim, aux", {"name": "look_rgbd", "weights": "sim", "aux_weight": 0.3, **LOOK}),
    ("look_rgbd, sim, no aux", {"name": "look_rgbd", "weights": "sim", **LOOK}),
    ("look_rgbd, sim, aux, 1/3 of the train scenes", {"name": "look_rgbd", "weights": "sim", "aux_weight": 0.3,
                                                      "train_fraction": 1 / 3, **LOOK}),
]


def _fmt(c: dict) -> str:
    lo, hi = c["ci95"]
    return (f"{c['ratio']:.3f} [{lo:.3f}, {hi:.3f}] | {c['p_sign']:.3f} | {c['scenes_better']} of "
            f"{c['n_scenes']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--project", default=str(ROOT), help="folder holding data/ (default: the repository)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per learned variant (default 3)")
    ap.add_argument("--quick", action="store_true", help="3 variants, 3 epochs, 1 seed, printed only")
    args = ap.parse_args()
    project = Path(args.project).resolve()
    os.chdir(project)  # weights: sim reads data/pretrain/encoder.pt; the feature cache is .anavi/cache
    import torch

    from anavi.config import ModelSpec
    from anavi.evaluation.claims import compare, pair_errors
    from anavi.io import read_table
    from anavi.models.data import AnpDataset, load_split
    from anavi.models.nets import IMAGE_MODELS
    from anavi.models.predict import load_checkpoint, predict
    from anavi.models.train import train_model
    from anavi.schemas import PREDICTIONS
    from anavi.stages.train import train_scenes

    torch.set_num_threads(2)
    t_all = time.perf_counter()
    claims = json.loads(Path("data/evaluate/evaluation.json").read_text())["claims"]
    ref = claims["reference"]
    labels = {s: load_split("data/labels", "data/views", s) for s in ("train", "val", "test")}
    test_labels = labels["test"][0]
    sids = test_labels.column("sample_id").to_pylist()
    true = test_labels.column("max_db").to_numpy()
    scenes = test_labels.column("scene_id").to_pylist()
    nlos = ~test_labels.column("line_of_sight").to_numpy(zero_copy_only=False).astype(bool)
    pred_tab = read_table("data/evaluate/predictions.parquet", PREDICTIONS).to_pandas()
    ref_pred = pred_tab[pred_tab.model == ref].set_index("sample_id").pred_db.reindex(sids).to_numpy()
    if np.isnan(ref_pred).any():
        raise SystemExit(f"data/evaluate/predictions.parquet: {ref} does not cover the test split")
    sid_a, sc_a = np.asarray(sids, dtype=object), np.asarray(scenes, dtype=object)

    def errors(pred: np.ndarray, mask: np.ndarray):
        return pair_errors(sid_a[mask], sc_a[mask], np.abs(np.clip(pred[mask], 0, 128) - np.clip(true[mask], 0, 128)))

    everything = np.ones(len(true), dtype=bool)
    ref_err = {"all": errors(ref_pred, everything), "nlos": errors(ref_pred, nlos)}

    def fit(spec: ModelSpec) -> tuple[np.ndarray, float, float]:
        """(test predictions dB, validation loss, seconds) of one spec."""
        t0 = time.perf_counter()
        vis = spec.name in IMAGE_MODELS
        tr = AnpDataset(train_scenes(labels["train"][0], spec), labels["train"][1] if vis else None, spec)
        va = AnpDataset(labels["val"][0], labels["val"][1] if vis else None, spec)
        te = AnpDataset(labels["test"][0], labels["test"][1] if vis else None, spec)
        with tempfile.TemporaryDirectory() as d:
            res = train_model(spec, tr, va, d, device="cpu", progress=False)
            model, _ = load_checkpoint(Path(d) / "best.pt")
            return predict(model, te, device="cpu"), res["best_val_loss"], time.perf_counter() - t0

    rows = []
    variants = VARIANTS[:3] if args.quick else VARIANTS
    n_seeds = 1 if args.quick else args.seeds
    for k_var, (name, fields) in enumerate(variants):
        fields = {**fields, **({"epochs": 3} if args.quick else {})}
        runs = []
        for k in range(n_seeds):
            _log(f"{name}: seed {42 + k} ...")
            runs.append(fit(ModelSpec(frozen=True, seed=42 + k, **fields)))
        maes = np.array([float(np.mean(np.abs(p - true))) for p, _, _ in runs])
        best = min(runs, key=lambda r: r[1])[0]
        comp = {part: compare(name, ref, errors(best, mask), ref_err[part],
                              np.random.default_rng([0, k_var, i])).to_dict()
                for i, (part, mask) in enumerate((("all", everything), ("nlos", nlos)))}
        rows.append((name, maes, comp, sum(r[2] for r in runs)))
    ref_all, ref_nlos = ref_err["all"].abs_err_db.mean(), ref_err["nlos"].abs_err_db.mean()
    lines = [f"Written by `benchmarks/bench_vision.py`.  Machine: {machine()}; project `{project.name}`: "
             f"{len(ref_err['all'].pair_id)} test pairs ({len(true)} samples with the reciprocal copies) of "
             f"{len(set(scenes))} scenes, {len(ref_err['nlos'].pair_id)} pairs without line of sight; total run "
             f"{time.perf_counter() - t_all:.0f} s.  Frozen encoders, {n_seeds} seeds per variant.",
             "",
             f"Reference: `{ref}` (the claims' reference, chosen on validation: {claims.get('reference_why', '')}), "
             f"test MAE {ref_all:.2f} dB over pairs ({ref_nlos:.2f} without line of sight).",
             "",
             "| variant | test MAE (dB), mean ± sd over seeds | R (best-val seed) [95 % CI] | sign-flip p | scenes "
             "better | R without line of sight [95 % CI] | p | scenes better | train s |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, maes, comp, secs in rows:
        sd = maes.std(ddof=1) if len(maes) > 1 else 0.0
        lines.append(f"| {name} | {maes.mean():.2f} ± {sd:.2f} | {_fmt(comp['all'])} | {_fmt(comp['nlos'])} | "
                     f"{secs:.0f} |")
    lines += ["", "R: the variant's MAE over pairs / the reference's (< 1: more accurate); the interval: "
              "studentised scene-cluster bootstrap (anavi.evaluation.claims.ratio_interval), unadjusted: these "
              "variants are not pre-registered.  MAE over seeds: per-sample test MAE of each seed.",
              "", _pretrain_timing()]
    body = "\n".join(lines)
    print(body)
    if not args.quick:
        update_section("vision", "Vision against distance: the ablation of the image models", body)


def _pretrain_timing() -> str:
    """Training steps of the pretrain network and frozen-feature extraction, images per second."""
    import torch

    from anavi.models.nets import LookNet
    from anavi.models.pretrain import PretrainNet

    torch.manual_seed(0)
    net = PretrainNet()
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    x = torch.randn(32, 4, 64, 256)
    times = []
    for _ in range(4):
        t0 = time.perf_counter()
        d, c = net(x)
        loss = d.mean() + c.mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    look = LookNet("look_rgbd", image_height=64).eval()
    with torch.no_grad():
        t0 = time.perf_counter()
        look.encode(torch.randn(64, 4, 64, 256))
        enc = time.perf_counter() - t0
    step = float(np.median(times[1:]))
    return (f"Pretrain network (ResNet-18 + decoder, 64 x 256 px, batch 32, 2 threads): {32 / step:.1f} panoramas/s "
            f"training ({step:.2f} s per step); frozen LookNet features: {64 / enc:.1f} panoramas/s.")


if __name__ == "__main__":
    main()
