"""Params blocks of the learning stages: ``ModelSpec`` (one trained model), ``pretrain`` (the image encoder on
our renders), ``train`` (the models to train) and ``evaluate`` (metrics of the trained models on held-out
scenes).
"""

from __future__ import annotations

import itertools
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from anavi.config.base import NonNegFloat, NonNegInt, PositiveFloat, PositiveInt, TaskRunnerParams, _Block

ModelName = Literal["heuristic", "dislinreg", "distance_law", "dirdismlp", "oracle_geometry", "pano", "ego", "pano_depth", "pano_rgbd",
                    "pano_ce16", "pano_ce64", "pano_ce128", "look_rgb", "look_depth", "look_rgbd"]


class ModelSpec(_Block):
    """One model: which network, its weights, input size and training settings (paper defaults).

    ``image_height`` x ``image_width`` is the panorama size the images are resized to, px (the ego view
    is ``image_height`` x ``image_width // 4``).  ``weights: imagenet`` loads torchvision's ResNet-18 file
    from ``weights_path`` (default: the torch hub cache) and never downloads; ``weights: sim`` loads the
    encoder the ``pretrain`` stage trained on our own renders (``weights_path``, default
    ``data/pretrain/encoder.pt``); ``none`` is a seeded random initialisation.

    ``seed`` and ``n_seeds``: the model is trained ``n_seeds`` times with seeds ``seed``, ``seed + 1``, ...;
    the run with the lowest validation loss is the model (``best.pt``), the others give the spread.
    ``aux_weight`` > 0 (direction-aware ``look_*`` models): line of sight, same room and log geodesic
    distance of the pair are extra training targets with that loss weight (inputs at test time stay
    panorama + bearing + distance).  ``train_fraction`` < 1 trains on that share of the train scenes
    (the data-size ablation; scenes chosen by ``seed``).
    """

    name: ModelName
    weights: Literal["imagenet", "none", "sim"] = "none"
    weights_path: str | None = None
    frozen: bool = False
    image_height: PositiveInt = 64
    image_width: PositiveInt = 256
    epochs: PositiveInt = 50
    batch_size: PositiveInt = 64
    lr: PositiveFloat = 0.01
    weight_decay: NonNegFloat = 0.01
    huber_delta: PositiveFloat = 0.1
    lr_step_epochs: PositiveInt = 10
    lr_gamma: float = Field(0.95, gt=0, le=1)
    patience: PositiveInt = 10  # epochs without validation improvement before stopping
    seed: int = 42
    n_seeds: PositiveInt = 1
    aux_weight: NonNegFloat = 0.0
    train_fraction: float = Field(1.0, gt=0, le=1)

    @model_validator(mode="after")
    def _aux_models(self) -> ModelSpec:
        if self.aux_weight > 0 and not self.name.startswith("look_"):
            raise ValueError(f"aux_weight: auxiliary geometry targets need a direction-aware look_* model, "
                             f"not {self.name!r}")
        if self.name.startswith("look_") and self.image_height % 16:
            raise ValueError(f"image_height: look_* models read a stride-16 feature map, {self.image_height} is "
                             "not a multiple of 16")
        return self

    @property
    def seeds(self) -> list[int]:
        """The training seeds: ``seed``, ``seed + 1``, ... (``n_seeds`` of them)."""
        return [self.seed + k for k in range(self.n_seeds)]

    def for_seed(self, seed: int) -> ModelSpec:
        """The spec of one training run (``n_seeds`` 1), as its checkpoint records it."""
        return self.model_copy(update={"seed": int(seed), "n_seeds": 1})


class PretrainParams(_Block):
    """The ``pretrain`` block: the image encoder trained on the train split's renders to predict per-pixel
    depth and category (anavi/models/pretrain.py), for models with ``weights: sim``.

    ``max_panoramas`` of the train split are used (evenly spaced by pose id), at ``image_height`` x
    ``image_width`` px (the models' input size); each shown as RGB only, depth only or RGB-D with
    ``modality_dropout`` probabilities.  ``threads``: torch CPU threads (fixed, for reproducible sums).
    """

    image_height: PositiveInt = 64
    image_width: PositiveInt = 256
    epochs: PositiveInt = 2
    batch_size: PositiveInt = 32
    lr: PositiveFloat = 0.002
    weight_decay: NonNegFloat = 1e-4
    max_panoramas: PositiveInt = 1000
    val_panoramas: PositiveInt = 48
    modality_dropout: dict[Literal["rgbd", "rgb", "depth"], NonNegFloat] = {"rgbd": 0.2, "rgb": 0.5, "depth": 0.3}
    category_weight: NonNegFloat = 0.5
    seed: NonNegInt = 0
    threads: PositiveInt = 2

    @model_validator(mode="after")
    def _sizes(self) -> PretrainParams:
        if self.image_height % 32 or self.image_width % 32:
            raise ValueError(f"image_height and image_width must be multiples of 32 (the encoder's stride), got "
                             f"{self.image_height} x {self.image_width}")
        if set(self.modality_dropout) != {"rgbd", "rgb", "depth"} or sum(self.modality_dropout.values()) <= 0:
            raise ValueError("modality_dropout needs rgbd, rgb and depth probabilities with a positive sum")
        return self


