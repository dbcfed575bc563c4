# Tiny settings for a fast end-to-end run of the whole pipeline: an overlay of params.yaml (each block
# here is merged into the block of the same name; lists replace lists).  tests/test_prefect_deployment.py
# runs scenes -> labels of it through a Prefect deployment; docs/prefect-ui.png shows a full run of it.
# Three small procedural homes (train, val, test), a few poses per scene, 200-ray 0.5 s IRs,
# 16 x 16 px views, a few epochs on 16 x 64 px panoramas.
scenes:
  seed: 7
  n_scenes: 3
  office_fraction: 0.0
  n_spaces: [2, 3]
  home_area_m2: [30, 40]
  imports: []                  # procedural homes only (one per split)
  task_runner: {kind: threads, workers: 2, retries: 1, retry_delay_s: 0.2}
poses:
  samples_per_scene: {train: 8, val: 4, test: 4}
  listeners_per_robot: 2
  n_centres: 20
  preview_pairs: 4
  task_runner: {kind: threads, workers: 2, retries: 1, retry_delay_s: 0.2}
rir:
  rlr: {max_ir_length_s: 0.5}
  fidelities: {cheap: {rays: 200}, reference: {rays: 200}}
  checks: {calibration_pairs: 2, calibration_extra_calls: 1, noise_pairs: 2, noise_extra_calls: 1}
  chunk_poses: 2
  task_runner: {kind: dask, workers: 2, retries: 2, retry_delay_s: 0.2}
views:
  width_px: 16
  height_px: 16
  preview_scenes: 2
  chunk_poses: 8
  task_runner: {kind: threads, workers: 2, retries: 1, retry_delay_s: 0.2}
recordings:
  compare: {model: heuristic}
  pictures: false
maps:
  n_scenes: 1
  spacing_m: 1.0
  max_cells_per_scene: 8
  listeners_per_scene: 1
  robots_per_scene: 1
  indirect_ray_count: 200
  reciprocity_checks: 1
  chunk_cells: 8
  task_runner: {kind: threads, workers: 2, retries: 1, retry_delay_s: 0.2}
pretrain: {image_height: 32, image_width: 128, epochs: 1, batch_size: 8, max_panoramas: 16, val_panoramas: 4}
train:
  models:
    dirdismlp: {epochs: 3}
    pano: {frozen: true, epochs: 2, image_height: 16, image_width: 64}
    ego: {frozen: true, epochs: 2, image_height: 16, image_width: 64}
    pano_depth: {frozen: true, epochs: 2, image_height: 16, image_width: 64}
    pano_rgbd: {frozen: true, epochs: 2, image_height: 16, image_width: 64}
    pano_ce16: {frozen: true, epochs: 2, image_height: 16, image_width: 64}
    pano_ce64: {frozen: true, epochs: 2, image_height: 16, image_width: 64}
    pano_ce128: {frozen: true, epochs: 2, image_height: 16, image_width: 64}
evaluate:
  bootstrap: 50
  primary: [pano, pano_depth]
  reference_candidates: [dirdismlp]
  map_models: [heuristic]
plan:
  n_triples: 4
  lambda_grid: [0.01, 1.0, 100.0]
  cost_sources: [simulator, distance]
  example_pictures: 1
