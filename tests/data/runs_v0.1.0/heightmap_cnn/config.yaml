task_name: train
seed: 0
ckpt_path: null
test: true
export:
  enabled: true
  formats:
  - ts
  - pt2
  tolerance: 0.0001
data:
  _target_: trav_nets.data_modules.HeightmapTraversalDataModule
  _convert_: all
  recordings_dir: /tmp/legacy/recs
  source: kinematic
  simulate:
    maps: 32
    seed: 0
    world: heightmap_mix
    robot: pioneer3at
    driver:
      type: straight_runs
      speed_m_s: 0.15
      run_duration_s: 10.0
      runs_per_recording: 20
    workers: 2
  cache_dir: /tmp/legacy/cache
  patch_size: 24
  patch_resolution_m: 0.04
  labels:
    window_s: 0.75
    progress_ratio: 0.8889
    threshold_m: null
    skip_start_s: 1.0
    skip_end_s: 1.0
    stride_s: 0.25
    max_tilt_deg: 70.0
    drivers:
    - straight_runs
  val_maps: 1
  test_maps: 1
  split_seed: 0
  test_all_maps: false
  batch_size: 64
  num_workers: 0
  pin_memory: false
model:
  _target_: trav_nets.tasks.HeightmapTraversabilityTask
  _convert_: all
  net: heightmap_cnn
  net_kwargs:
    channels:
    - 4
    - 4
    - 4
    hidden: 8
    dropout: 0.2
    height_scale_m: 0.1
  patch_size: 24
  resolution_m: 0.04
  lr: 0.003
  weight_decay: 0.0001
  pos_weight: auto
  flip_augment: true
  noise_augment_m: 0.005
trainer:
  _target_: lightning.pytorch.trainer.Trainer
  default_root_dir: /tmp/legacy/heightmap_cnn/run
  max_epochs: 1
  accelerator: cpu
  devices: 1
  precision: 32
  log_every_n_steps: 20
  check_val_every_n_epoch: 1
  deterministic: false
  enable_model_summary: false
  enable_progress_bar: false
  limit_train_batches: 2
  limit_val_batches: null
  limit_test_batches: null
  gradient_clip_val: null
  max_steps: -1
callbacks:
  model_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: /tmp/legacy/heightmap_cnn/run/checkpoints
    filename: best_epoch{epoch:03d}
    monitor: val/auc
    mode: max
    save_top_k: 1
    save_last: false
    auto_insert_metric_name: false
  last_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: /tmp/legacy/heightmap_cnn/run/checkpoints
    filename: last
    monitor: null
    save_top_k: 1
    every_n_epochs: 1
    enable_version_counter: false
  lr_monitor: null
  figures: null
paths:
  root_dir: /tmp/legacy/heightmap_cnn
  data_dir: /tmp/legacy/heightmap_cnn/data
  cache_dir: /tmp/legacy/heightmap_cnn/data/cache
  log_dir: /tmp/legacy/heightmap_cnn/runs
  output_dir: /tmp/legacy/heightmap_cnn/run