class TrainParams(_Block):
    """The ``train`` block: one entry per trained model, keyed by a run name (``data/train/<key>``).

    Each entry holds :class:`ModelSpec` fields; ``name`` (the network) defaults to the key, so
    ``pano: {frozen: true}`` and ``pano_e2e: {name: pano, frozen: false}`` are both valid.
    """

    models: dict[str, ModelSpec] = Field(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _name_from_key(cls, data: Any) -> Any:
        if isinstance(data, dict) and isinstance(data.get("models"), dict):
            models = {}
            for key, entry in data["models"].items():
                if entry is None:
                    entry = {}
                if isinstance(entry, dict) and "name" not in entry:
                    entry = {"name": key, **entry}
                models[key] = entry
            data = {**data, "models": models}
        return data

    @field_validator("models")
    @classmethod
    def _keys(cls, v: dict[str, ModelSpec]) -> dict[str, ModelSpec]:
        import re

        for key in v:
            if not re.fullmatch(r"[a-z][a-z0-9_]*", key):
                raise ValueError(f"model key {key!r} must be lower-case letters, digits and _ (it names a folder)")
        return v

    def spec(self, key: str) -> ModelSpec:
        """The spec of run ``key``; KeyError naming the known keys when absent."""
        if key not in self.models:
            raise KeyError(f"train.models has no model {key!r} (known: {', '.join(self.models) or 'none'})")
        return self.models[key]


class EvaluateParams(_Block):
    """The ``evaluate`` block: metrics, plots and acoustic maps of the trained models on held-out scenes.

    ``models`` are run names under ``data/train`` (keys of ``train.models``); empty: every key of
    ``train.models`` (or, without that block, every run folder holding a ``best.pt``).  ``eps_grid`` is
    in normalised units (1/128 = 1 dB): the paper's grid plus 1, 3 and 5 dB.  ``distance_bins_m`` are
    ascending edges, m; the last bin is open.  The labels' noise (the ceiling of every model) is not a
    parameter: the rir stage measures it (``rir.checks``, ``labels/summary.json``).  ``baselines`` are the
    runs every model is compared with, descriptively (``vs_baselines``: the MAE ratio over pairs with its
    scene-bootstrap 95 % interval, at least ``bootstrap`` resamples and more until the Monte-Carlo error of
    each bound is below ``mc_tol``).  The claims (``anavi.evaluation.claims.vision_claims``) are fixed here
    before the test split is read: ``primary`` are the pre-registered models, one Holm family at level
    ``alpha``, judged against the run of ``reference_candidates`` with the lowest validation MAE.  ``map_models`` are the runs whose
    acoustic maps are drawn next to the simulator's, with cells at or above ``mark_db`` marked.
    ``listener_actions`` are the recorded actions (``robot/action/speed``) whose dB(A) at the test listeners is
    simulated exactly and predicted from every model's gain head (:mod:`anavi.stages.listener`); the same claim
    family (``primary`` against the ``reference_candidates`` run of lowest validation *gain* MAE) per action.
    """

    split: Literal["train", "val", "test"] = "test"
    models: list[str] = []
    baselines: list[str] = ["heuristic", "dislinreg", "distance_law", "dirdismlp"]
    primary: list[str] = ["look_rgb", "look_depth", "look_rgbd"]
    reference_candidates: list[str] = ["dislinreg", "distance_law", "dirdismlp"]
    alpha: float = Field(0.05, gt=0, lt=1)
    mc_tol: float = Field(0.005, gt=0)
    eps_grid: list[Annotated[float, Field(gt=0, le=1)]] = [
        0.001, 0.007, 1 / 128, 0.009, 0.01, 0.02, 3 / 128, 0.025, 0.03, 5 / 128, 0.07, 0.1, 0.3, 0.5, 1.0]
    distance_bins_m: list[NonNegFloat] = [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    bootstrap: PositiveInt = 4000
    seed: NonNegInt = 0
    device: Literal["cpu", "cuda", "auto"] = "cpu"
    batch_size: PositiveInt = 256
    map_models: list[str] = ["pano", "heuristic"]
    mark_db: float = Field(96.0, ge=0, le=128)
    listener_actions: list[str] = []  # robot/action/speed of data/recordings' profiles; empty: every calibrated one
    listener_max_pairs: NonNegInt = 0  # test pairs of the listener dB(A) evaluation, evenly spaced; 0: all
    task_runner: TaskRunnerParams = TaskRunnerParams(kind="threads", workers=2, retries=1)

    @field_validator("distance_bins_m")
    @classmethod
    def _ascending(cls, v: list[float]) -> list[float]:
        if not v or any(b <= a for a, b in itertools.pairwise(v)):
            raise ValueError(f"distance_bins_m must be strictly ascending edges, got {v}")
        return v

    @field_validator("eps_grid")
    @classmethod
    def _nonempty(cls, v: list[float]) -> list[float]:
        if not v:
            raise ValueError("eps_grid must list at least one epsilon")
        return v
