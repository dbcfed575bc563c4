"""Evaluation of the ANP models on held-out scenes.

* :mod:`anavi.evaluation.metrics` -- epsilon-accuracy, MAE/RMSE/R^2, breakdowns (distance, line of
  sight, same room, scene), comparisons with the distance baselines, label-noise ceiling, label
  distribution; tables (markdown/CSV) of the results.
* :mod:`anavi.evaluation.map_metrics` -- a model's acoustic map against the simulator's: errors per map, summary over maps.
* :mod:`anavi.evaluation.plots` -- the figures (distance vs dB, epsilon-accuracy curves, ablations,
  label histogram) as PNG bytes and the long tables ``dvc plots`` reads.
"""

from anavi.evaluation.metrics import (
    DEFAULT_EPS_GRID,
    EvalSamples,
    eps_key,
    epsilon_accuracy,
    evaluate_models,
    label_noise_ceiling,
    summary,
)

__all__ = ["DEFAULT_EPS_GRID", "EvalSamples", "eps_key", "epsilon_accuracy", "evaluate_models",
           "label_noise_ceiling", "summary"]
