# One stage per pipeline step; each runs one `anavi <stage>` command, lists the params block it
# reads, the code it depends on and the folder it writes (data/<stage>).
stages:
  scenes:
    cmd: anavi scenes
    deps:
      - anavi/scenes/procedural.py
      - anavi/scenes/importer.py
      - anavi/scenes/mapping.py
      - anavi/scenes/mesh.py
      - anavi/scenes/layout.py
      - anavi/scenes/categories.py
      - anavi/scenes/plan_preview.py
      - anavi/acoustics/materials
      - anavi/stages/common.py
      - anavi/stages/scenes.py
      - flows/scenes.py
      - data/imports
    params:
      - scenes
    outs:
      - data/scenes
  poses:
    cmd: anavi poses
    deps:
      - data/scenes
      - anavi/scenes/navigability.py
      - anavi/scenes/sampling.py
      - anavi/scenes/pose_preview.py
      - anavi/scenes/mesh.py
      - anavi/scenes/layout.py
      - anavi/stages/common.py
      - anavi/stages/poses.py
      - flows/poses.py
    params:
      - poses
    outs:
      - data/poses
  rir:
    cmd: anavi rir
    deps:
      - data/poses
      - data/scenes
      - anavi/acoustics/backends
      - anavi/acoustics/material_assignment.py
      - anavi/acoustics/materials
      - anavi/scenes/mesh.py
      - anavi/stages/common.py
      - anavi/stages/rir.py
      - anavi/acoustics/storage.py
      - anavi/acoustics/label_quality.py
      - flows/rir.py
    params:
      - rir
    outs:
      - data/rir
  labels:
    cmd: anavi labels
    deps:
      - data/rir
      - data/poses
      - anavi/acoustics/labels.py
      - anavi/acoustics/label_quality.py
      - anavi/stages/common.py
      - anavi/stages/labels.py
      - anavi/acoustics/storage.py
      - flows/labels.py
    params:
      - labels
    outs:
      - data/labels
  views:
    cmd: anavi views
    deps:
      - data/poses
      - data/scenes
      - anavi/vision
      - anavi/scenes/mesh.py
      - anavi/stages/common.py
      - anavi/stages/views.py
      - flows/views.py
    params:
      - views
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
      - anavi/recordings
      - anavi/acoustics/labels.py
      - anavi/plotting.py
      - anavi/stages/common.py
      - anavi/stages/recordings.py
      - flows/recordings.py
    params:
      - recordings
    outs:
      - data/recordings
  maps:
    # acoustic maps of test scenes: the simulator's label at every coarse cell for fixed listeners and robots
    # (one engine context per map, by reciprocity) and a panorama per cell, for evaluate and plan
    cmd: anavi maps
    deps:
      - data/scenes
      - data/poses
      - anavi/maps
      - anavi/acoustics/backends
      - anavi/acoustics/material_assignment.py
      - anavi/acoustics/materials
      - anavi/acoustics/labels.py
      - anavi/acoustics/storage.py
      - anavi/vision
      - anavi/scenes/mesh.py
      - anavi/scenes/navigability.py
      - anavi/scenes/pose_preview.py
      - anavi/stages/common.py
      - anavi/stages/rir.py
      - anavi/stages/maps.py
      - flows/maps.py
    params:
      - maps
      - rir.backend
      - rir.rlr
      - rir.pyroomacoustics
      - rir.materials
      - rir.allow_default_material
      - rir.trim_floor_db
      - labels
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
      - anavi/models/pretrain.py
      - anavi/models/nets.py
      - anavi/models/data.py
      - anavi/stages/pretrain.py
      - flows/pretrain.py
    params:
      - pretrain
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
        - anavi/models/features.py
        - anavi/models/bearing.py
        - anavi/models/pretrain.py
        - anavi/models/nets.py
        - anavi/models/baselines.py
        - anavi/models/bins.py
        - anavi/models/data.py
        - anavi/models/train.py
        - anavi/vision/ego.py
        - anavi/stages/train.py
        - flows/train.py
      params:
        - train.models.${key}
      outs:
        - data/train/${key}:
            persist: true
  plan:
    cmd: anavi plan
    deps:
      - data/poses
      - data/maps
      - data/train/${plan.model}
      - data/recordings
      - anavi/planning
      - anavi/maps/levelmap.py
      - anavi/maps/model.py
      - anavi/maps/cells.py
      - anavi/models/train.py
      - anavi/models/data.py
      - anavi/models/nets.py
      - anavi/models/baselines.py
      - anavi/stages/common.py
      - anavi/stages/plan.py
      - flows/plan.py
    params:
      - plan
      - poses.max_step_m
    outs:
      - data/plan

  evaluate:
    # every trained model on the held-out test scenes: metrics.json (dvc metrics), tables, figures,
    # dvc-plots CSVs, predictions.parquet and the acoustic maps of params evaluate.map_models
    cmd: anavi evaluate
    deps:
      - data/labels
      - data/views
      - data/poses
      - data/train
      - data/maps
      - data/scenes
      - anavi/evaluation
      - anavi/maps
      - anavi/models/data.py
      - anavi/models/nets.py
      - anavi/models/baselines.py
      - anavi/models/bins.py
      - anavi/models/train.py
      - anavi/stages/evaluate.py
      - flows/evaluate.py
    params:
      - evaluate
    outs:
      - data/evaluate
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
      - anavi/report
      - anavi/evaluation
      - anavi/recordings/reference.py
      - anavi/recordings/reference
      - anavi/stages/report.py
      - flows/report.py
    params:
      - scenes
      - poses
      - rir
      - labels
      - views
      - recordings
      - train
      - maps
      - pretrain
      - evaluate
      - plan
      - report
    outs:
      - data/report

# `dvc metrics show` / `dvc metrics diff`: every model's metrics on the held-out test scenes
metrics:
  - data/evaluate/metrics.json

# `dvc plots show`: validation loss per epoch of every trained model (list a new model here too)
plots:
  - train_val_loss:
      x: epoch
      y:
        data/train/dirdismlp/metrics.csv: val_loss
        data/train/pano/metrics.csv: val_loss
        data/train/ego/metrics.csv: val_loss
        data/train/pano_depth/metrics.csv: val_loss
        data/train/pano_rgbd/metrics.csv: val_loss
        data/train/pano_ce16/metrics.csv: val_loss
        data/train/pano_ce64/metrics.csv: val_loss
        data/train/pano_ce128/metrics.csv: val_loss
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
