# anavi pipeline parameters: one block per DVC stage (same names as the stages and data/ folders).
# Validated by anavi/config/ (unknown keys and wrong types are errors naming the key).
# This is the embedded default: small enough to run end to end on a 2-core laptop in minutes.
# The code (anavi/config/*.py) holds every default, the paper's where it states one; each value here that
# differs from it is listed with its reason in anavi/config/departures.py (EMBEDDED_OVERRIDES, tested).
# params-paper.yaml holds the paper's sizes.

scenes:
  seed: 0
  n_scenes: 61                 # procedural scenes, split by split_ratios (paper: 59/11/15 Matterport3D scans)
  split_ratios: {train: 30, val: 8, test: 23}  # + the imported living room in test: 30/8/24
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
  source_height_m: 0.3         # robot noise source above the floor (paper: 0.0)
  listener_height_m: 1.5
  camera_height_m: 1.5
  samples_per_scene: {train: 84, val: 50, test: 24}      # pairs (paper: 5000 / 500 / 500); x2 samples by reciprocity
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
  # Label fidelities (benchmarks/RESULTS.md, "Labelled data at scale"): training labels cheap and many,
  # test labels at SoundSpaces' setting and averaged; the checks measure what that costs.
  fidelities:
    cheap: {rays: 1000, ray_depth: 50, calls: 1}     # ~0.07 core-s per pair; bias per path type calibrated
    reference: {rays: 5000, calls: 2}                # SoundSpaces 2.0's rays and depth, mean of 2 calls (RESULTS.md label_calls)
  split_fidelity: {train: cheap, val: cheap, test: reference}
  checks:                      # simulated beside the labels (labels/summary.json, the report)
    calibration_pairs: 30      # train pairs also at the test fidelity: the cheap labels' bias per path type
    calibration_extra_calls: 2 # ... and 2 more cheap calls: the training labels' noise
    noise_pairs: 30            # test pairs with more calls: the test labels' measured noise
    noise_extra_calls: 1       # ... 3 calls each with the 2 label calls
    seed: 0
  trim_floor_db: -90.0         # IRs are cut after their last sample above this level re their peak
  allow_default_material: true
  materials: {enabled: false, choose_among_candidates: true, coefficient_noise_std: 0.05, seed: 0}
  chunk_poses: 4               # robot positions per task (each with all its listeners)
  task_runner: {kind: dask, workers: 2, retries: 3, retry_delay_s: 2.0}

labels:
  rho_kg_m3: 1.225
  c_m_s: 343.0
  intensity_clip: [1.0e-12, 6.309573444801933]   # [1e-12, 10**0.8] W/m^2
  db_offset: 120.0
  db_norm: 128.0
  audible_band_hz: [20.0, 20000.0]
  octave_bands_hz: [125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0]
  # octave transfer gains re the engine's free field at 1 m (gain_db_<fc>): what turns a recorded action into dB(A)
  gain_bands_hz: [63.0, 125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0, 8000.0]
  c50_ms: 50.0
  direct_window_ms: 2.5
  reciprocity: true            # every simulated pair also gives the swapped sample (robot <-> listener)
  bias_correction: auto        # auto: add the calibrated per-path-type bias when it helps on held-out pairs | off

views:
  width_px: 128                # per pinhole view (90 degree FoV): 128 x 512 panoramas (paper: 256 x 1024);
  height_px: 128               # the models read 64 x 256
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

recordings:
  # Real recordings (anavi/recordings): one manifest row per recording (columns: anavi/schemas.py
  # RECORDINGS_MANIFEST); audio, calibration tones and panoramas are paths inside the manifest's folder.
  # The embedded default is the synthetic demo session of scripts/make_demo_recordings.py.
  manifest: data/recordings_demo/manifest.csv
  channel: mean                # multichannel files: mean | channel index (a manifest row may name its own)
  silence_dbfs: -80.0          # peak below this: a silent file (error)
  clip_level: 0.999            # clipped (flagged) when clip_min_run samples in a row reach this (full scale)
  clip_min_run: 3
  tone_tolerance: 0.05         # a calibration tone peaks within 5 % of calibration_hz ...
  tone_purity: 0.9             # ... with 90 % of its power there, or it is refused as "not a tone"
  trimmed_subtype: PCM_24      # trimmed/<recording_id>.flac
  pictures: true               # pictures/<recording_id>.png: waveform + spectrogram with the segment shaded
  trim:                        # "Action" ... "Cut" markers, else energy detection (anavi/recordings/trim.py)
    frame_s: 0.02
    hop_s: 0.005
    noise_percentile: 10.0     # noise floor: this percentile of the frame levels
    on_db: 12.0                # active from this far above the floor ...
    off_db: 6.0                # ... until below this (hysteresis)
    merge_gap_s: 0.1
    marker_band_hz: [300.0, 3400.0]
    marker_min_s: 0.08         # a spoken marker lasts 0.08-1.2 s with >= 55 % of its energy in the band
    marker_max_s: 1.2
    marker_band_fraction: 0.55
    min_sound_s: 0.5           # the robot sound lasts at least this
    energy_merge_gap_s: 0.3
  compare:                     # measured vs predicted listener level (recordings with a panorama)
    model: checkpoint          # none | heuristic | checkpoint (then checkpoint: data/train/<model>/best.pt)
    checkpoint: data/train/look_rgb/best.pt
    level: lafmax_db           # lafmax_db | lzfmax_db | laeq_db | lzeq_db
  task_runner: {kind: threads, workers: 2, retries: 1, retry_delay_s: 1.0}

