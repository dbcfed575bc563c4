# Ablations: an overlay of params.yaml run by `make ablations` (anavi ablations), not by `dvc repro`.
# Each model below trains like a model of params.yaml (same data, same pretrained encoder, same seeds)
# into data/ablations/train/<key>; `anavi ablations` then evaluates them on the test split against the
# claims' reference (the distance-only model of lowest validation MAE, trained by the default pipeline)
# with the same scene-level statistics, unadjusted and without verdicts (they are not pre-registered),
# into data/ablations/evaluate/; the report shows them when that folder exists.
# The blocks merge into params.yaml's key by key (train.models: these keys are added).
train:
  models:
    # the paper's classifiers: the level as one of 16 / 64 / 128 bins (cross-entropy) instead of a regression
    pano_ce16: {weights: sim, frozen: true, epochs: 60, patience: 15, n_seeds: 3}
    pano_ce64: {weights: sim, frozen: true, epochs: 60, patience: 15, n_seeds: 3}
    pano_ce128: {weights: sim, frozen: true, epochs: 60, patience: 15, n_seeds: 3}
    # the paper's model on depth and on RGB-D panoramas
    pano_depth: {weights: sim, frozen: true, epochs: 60, patience: 15, n_seeds: 3}
    pano_rgbd: {weights: sim, frozen: true, epochs: 60, patience: 15, n_seeds: 3}
    # the direction-aware RGB-D model without its auxiliary geometry targets
    look_rgbd_noaux: {name: look_rgbd, weights: sim, frozen: true, epochs: 30, patience: 10, n_seeds: 3, batch_size: 128, lr: 0.003, lr_step_epochs: 6, lr_gamma: 0.5}
