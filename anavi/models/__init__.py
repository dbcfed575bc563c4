"""ANP models (paper's ResNet-18 models and baselines), datasets over the shards, and training.

* :mod:`anavi.models.nets` -- :class:`AnpNet`, :class:`ImageEncoder`, :func:`load_imagenet_weights`.
* :mod:`anavi.models.baselines` -- :func:`heuristic_db`, :class:`DisLinReg`, :class:`DirDisMlp`.
* :mod:`anavi.models.bins` -- dB <-> class bins of the ``pano_ceM`` ablation.
* :mod:`anavi.models.data` -- :class:`AnpDataset`, :func:`load_split`.
* :mod:`anavi.models.checkpoint` -- :func:`build_model` (the module of a :class:`~anavi.config.ModelSpec`),
  checkpoint files, :class:`CheckpointError`.
* :mod:`anavi.models.batches` -- batches, losses and outputs in dB, shared by training and inference.
* :mod:`anavi.models.train` -- :func:`train_model`.
* :mod:`anavi.models.predict` -- :func:`load_checkpoint`, :func:`predict`, :func:`predict_one`,
  :func:`predict_grid`.
* :mod:`anavi.models.pictures` -- the direction x distance prediction heatmap of ``anavi predict --grid``.
"""

from anavi.config import ModelSpec
from anavi.models.baselines import DirDisMlp, DisLinReg, Heuristic, heuristic_db
from anavi.models.bins import bin_centroid, db_to_bin
from anavi.models.checkpoint import CheckpointError, build_model
from anavi.models.data import AnpDataset, DataError, load_split
from anavi.models.nets import (
    MODEL_NAMES,
    AnpNet,
    ImageEncoder,
    WeightsError,
    encode_images,
    load_imagenet_weights,
)
from anavi.models.predict import load_checkpoint, predict, predict_grid, predict_one
from anavi.models.train import train_model

__all__ = [
    "MODEL_NAMES", "AnpDataset", "AnpNet", "CheckpointError", "DataError", "DirDisMlp", "DisLinReg", "Heuristic",
    "ImageEncoder", "ModelSpec", "WeightsError", "bin_centroid", "build_model", "db_to_bin", "encode_images",
    "heuristic_db", "load_checkpoint", "load_imagenet_weights", "load_split", "predict", "predict_grid", "predict_one",
    "train_model",
]
