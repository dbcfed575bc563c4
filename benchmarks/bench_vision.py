"""What vision adds, and what it costs: an ablation of the image models on a built project.

On a project built by ``make repro`` (``data/labels``, ``data/views``, ``data/pretrain``; default: the
repository's own ``data/``), trains model variants on the train split (early stopping on the val split)
and scores them on the test split against DisLinReg with the scene bootstrap of the evaluate stage:

* architecture: the paper's global-feature ANP (``pano``, ``pano_depth``, ``pano_rgbd``) vs the
  direction-aware ``look_*`` models;
* weights: the encoder at its seeded random initialisation (``none``) vs pretrained on the renders
  (``sim``, the pretrain stage's ``encoder.pt``); both frozen;
* auxiliary geometry targets (``look_*``): ``aux_weight`` 0.3 vs 0;
* data size: the look RGB-D model on 1/3 and 2/3 of the train scenes;

plus the references: DisLinReg, OracleGeometry (distance + the map's geometry).  Each learned variant is
trained with ``--seeds`` seeds; the table gives the mean test MAE over seeds, its spread, the MAE on
pairs without line of sight, and the scene-bootstrap 95 % interval of the gain over DisLinReg of the
seed with the best validation loss.  It also times the pretrain stage's encoder: training steps per
second at the pretrain resolution and frozen-feature extraction.

Run from the repository root: ``.venv/bin/python benchmarks/bench_vision.py [--project DIR]`` (about 15
minutes on 2 cores); ``--quick`` for a smoke run (printed only).  Writes the ``vision`` section of RESULTS.md.
"""

from __future__ import annotations

import argparse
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


