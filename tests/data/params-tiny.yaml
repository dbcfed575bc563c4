# Tiny params of the end-to-end smoke run (tests/integration/test_smoke.py): every stage of dvc.yaml,
# scenes -> report, in about two minutes on 2 cores.  Three procedural homes (one per split), a few
# robot positions, 300 rays and 0.5 s IRs, 32 x 128 panoramas, two epochs, one test scene of maps.
# These are overrides: tests/support/params.py merges them into the repository's params.yaml
# (mappings key by key; lists and train.models are replaced), so every key dvc.yaml names exists.
# They are the one tiny-params overlay of the tests: the other tiny params (the ``pipeline``, ``stages`` and
# ``maps`` variants) are explicit overrides of these, in tests/support/params.py.

scenes:
  seed: 3
  n_scenes: 3
  office_fraction: 0.0
  n_spaces: [2, 3]
  home_area_m2: [30, 40]
  split_ratios: {train: 1, val: 1, test: 1}
  imports: []
  task_runner: {kind: threads, workers: 2}

poses:
  samples_per_scene: {train: 16, val: 8, test: 8}
  listeners_per_robot: 4
  preview_pairs: 4
  task_runner: {kind: threads, workers: 2}

rir:
  rlr: {source_ray_count: 50, direct_ray_count: 100, max_ir_length_s: 0.5}
  fidelities: {cheap: {rays: 300, ray_depth: 30}, reference: {rays: 300, calls: 2}}
  checks: {calibration_pairs: 4, calibration_extra_calls: 1, noise_pairs: 4, noise_extra_calls: 1}
  chunk_poses: 2
  task_runner: {kind: dask, workers: 2, retries: 2, retry_delay_s: 0.5}

views:
  width_px: 32
  height_px: 32
  preview_scenes: 2
  task_runner: {kind: threads, workers: 2}

recordings:
  pictures: false              # (drawn in tests/recordings/test_stage.py)
  compare: {model: checkpoint, checkpoint: data/train/look_rgb/best.pt}

maps:
  n_scenes: 1
  spacing_m: 1.0
  max_cells_per_scene: 10
  listeners_per_scene: 2
  robots_per_scene: 1
  indirect_ray_count: 300
  reciprocity_checks: 2
  chunk_cells: 10
  task_runner: {kind: threads, workers: 2}

train:
  models:
    heuristic: {}
    dislinreg: {}
    dirdismlp: {epochs: 3}
    pano: {frozen: true, epochs: 2, image_height: 32, image_width: 128}
    pano_ce16: {frozen: true, epochs: 2, image_height: 32, image_width: 128}   # the classifiers' path
    look_rgb: {frozen: true, epochs: 2, image_height: 32, image_width: 128, weights: sim, n_seeds: 1}
    # (ego, depth and RGB-D inputs train through the same stage: tests/integration/test_train.py runs them all)

pretrain: {image_height: 32, image_width: 128, epochs: 1, batch_size: 8, max_panoramas: 16, val_panoramas: 4}

evaluate:
  bootstrap: 50
  primary: [look_rgb, pano]
  reference_candidates: [dislinreg, dirdismlp]
  map_models: [pano, heuristic]

plan:
  n_triples: 4
  min_start_goal_m: 1.0
  lambda_grid: [0.01, 1.0, 100.0]
  example_pictures: 1
  model: pano
