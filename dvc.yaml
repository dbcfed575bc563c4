# One stage per pipeline step; each runs one `anavi <stage>` command, lists the params keys that change
# its results, the code it depends on and the folder it writes (data/<stage>).
#
# Params are keys, not whole blocks: every key of the stage's block except its `task_runner` (how the work
# is spread: runner kind, workers, cluster address, retries), which changes no output byte, so changing
# it reruns nothing.  tests/test_dvc_deps.py checks each list against anavi.config.result_keys.
#
# Code deps are every module of anavi/ and flows/ the stage's command runs (its flow, the stage glue, the
# library and the package __init__ files on the way; a folder where it uses most of a package).
# tests/test_dvc_deps.py derives that set from the imports (tests/code_deps.py) and fails when a stage
# here misses one, so a new import is a new dep.  Outputs are byte-identical for the same code, params and
# inputs, so a dep listed too broadly costs one quick rerun with the same hash, never a stale stage.
# The report names a digest of all of anavi/ and flows/, so it depends on both folders.
stages:
  scenes:
    cmd: anavi scenes
    deps:
      - data/imports
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/scenes/__init__.py
      - anavi/scenes/geometry.py
      - anavi/scenes/import_report.py
      - anavi/scenes/importer.py
      - anavi/scenes/layout.py
      - anavi/scenes/mapping.py
      - anavi/scenes/orientation.py
      - anavi/scenes/floor_plan_preview.py
      - anavi/scenes/procedural
      - anavi/stages/scenes.py
      - flows/scenes.py
    params:
      - scenes.seed
      - scenes.n_scenes
      - scenes.split_ratios
      - scenes.office_fraction
      - scenes.n_spaces
      - scenes.home_area_m2
      - scenes.office_area_m2
      - scenes.ceiling_height_m
      - scenes.wall_thickness_m
      - scenes.door_width_m
      - scenes.door_height_m
      - scenes.closed_door_fraction
      - scenes.window_probability
      - scenes.furniture
      - scenes.imports
    outs:
      - data/scenes
  poses:
    cmd: anavi poses
    deps:
      - data/scenes
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/scenes/__init__.py
      - anavi/scenes/layout.py
      - anavi/scenes/navigability.py
      - anavi/scenes/pose_preview.py
      - anavi/scenes/sampling.py
      - anavi/stages/poses.py
      - flows/uniform.py
    params:
      - poses.seed
      - poses.cell_size_m
      - poses.robot_radius_m
      - poses.robot_height_m
      - poses.floor_clearance_m
      - poses.max_step_m
      - poses.doors_passable
      - poses.n_centres
      - poses.robot_radius_from_centre_m
      - poses.listener_radius_m
      - poses.min_distance_m
      - poses.listeners_per_robot
      - poses.max_height_diff_m
      - poses.source_height_m
      - poses.listener_height_m
      - poses.camera_height_m
      - poses.samples_per_scene
      - poses.preview_pairs
    outs:
      - data/poses
  rir:
    cmd: anavi rir
    deps:
      - data/poses
      - data/scenes
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/acoustics/__init__.py
      - anavi/acoustics/backends
      - anavi/acoustics/label_quality.py
      - anavi/acoustics/material_assignment.py
      - anavi/acoustics/ir_codec.py
      - anavi/stages/rir.py
      - flows/rir.py
      - anavi/acoustics/ir.py
      - anavi/acoustics/levels.py
      - anavi/acoustics/transfer.py
      - anavi/acoustics/weighting.py
      - anavi/scenes/__init__.py
      - anavi/scenes/analytic_boxes.py
    params:
      - rir.backend
      - rir.rlr
      - rir.pyroomacoustics
      - rir.fidelities
      - rir.split_fidelity
      - rir.checks
      - rir.trim_floor_db
      - rir.allow_default_material
      - rir.materials
      - rir.chunk_poses
    outs:
      - data/rir
  labels:
    cmd: anavi labels
    deps:
      - data/rir
      - data/poses
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/acoustics/__init__.py
      - anavi/acoustics/decay.py
      - anavi/acoustics/ir.py
      - anavi/acoustics/label_histogram.py
      - anavi/acoustics/label_quality.py
      - anavi/acoustics/labels.py
      - anavi/acoustics/levels.py
      - anavi/acoustics/ir_codec.py
      - anavi/acoustics/weighting.py
      - anavi/stages/labels.py
      - flows/labels.py
      - anavi/acoustics/transfer.py
    params:
      - labels.rho_kg_m3
      - labels.c_m_s
      - labels.intensity_clip
      - labels.db_offset
      - labels.db_norm
      - labels.audible_band_hz
      - labels.octave_bands_hz
      - labels.gain_bands_hz
      - labels.c50_ms
      - labels.direct_window_ms
      - labels.reciprocity
      - labels.bias_correction
    outs:
      - data/labels
  views:
    cmd: anavi views
    deps:
      - data/poses
      - data/scenes
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/scenes/__init__.py
      - anavi/scenes/layout.py
      - anavi/vision
      - anavi/stages/views.py
      - flows/views.py
    params:
      - views.width_px
      - views.height_px
      - views.ambient
      - views.light_intensity
      - views.textures
      - views.png_compress_level
      - views.randomisation
      - views.preview_scenes
      - views.chunk_poses
      - poses.camera_height_m
      - labels.reciprocity
    outs:
      - data/views
  recordings:
    # real recordings listed in recordings.manifest (default: the synthetic demo session, committed to git and
    # made by scripts/make_demo_recordings.py): trimmed audio, calibrated levels, action profiles, comparison
    # with recordings.compare.model.  A manifest elsewhere, or compare.model: checkpoint, adds a dependency here.
    cmd: anavi recordings
    deps:
      - data/recordings_demo
      - data/train/look_rgb
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/recordings
      - anavi/models
      - anavi/vision
      - anavi/scenes/__init__.py
      - anavi/scenes/layout.py
      - anavi/acoustics/__init__.py
      - anavi/acoustics/decay.py
      - anavi/acoustics/ir.py
      - anavi/acoustics/labels.py
      - anavi/acoustics/levels.py
      - anavi/acoustics/weighting.py
      - anavi/stages/recordings.py
      - flows/recordings.py
      - anavi/acoustics/transfer.py
    params:
      - recordings.manifest
      - recordings.channel
      - recordings.silence_dbfs
      - recordings.clip_level
      - recordings.clip_min_run
      - recordings.tone_tolerance
      - recordings.tone_purity
      - recordings.trimmed_subtype
      - recordings.pictures
      - recordings.trim
      - recordings.compare
    outs:
      - data/recordings
  maps:
    # acoustic maps of test scenes: the simulator's label at every coarse cell for fixed listeners and robots
    # (one engine context per map, by reciprocity) and a panorama per cell, for evaluate and plan
    cmd: anavi maps
    deps:
      - data/scenes
      - data/poses
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/maps
      - anavi/models
      - anavi/vision
      - anavi/scenes/__init__.py
      - anavi/scenes/layout.py
      - anavi/scenes/navigability.py
      - anavi/scenes/pose_preview.py
      - anavi/scenes/sampling.py
      - anavi/acoustics/__init__.py
      - anavi/acoustics/backends
      - anavi/acoustics/decay.py
      - anavi/acoustics/ir.py
      - anavi/acoustics/labels.py
      - anavi/acoustics/levels.py
      - anavi/acoustics/material_assignment.py
      - anavi/acoustics/ir_codec.py
      - anavi/acoustics/weighting.py
      - anavi/stages/maps.py
      - flows/maps.py
      - anavi/acoustics/transfer.py
      - anavi/acoustics/label_quality.py
      - anavi/scenes/analytic_boxes.py
      - anavi/stages/rir.py
    params:
      - maps.scenes
      - maps.n_scenes
      - maps.spacing_m
      - maps.max_cells_per_scene
      - maps.listeners_per_scene
      - maps.robots_per_scene
      - maps.anchors
      - maps.seed
      - maps.indirect_ray_count
      - maps.calls
      - maps.reciprocity_checks
      - maps.mark_db
      - maps.chunk_cells
      - rir.backend
      - rir.rlr
      - rir.pyroomacoustics
      - rir.materials
      - rir.allow_default_material
      - rir.trim_floor_db
      - labels.rho_kg_m3
      - labels.c_m_s
      - labels.intensity_clip
      - labels.db_offset
      - labels.db_norm
      - labels.audible_band_hz
      - labels.octave_bands_hz
      - labels.gain_bands_hz
      - labels.c50_ms
      - labels.direct_window_ms
      - labels.reciprocity
      - labels.bias_correction
      - views.width_px
      - views.height_px
      - views.ambient
      - views.light_intensity
      - views.textures
      - views.png_compress_level
      - views.randomisation
      - poses.source_height_m
      - poses.listener_height_m
      - poses.camera_height_m
    outs:
      - data/maps
  pretrain:
    # the image encoder trained on the train split's renders (depth and category per pixel): weights: sim
    cmd: anavi pretrain --no-progress
    deps:
      - data/views
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/models
      - anavi/vision
      - anavi/scenes/__init__.py
      - anavi/scenes/layout.py
      - anavi/acoustics/__init__.py
      - anavi/acoustics/decay.py
      - anavi/acoustics/ir.py
      - anavi/acoustics/labels.py
      - anavi/acoustics/levels.py
      - anavi/acoustics/weighting.py
      - anavi/stages/pretrain.py
      - flows/pretrain.py
      - anavi/acoustics/transfer.py
    params:
      - pretrain.image_height
      - pretrain.image_width
      - pretrain.epochs
      - pretrain.batch_size
      - pretrain.lr
      - pretrain.weight_decay
      - pretrain.max_panoramas
      - pretrain.val_panoramas
      - pretrain.modality_dropout
      - pretrain.category_weight
      - pretrain.seed
      - pretrain.threads
    outs:
      - data/pretrain
  train:
    # one stage per model of params.yaml train.models (train@pano, train@dirdismlp, ...): each depends
    # only on its own entry, so changing one model's settings retrains that model alone
    foreach: ${train.models}
    do:
      cmd: anavi train ${key} --no-progress
      deps:
        - data/labels
        - data/views
        - data/pretrain
        - anavi/__init__.py
        - anavi/config
        - anavi/schemas.py
        - anavi/semantics
        - anavi/io
        - anavi/png.py
        - anavi/models
        - anavi/vision
        - anavi/scenes/__init__.py
        - anavi/scenes/layout.py
        - anavi/acoustics/__init__.py
        - anavi/acoustics/decay.py
        - anavi/acoustics/ir.py
        - anavi/acoustics/labels.py
        - anavi/acoustics/levels.py
        - anavi/acoustics/weighting.py
        - anavi/stages/__init__.py
        - anavi/stages/registry.py
        - anavi/stages/train.py
        - flows/__init__.py
        - flows/runner.py
        - flows/api.py
        - flows/cluster.py
        - flows/train.py
        - anavi/acoustics/transfer.py
      params:
        - train.models.${key}
      outs:
        - data/train/${key}:
            persist: true
  plan:
    cmd: anavi plan
    deps:
      - data/poses
      - data/scenes
      - data/maps
      - data/train/${plan.model}
      - data/recordings
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/planning
      - anavi/maps
      - anavi/models
      - anavi/vision
      - anavi/scenes/__init__.py
      - anavi/scenes/layout.py
      - anavi/scenes/navigability.py
      - anavi/scenes/pose_preview.py
      - anavi/scenes/sampling.py
      - anavi/acoustics/__init__.py
      - anavi/acoustics/backends
      - anavi/acoustics/decay.py
      - anavi/acoustics/ir.py
      - anavi/acoustics/labels.py
      - anavi/acoustics/levels.py
      - anavi/acoustics/ir_codec.py
      - anavi/acoustics/weighting.py
      - anavi/stages/plan.py
      - flows/plan.py
      - anavi/acoustics/transfer.py
    params:
      - plan.seed
      - plan.lattice_m
      - plan.actions
      - plan.robot
      - plan.action
      - plan.exposure_ref_db
      - plan.noise_lambda
      - plan.preset
      - plan.lambda_grid
      - plan.cost_sources
      - plan.model
      - plan.n_triples
      - plan.min_start_goal_m
      - plan.example_pictures
      - poses.max_step_m
    outs:
      - data/plan

  evaluate:
    # every trained model on the held-out test scenes: metrics/<model>.json (the dvc metrics: one row per model
    # in `dvc metrics show`, the same few columns each) and the compact metrics.json (the same numbers in one
    # file, the noise ceiling and the listener's dB(A): what the tests compare the report with), both in git, as
    # DVC's example project keeps its metrics, so `dvc metrics diff` and `dvc exp show` have a baseline on a
    # fresh clone; evaluation.json (every metric and breakdown: what the report reads), tables, figures,
    # dvc-plots CSVs, predictions.parquet and the acoustic maps of params evaluate.map_models
    cmd: anavi evaluate
    deps:
      - data/labels
      - data/views
      - data/poses
      - data/train
      - data/maps
      - data/scenes
      - data/rir
      - data/recordings
      - anavi/__init__.py
      - anavi/config
      - anavi/schemas.py
      - anavi/seeds.py
      - anavi/semantics
      - anavi/io
      - anavi/plotting.py
      - anavi/png.py
      - anavi/quantise.py
      - anavi/stages/__init__.py
      - anavi/stages/registry.py
      - anavi/stages/common.py
      - flows/__init__.py
      - flows/runner.py
      - flows/api.py
      - flows/cluster.py
      - anavi/evaluation
      - anavi/maps
      - anavi/models
      - anavi/vision
      - anavi/scenes/__init__.py
      - anavi/scenes/layout.py
      - anavi/scenes/navigability.py
      - anavi/scenes/pose_preview.py
      - anavi/scenes/sampling.py
      - anavi/acoustics/__init__.py
      - anavi/acoustics/backends
      - anavi/acoustics/decay.py
      - anavi/acoustics/ir.py
      - anavi/acoustics/label_histogram.py
      - anavi/acoustics/labels.py
      - anavi/acoustics/levels.py
      - anavi/acoustics/ir_codec.py
      - anavi/acoustics/weighting.py
      - anavi/stages/evaluate.py
      - anavi/stages/train.py
      - flows/evaluate.py
      - anavi/acoustics/transfer.py
      - anavi/recordings
      - anavi/stages/listener.py
    params:
      - evaluate.split
      - evaluate.models
      - evaluate.baselines
      - evaluate.primary
      - evaluate.reference_candidates
      - evaluate.alpha
      - evaluate.mc_tol
      - evaluate.eps_grid
      - evaluate.distance_bins_m
      - evaluate.bootstrap
      - evaluate.seed
      - evaluate.device
      - evaluate.batch_size
      - evaluate.map_models
      - evaluate.mark_db
      - evaluate.listener_actions
      - evaluate.listener_max_pairs
    outs:
      - data/evaluate/evaluation.json
      - data/evaluate/summary.json
      - data/evaluate/predictions.parquet
      - data/evaluate/tables
      - data/evaluate/plots
      - data/evaluate/maps
      - data/evaluate/metrics.json:
          cache: false
    metrics:
      - data/evaluate/metrics:
          cache: false
  report:
    # data/report/report.md + self-contained report.html, from the pipeline's outputs only; it prints
    # the params blocks below, so a change in any of them rewrites the report
    cmd: anavi report
    deps:
      - data/evaluate
      - data/labels
      - data/pretrain
      - data/train
      - data/recordings
      - data/plan
      - anavi
      - flows
      - requirements.lock
    params:
      - scenes.seed
      - scenes.n_scenes
      - scenes.split_ratios
      - scenes.office_fraction
      - scenes.n_spaces
      - scenes.home_area_m2
      - scenes.office_area_m2
      - scenes.ceiling_height_m
      - scenes.wall_thickness_m
      - scenes.door_width_m
      - scenes.door_height_m
      - scenes.closed_door_fraction
      - scenes.window_probability
      - scenes.furniture
      - scenes.imports
      - poses.seed
      - poses.cell_size_m
      - poses.robot_radius_m
      - poses.robot_height_m
      - poses.floor_clearance_m
      - poses.max_step_m
      - poses.doors_passable
      - poses.n_centres
      - poses.robot_radius_from_centre_m
      - poses.listener_radius_m
      - poses.min_distance_m
      - poses.listeners_per_robot
      - poses.max_height_diff_m
      - poses.source_height_m
      - poses.listener_height_m
      - poses.camera_height_m
      - poses.samples_per_scene
      - poses.preview_pairs
      - rir.backend
      - rir.rlr
      - rir.pyroomacoustics
      - rir.fidelities
      - rir.split_fidelity
      - rir.checks
      - rir.trim_floor_db
      - rir.allow_default_material
      - rir.materials
      - rir.chunk_poses
      - labels.rho_kg_m3
      - labels.c_m_s
      - labels.intensity_clip
      - labels.db_offset
      - labels.db_norm
      - labels.audible_band_hz
      - labels.octave_bands_hz
      - labels.gain_bands_hz
      - labels.c50_ms
      - labels.direct_window_ms
      - labels.reciprocity
      - labels.bias_correction
      - views.width_px
      - views.height_px
      - views.ambient
      - views.light_intensity
      - views.textures
      - views.png_compress_level
      - views.randomisation
      - views.preview_scenes
      - views.chunk_poses
      - recordings.manifest
      - recordings.channel
      - recordings.silence_dbfs
      - recordings.clip_level
      - recordings.clip_min_run
      - recordings.tone_tolerance
      - recordings.tone_purity
      - recordings.trimmed_subtype
      - recordings.pictures
      - recordings.trim
      - recordings.compare
      - train.models
      - maps.scenes
      - maps.n_scenes
      - maps.spacing_m
      - maps.max_cells_per_scene
      - maps.listeners_per_scene
      - maps.robots_per_scene
      - maps.anchors
      - maps.seed
      - maps.indirect_ray_count
      - maps.calls
      - maps.reciprocity_checks
      - maps.mark_db
      - maps.chunk_cells
      - pretrain.image_height
      - pretrain.image_width
      - pretrain.epochs
      - pretrain.batch_size
      - pretrain.lr
      - pretrain.weight_decay
      - pretrain.max_panoramas
      - pretrain.val_panoramas
      - pretrain.modality_dropout
      - pretrain.category_weight
      - pretrain.seed
      - pretrain.threads
      - evaluate.split
      - evaluate.models
      - evaluate.baselines
      - evaluate.primary
      - evaluate.reference_candidates
      - evaluate.alpha
      - evaluate.mc_tol
      - evaluate.eps_grid
      - evaluate.distance_bins_m
      - evaluate.bootstrap
      - evaluate.seed
      - evaluate.device
      - evaluate.batch_size
      - evaluate.map_models
      - evaluate.mark_db
      - evaluate.listener_actions
      - evaluate.listener_max_pairs
      - plan.seed
      - plan.lattice_m
      - plan.actions
      - plan.robot
      - plan.action
      - plan.exposure_ref_db
      - plan.noise_lambda
      - plan.preset
      - plan.lambda_grid
      - plan.cost_sources
      - plan.model
      - plan.n_triples
      - plan.min_start_goal_m
      - plan.example_pictures
      - report.title
    outs:
      - data/report