VARIANTS = [  # (row name, spec fields)
    ("pano, random", {"name": "pano", "weights": "none"}),
    ("pano, sim", {"name": "pano", "weights": "sim"}),
    ("pano_depth, random", {"name": "pano_depth", "weights": "none"}),
    ("pano_depth, sim", {"name": "pano_depth", "weights": "sim"}),
    ("pano_rgbd, sim", {"name": "pano_rgbd", "weights": "sim"}),
    ("look_rgb, random, aux", {"name": "look_rgb", "weights": "none", "aux_weight": 0.3}),
    ("look_rgb, sim, no aux", {"name": "look_rgb", "weights": "sim"}),
    ("look_rgb, sim, aux", {"name": "look_rgb", "weights": "sim", "aux_weight": 0.3}),
    ("look_depth, random, aux", {"name": "look_depth", "weights": "none", "aux_weight": 0.3}),
    ("look_depth, sim, no aux", {"name": "look_depth", "weights": "sim"}),
    ("look_depth, sim, aux", {"name": "look_depth", "weights": "sim", "aux_weight": 0.3}),
    ("look_rgbd, sim, no aux", {"name": "look_rgbd", "weights": "sim"}),
    ("look_rgbd, sim, aux", {"name": "look_rgbd", "weights": "sim", "aux_weight": 0.3}),
    ("look_rgbd, sim, aux, 1/3 of the train scenes", {"name": "look_rgbd", "weights": "sim", "aux_weight": 0.3,
                                                      "train_fraction": 1 / 3}),
    ("look_rgbd, sim, aux, 2/3 of the train scenes", {"name": "look_rgbd", "weights": "sim", "aux_weight": 0.3,
                                                      "train_fraction": 2 / 3}),
]
LOOK_TRAINING = {"epochs": 60, "patience": 15, "batch_size": 128, "lr": 0.003}
PAPER_TRAINING = {"epochs": 60, "patience": 15}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--project", default=str(ROOT), help="folder holding data/ (default: the repository)")
    ap.add_argument("--seeds", type=int, default=2, help="seeds per learned variant (default 2)")
    ap.add_argument("--quick", action="store_true", help="3 variants, 3 epochs, printed only")
    args = ap.parse_args()
    project = Path(args.project).resolve()
    os.chdir(project)  # weights: sim reads data/pretrain/encoder.pt; the feature cache is .anavi/cache
    import torch

    from anavi.config import ModelSpec
    from anavi.evaluation.metrics import baseline_comparison, summary
    from anavi.models.data import AnpDataset, load_split
    from anavi.models.nets import IMAGE_MODELS
    from anavi.models.predict import predict
    from anavi.models.train import train_model
    from anavi.stages.train import train_scenes

    torch.set_num_threads(2)
    t_all = time.perf_counter()
    labels = {s: load_split("data/labels", "data/views", s) for s in ("train", "val", "test")}
    test_labels = labels["test"][0]
    true = test_labels.column("max_db").to_numpy()
    scenes = np.asarray(test_labels.column("scene_id").to_pylist(), dtype=object)
    nlos = ~test_labels.column("line_of_sight").to_numpy(zero_copy_only=False).astype(bool)

    def fit(spec: ModelSpec) -> tuple[np.ndarray, float, float]:
        """(test predictions dB, validation loss, seconds) of one spec."""
        t0 = time.perf_counter()
        vis = spec.name in IMAGE_MODELS
        tr_lab = train_scenes(labels["train"][0], spec)
        tr = AnpDataset(tr_lab, labels["train"][1] if vis else None, spec)
        va = AnpDataset(labels["val"][0], labels["val"][1] if vis else None, spec)
        te = AnpDataset(labels["test"][0], labels["test"][1] if vis else None, spec)
        with tempfile.TemporaryDirectory() as d:
            res = train_model(spec, tr, va, d, device="cpu", progress=False)
            from anavi.models.predict import load_checkpoint

            model, _ = load_checkpoint(Path(d) / "best.pt")
            return predict(model, te, device="cpu"), res["best_val_loss"], time.perf_counter() - t0

    base, _, _ = fit(ModelSpec(name="dislinreg"))
    oracle, _, _ = fit(ModelSpec(name="oracle_geometry"))
    rows = []
    variants = VARIANTS[:3] if args.quick else VARIANTS
    for name, fields in variants:
        extra = dict(LOOK_TRAINING if fields["name"].startswith("look") else PAPER_TRAINING)
        if args.quick:
            extra.update(epochs=3)
        runs = []
        for k in range(1 if args.quick else args.seeds):
            spec = ModelSpec(frozen=True, seed=42 + k, **extra, **fields)
            _log(f"{name}: seed {42 + k} ...")
            runs.append(fit(spec))
        maes = np.array([summary(true, p)["mae_db"] for p, _, _ in runs])
        best = min(runs, key=lambda r: r[1])[0]
        c = baseline_comparison(true, best, base, scenes, 2000, np.random.default_rng(0))
        rows.append((name, maes, float(np.mean(np.abs(best - true)[nlos])), c, sum(r[2] for r in runs)))
    ref = summary(true, base)["mae_db"]
    lines = [f"Machine: {machine()}; project `{project.name}`: {len(true)} test samples of {len(set(scenes))} scenes; "
             f"total run {time.perf_counter() - t_all:.0f} s.  Frozen encoders, {args.seeds} seeds per variant.",
             "",
             f"References: DisLinReg MAE {ref:.2f} dB (pairs without line of sight {np.mean(np.abs(base - true)[nlos]):.2f}); "
             f"OracleGeometry {summary(true, oracle)['mae_db']:.2f} dB ({np.mean(np.abs(oracle - true)[nlos]):.2f}).",
             "",
             "| variant | test MAE (dB), mean ± sd over seeds | x DisLinReg | MAE without line of sight | gain vs DisLinReg "
             "(best-val seed), 95 % scene bootstrap | train s |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, maes, nl, c, secs in rows:
        lo, hi = c["mae_gain_ci95_db"]
        lines.append(f"| {name} | {maes.mean():.2f} ± {maes.std(ddof=1) if len(maes) > 1 else 0:.2f} | "
                     f"{maes.mean() / ref:.2f} | {nl:.2f} | {c['mae_gain_db']:+.2f} [{lo:+.2f}, {hi:+.2f}] | {secs:.0f} |")
    lines += ["", _pretrain_timing()]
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