maps:
  # Acoustic maps of test scenes (anavi/maps): the simulator's max-dB label at every coarse cell for a fixed
  # listener (robot at every cell) or a fixed robot (listener at every cell), with a panorama per cell.
  scenes: []                   # test scene ids; empty: the first n_scenes test scenes by id
  n_scenes: 3
  spacing_m: 0.5               # coarse-cell lattice over the largest navigable component ...
  max_cells_per_scene: 40      # ... widened 0.1 m at a time until at most this many cells remain (the stage's time
                               # budget): the spacing actually used is per scene in maps.json, the evaluate stage's
                               # maps table and the report (0.7-1.6 m on the default's scenes, not 0.5 m)
  listeners_per_scene: 3       # fixed-listener maps per scene (anchors drawn farthest-point, seeded)
  robots_per_scene: 1          # fixed-robot maps per scene
  anchors: []                  # by hand: [{scene_id, kind: fixed_listener|fixed_robot, x, y}] replace drawn ones
  seed: 0
  indirect_ray_count: 1000     # rlr rays for the maps (rir.rlr otherwise); ~0.1 s per cell and map
  calls: 1                     # engine calls averaged per cell
  reciprocity_checks: 3        # cells per scene also simulated forward (summary.json: reciprocity)
  mark_db: 96.0                # pictures outline cells at or above this level (the paper's mark)
  chunk_cells: 20              # panoramas per render task
  task_runner: {kind: dask, workers: 2, retries: 2, retry_delay_s: 1.0}

pretrain:
  # The image encoder trained on the train split's renders to predict per-pixel depth and category (free
  # targets of the renderer), RGB-D with modality dropout so one checkpoint serves RGB, depth and RGB-D models
  # (anavi/models/pretrain.py).  Models with `weights: sim` start from it (no ImageNet file is needed).
  image_height: 64             # the models' input size
  image_width: 256
  epochs: 2
  batch_size: 32
  lr: 0.002
  weight_decay: 1.0e-4
  max_panoramas: 1000          # of the train split, evenly spaced by pose id (the make repro budget)
  val_panoramas: 48
  modality_dropout: {rgbd: 0.2, rgb: 0.5, depth: 0.3}
  category_weight: 0.5
  seed: 0
  threads: 2

train:
  # One entry per trained model (a DVC `train` stage each: data/train/<key>/).  Keys name the run; `name`
  # (the network) defaults to the key.  Unset fields take the paper's settings (anavi/config/learning.py ModelSpec):
  # Huber delta 0.1, AdamW lr 0.01 (weight decay 0.01), x0.95 every 10 epochs, batch 64, seed 42.
  # Learned models train with 3 seeds (n_seeds); the one with the lowest validation loss is the model.
  # Image encoders: `weights: sim` (pretrained on our renders by the pretrain stage), frozen, features
  # computed once per panorama and shared by every model on the same encoder (anavi/models/features.py).
  # Paper scale: params-paper.yaml (weights: imagenet, frozen: false, 256 x 1024 panoramas).
  models:                      # the default set; params/ablations.yaml holds the ablations (make ablations)
    heuristic: {}              # 120 - 20 log10(r); no training
    dislinreg: {}              # least squares on distance: a + b r
    distance_law: {}           # least squares a + b r / 10 + c log10 r: the look models' distance law alone
    oracle_geometry: {}        # reference row: least squares on distance + line of sight, same room, geodesic
    dirdismlp: {epochs: 100, patience: 20, n_seeds: 3}
    pano: {weights: sim, frozen: true, epochs: 60, patience: 15, n_seeds: 3}
    ego: {weights: sim, frozen: true, epochs: 60, patience: 15, n_seeds: 3}
    # direction-aware models: read the panorama along the listener's bearing (anavi/models/nets.py LookNet)
    look_rgb: {weights: sim, frozen: true, epochs: 30, patience: 10, n_seeds: 3, batch_size: 128, lr: 0.003, lr_step_epochs: 6, lr_gamma: 0.5, aux_weight: 0.3}
    look_depth: {weights: sim, frozen: true, epochs: 30, patience: 10, n_seeds: 3, batch_size: 128, lr: 0.003, lr_step_epochs: 6, lr_gamma: 0.5, aux_weight: 0.3}
    look_rgbd: {weights: sim, frozen: true, epochs: 30, patience: 10, n_seeds: 3, batch_size: 128, lr: 0.003, lr_step_epochs: 6, lr_gamma: 0.5, aux_weight: 0.3}

