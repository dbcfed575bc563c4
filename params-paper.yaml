# anavi pipeline parameters: one block per DVC stage (same names as the stages and data/ folders).
# Validated by anavi/config/ (unknown keys and wrong types are errors naming the key).
# PAPER SCALE: the sizes of the ANAVI paper (85 scenes split 59/11/15, 5000 train / 500 val and
# test samples per scene, source at floor height, pairs stored twice by reciprocity).
# Use it with:  cp params-paper.yaml params.yaml && dvc repro   (about 308k RIRs: ~35 core-hours
# with the rlr backend at 5000 rays; spread rir over a Dask cluster with rir.task_runner.address).

scenes:
  seed: 0
  n_scenes: 85                 # procedural scenes, split by split_ratios (paper: 59/11/15)
  split_ratios: {train: 59, val: 11, test: 15}
  office_fraction: 0.25        # share of offices among procedural scenes (the rest are homes)
  n_spaces: [2, 12]            # rooms, corridors and halls per scene
  home_area_m2: [30, 200]
  office_area_m2: [150, 600]
  ceiling_height_m: [2.4, 3.5]
  wall_thickness_m: [0.1, 0.25]
  door_width_m: [0.8, 1.0]
  door_height_m: 2.1
  closed_door_fraction: 0.2
  window_probability: 0.7
  furniture: true
  imports:                     # real meshes (anavi scenes import PATH adds entries here)
    - path: data/imports/pffdtd_living_room/pffdtd_living_room.obj
      scene_id: pffdtd_living_room
      split: test
      units: m
      up_axis: z
      mapping: data/imports/pffdtd_living_room/mapping.yaml
      default_category: auto
  task_runner: {kind: threads, workers: 2, retries: 2, retry_delay_s: 1.0}

poses:
  seed: 0
  cell_size_m: 0.1
  robot_radius_m: 0.25
  robot_height_m: 1.0
  floor_clearance_m: 0.05
  max_step_m: 0.2
  doors_passable: false        # true: closed doors open for the robot (RLR then gives silent IRs across them)
  n_centres: 100               # the paper's grid of circle centres over the navigable area
  robot_radius_from_centre_m: 20.0
  listener_radius_m: 10.0
  min_distance_m: 0.5
  listeners_per_robot: 10
  max_height_diff_m: 2.0
  source_height_m: 0.01        # the paper's sources sat on the floor (1 cm keeps the point in the air)
  listener_height_m: 1.5
  camera_height_m: 1.5
  samples_per_scene: {train: 5000, val: 500, test: 500}
  preview_pairs: 12
  task_runner: {kind: threads, workers: 2, retries: 2, retry_delay_s: 1.0}

rir:
  backend: rlr                 # rlr (SoundSpaces 2.0 engine, CC-BY-NC) | pyroomacoustics (MIT)
  rlr:                         # SoundSpaces 2.0 defaults, global_volume as habitat-sim
    sample_rate: 44100
    frequency_bands: 4
    indirect_ray_count: 5000
    indirect_ray_depth: 200
    source_ray_count: 200
    source_ray_depth: 10
    direct_ray_count: 500
    max_diffraction_order: 10
    max_ir_length_s: 4.0
    direct: true
    indirect: true
    diffraction: true
    transmission: true
    thread_count: 1            # 1 thread per worker: bit-reproducible IRs
    unit_scale: 1.0
    global_volume: 0.25
  pyroomacoustics:
    sample_rate: 44100
    max_order: 3
    ray_tracing: true
    n_rays: 10000
    receiver_radius_m: 0.5
    energy_thres: 1.0e-7
    time_thres_s: 4.0
    air_absorption: true
  fidelities:                  # the paper: every label one call at SoundSpaces' 5,000 rays
    paper: {rays: 5000, calls: 1}
  split_fidelity: {train: paper, val: paper, test: paper}
  checks: {calibration_pairs: 0, calibration_extra_calls: 0, noise_pairs: 100, noise_extra_calls: 2, seed: 0}
  trim_floor_db: -90.0         # IRs are cut after their last sample above this level re their peak
  allow_default_material: true
  materials: {enabled: false, choose_among_candidates: true, coefficient_noise_std: 0.05, seed: 0}
  chunk_poses: 8               # robot positions per task (each with all its listeners)
  task_runner: {kind: dask, workers: 2, retries: 3, retry_delay_s: 2.0}

labels:
  rho_kg_m3: 1.225
  c_m_s: 343.0
  intensity_clip: [1.0e-12, 6.309573444801933]   # [1e-12, 10**0.8] W/m^2
  db_offset: 120.0
  db_norm: 128.0
  audible_band_hz: [20.0, 20000.0]
  octave_bands_hz: [125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0]
  c50_ms: 50.0
  direct_window_ms: 2.5
  reciprocity: true            # also store each pair swapped (listener as robot), as the paper did
  bias_correction: auto

views:
  width_px: 256                # per pinhole view (90 degree FoV); the panorama is 256 x 1024
  height_px: 256
  ambient: 0.35
  light_intensity: 1.0
  textures: true
  png_compress_level: 6
  randomisation:               # domain randomisation against the sim-to-real gap (off: as the paper)
    enabled: false
    light_intensity_range: [0.6, 1.4]
    light_colour_jitter: 0.1
    camera_height_jitter_m: 0.05
    pitch_jitter_deg: 3.0
    seed: 0
  preview_scenes: 6
  chunk_poses: 16              # robot positions per task (results cached by Prefect, like rir)
  task_runner: {kind: dask, workers: 2, retries: 2, retry_delay_s: 1.0}

train:
  # The paper's models: ResNet-18 from ImageNet weights (a local torchvision file, never downloaded:
  # place resnet18-f37072fd.pth in ~/.cache/torch/hub/checkpoints or set weights_path), trained end to
  # end on 256 x 1024 panoramas; Huber 0.1, AdamW 0.01, x0.95 every 10 epochs, batch 64 (ModelSpec defaults).
  models:
    heuristic: {}
    dislinreg: {}
    dirdismlp: {epochs: 200, patience: 20}
    pano: &paper_image {weights: imagenet, frozen: false, image_height: 256, image_width: 1024, epochs: 100, patience: 10}
    ego: *paper_image
    pano_depth: *paper_image
    pano_rgbd: *paper_image
    pano_ce16: *paper_image
    pano_ce64: *paper_image
    pano_ce128: *paper_image
