# One stage per pipeline step; each runs one `anavi <stage>` command, lists the params block it
# reads, the code it depends on and the folder it writes (data/<stage>).
stages:
  scenes:
    cmd: anavi scenes
    deps:
      - anavi/scenes/procedural.py
      - anavi/scenes/importer.py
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
      - flows/rir.py
    params:
      - rir
    outs:
      - data/rir
  labels:
    cmd: anavi labels
    deps:
      - data/rir
      - anavi/acoustics/labels.py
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
      - rir.reciprocity
    outs:
      - data/views
  train:
    # one stage per model of params.yaml train.models (train@pano, train@dirdismlp, ...): each depends
    # only on its own entry, so changing one model's settings retrains that model alone
    foreach: ${train.models}
    do:
      cmd: anavi train ${key} --no-progress
      deps:
        - data/labels
        - data/views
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