evaluate:
  split: test                  # held-out scenes
  models: []                   # run names under data/train; empty: every key of train.models
  baselines: [heuristic, dislinreg, distance_law, dirdismlp]   # every model's ratio to these (descriptive)
  # The claims, fixed before the test split is read (anavi/evaluation/claims.py): each primary model
  # against the reference, the candidate of lowest validation MAE; one Holm family at level alpha, on all
  # test pairs and on the pairs without line of sight.
  primary: [look_rgb, look_depth, look_rgbd]
  reference_candidates: [dislinreg, distance_law, dirdismlp]
  alpha: 0.05
  # epsilon grid (normalised units, 1/128 = 1 dB): the paper's grid plus 1, 3 and 5 dB
  eps_grid: [0.001, 0.007, 0.0078125, 0.009, 0.01, 0.02, 0.0234375, 0.025, 0.03, 0.0390625, 0.07, 0.1, 0.3, 0.5, 1.0]
  distance_bins_m: [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]   # ascending edges; the last bin is open
  bootstrap: 4000              # least scene-bootstrap resamples; more until each bound's Monte-Carlo error < mc_tol
  mc_tol: 0.005
  seed: 0
  device: cpu                  # cpu | cuda | auto
  batch_size: 256
  map_models: [look_rgbd, heuristic]   # runs whose acoustic maps are drawn beside the simulator's
  mark_db: 96.0                # cells at or above this level are marked on the maps (the paper's mark)
  # the listener's dB(A) of recorded actions (data/recordings profiles, robot/action/speed; empty: every calibrated
  # one) at the test listeners: exact convolution with the simulated IRs vs every model's predicted octave gains
  listener_actions: []
  listener_max_pairs: 0        # evenly spaced test pairs; 0: all
  task_runner: {kind: threads, workers: 2, retries: 1, retry_delay_s: 1.0}

report:
  title: "anavi: robot noise awareness from what the robot sees"

plan:
  # Noise-aware planning (anavi/planning), evaluated on the fixed-listener maps of the maps stage and judged
  # by the simulator.  Cost = time + noise_lambda x exposure (anavi/planning/cost.py): exposure in seconds at
  # exposure_ref_db, energy-summed over the path; lambda is seconds of travel per second at that level.
  seed: 0
  lattice_m: 0.2               # planning graph: blocks of 2 x 2 grid cells (a multiple of poses.cell_size_m)
  # the robot's sound: the octave spectrum of this recorded action profile (data/recordings, robot/action/speed);
  # every level, cost and Pareto point is then the listener's dB(A) (null: the paper's source_db + max_db - 120)
  action: stretch/move_forward/fast
  actions:                     # speeds; a speed with a profile of its own (stretch/move_forward/slow for slow)
    - {name: slow, speed_m_s: 0.25, source_db: 50.0}    # takes its spectrum and level, the others the spectrum
    - {name: normal, speed_m_s: 0.5, source_db: 58.0}   # of `action` at source_db = LAeq at 1 m, dB(A) (the
    - {name: fast, speed_m_s: 1.0, source_db: 64.0}     # paper's 62/70/76 dB at the robot, brought to 1 m: -12 dB)
  robot: stretch
  exposure_ref_db: 30.0
  noise_lambda: 1.0
  preset: null                 # video_call | sleeping | headphones | empty_home: lambda + hard limit instead
  lambda_grid: [0.0001, 0.0003, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0]   # the Pareto curve
  cost_sources: [simulator, anp, distance]   # simulator: ground truth (and the judge); anp: `model`
  model: look_rgbd             # data/train/<model>/best.pt
  n_triples: 60                # random start/goal/listener triples over the test scenes of data/maps
  min_start_goal_m: 3.0
  example_pictures: 3
  task_runner: {kind: sequential, workers: 1, retries: 0, retry_delay_s: 1.0}