# `dvc plots show`: validation MAE (dB) per epoch of every trained model (list a new model of train.models here too)
plots:
  # validation MAE in dB of every run of train.models (each writes metrics.csv): classifiers and regressors on one
  # scale (val_loss is in each network's own normalised units and is not comparable across them)
  - train_val_mae_db:
      x: epoch
      title: validation MAE per epoch of every trained model
      x_label: epoch
      y_label: validation MAE (dB)
      y:
        data/train/heuristic/metrics.csv: val_mae_db
        data/train/dislinreg/metrics.csv: val_mae_db
        data/train/distance_law/metrics.csv: val_mae_db
        data/train/oracle_geometry/metrics.csv: val_mae_db
        data/train/dirdismlp/metrics.csv: val_mae_db
        data/train/pano/metrics.csv: val_mae_db
        data/train/ego/metrics.csv: val_mae_db
        data/train/look_rgb/metrics.csv: val_mae_db
        data/train/look_depth/metrics.csv: val_mae_db
        data/train/look_rgbd/metrics.csv: val_mae_db
  # evaluation on the held-out test scenes (long tables; a `series` column names each curve)
  - data/evaluate/plots/eps_accuracy.csv:
      template: anavi/evaluation/dvc_templates/series_line_logx.json
      x: eps_db
      y: accuracy
      title: epsilon-accuracy of every model (and the label-noise ceiling)
      x_label: epsilon (dB)
      y_label: accuracy
  - data/evaluate/plots/distance_vs_db.csv:
      template: anavi/evaluation/dvc_templates/series_points.json
      x: distance_m
      y: db
      title: distance vs max dB (true labels and each model)
      x_label: distance (m)
      y_label: max dB
  - data/evaluate/plots/label_histogram.csv:
      template: anavi/evaluation/dvc_templates/series_line.json
      x: db
      y: density
      title: simulated label distribution per split
      x_label: max dB
      y_label: density (per dB)
  - data/evaluate/plots/eps_accuracy.png
  - data/evaluate/plots/distance_vs_db.png
  - data/evaluate/plots/ablations.png
  - data/evaluate/plots/label_histogram.png
