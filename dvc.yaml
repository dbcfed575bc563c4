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
