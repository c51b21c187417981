task_name: seed004
seed: 0
ckpt_path: null
test: true
export:
  enabled: true
  formats:
  - ts
  tolerance: 0.0001
  frame_factors: null
data:
  simulate:
    world:
      name: seed004_poisson
      size_m:
      - 10.0
      - 10.0
      resolution_m: 0.01953125
      texture_resolution_m: 0.01953125
      relief:
      - type: poisson_blur
        recipe: solve_2d
        height_range_m: 1.8
        sigma_px: 3.0
      classes:
        road:
          roughness_amplitude_m: 0.0
      regions:
        background: road
        layers: []
      obstacles: []
    robot:
      name: manta
      mass_kg: 30.0
      wheel_radius_m: 0.125
      wheel_width_m: 0.08
      wheel_mass_kg: 1.0
      track_m: 0.42
      wheelbase_m: 0.7
      footprint_m:
      - 1.0
      - 0.5
      body_size_m:
      - 0.96
      - 0.5
      - 0.25
      ground_clearance_m: 0.15
      max_speed_m_s: 1.0
      max_steer_deg: 30.0
      steering: ackermann
      steer_gain_nm_per_rad: 200.0
      max_wheel_torque_nm: 10.0
      wheel_velocity_gain: 60.0
      wheel_shape: sphere
      friction_cone: pyramidal
      tyre:
        solref:
        - 0.02
        - 1.0
        solimp:
        - 0.9
        - 0.95
        - 0.002
        friction_torsional: 0.01
        friction_rolling: 0.001
      bumper:
        size_m:
        - 0.04
        - 0.46
        - 0.1
        height_m: 0.22
        force_threshold_n: 2.0
      sensors:
        imu:
          rate_hz: 200.0
          T_base_imu:
            translation:
            - 0.0
            - 0.0
            - 0.3
            rpy_deg:
            - 0.0
            - 0.0
            - 0.0
          accel_noise_std_m_s2: 0.02
          gyro_noise_std_rad_s: 0.002
          accel_bias_std_m_s2: 0.02
          gyro_bias_std_rad_s: 0.001
        wheels:
          rate_hz: 50.0
          ticks_per_rev: 5000
          velocity_noise_std_rad_s: 0.01
        odometry:
          rate_hz: 50.0
          radius_scale_std: 0.01
          track_scale: 1.0
          track_scale_std: 0.03
        pose:
          rate_hz: 50.0
        bumper:
          rate_hz: 50.0
        cmd:
          rate_hz: 10.0
        camera:
          enabled: true
          rate_hz: 4.0
          width: 320
          height: 240
          fovy_deg: 60.0
          T_base_cam:
            translation:
            - 0.4
            - 0.0
            - 0.45
            pitch_down_deg: 25.0
          depth: true
          depth_format: png16_mm
          rgb_format: png
          near_m: 0.05
          far_m: 40.0
      topics:
        imu: /imu/data
        odometry: /odom
        pose: /ground_truth/odom
        wheels: /joint_states
        bumper: /bumper
        cmd: /cmd_vel
        rgb: /camera/color/image_raw
        depth: /camera/depth/image_raw
        camera_info: /camera/color/camera_info
        tf_static: /tf_static
        metadata: /trav_nets/recording
      frames:
        base: base_link
        odom: odom
        world: map
        camera: camera_color_optical_frame
        imu: imu_link
      wheel_joints:
      - front_left_wheel_joint
      - front_right_wheel_joint
      - rear_left_wheel_joint
      - rear_right_wheel_joint
    driver:
      type: seed004_runs
      runs_per_recording: 20
      goal_distance_m: 3.0
      goal_radius_m: 0.2
      time_limit_s: 10.0
      speed_m_s: 1.0
      heading_gain: 2.0
      settle_s: 0.5
      stuck_window_s: 3.0
      stuck_min_progress_m: 0.05
      capsize_deg: 60.0
      clearance_m: 0.6
      max_start_slope_deg: 90.0
      start_draws: 200
      edge_margin_m: 0.6
    recordings: 64
    seed: 0
    workers: 2
  _target_: trav_nets.data_modules.Seed004RunsDataModule
  _convert_: all
  default_recordings_dir: /tmp/fx/work/out/data/seed004
  recordings_dir: /tmp/fx/work/recs
  generate: auto
  source: sim
  cache_dir: null
  patch_size: 30
  patch_resolution_m: 0.1
  patch_offset_m: 1.5
  labels: {}
  val_worlds: 1
  test_worlds: 1
  split_seed: 0
  test_all_recordings: false
  batch_size: 128
  num_workers: 0
  pin_memory: false
callbacks:
  model_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: /tmp/fx/work/out/run/checkpoints
    filename: best_epoch{epoch:03d}
    monitor: val/auc
    mode: max
    save_top_k: 1
    save_last: false
    auto_insert_metric_name: false
  last_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: /tmp/fx/work/out/run/checkpoints
    filename: last
    monitor: null
    save_top_k: 1
    every_n_epochs: 1
    enable_version_counter: false
  lr_monitor: null
  figures:
    _target_: trav_nets.tasks.callbacks.TraversabilityFigures
    every_n_epochs: 1
    n_patches: 16
    map_headings: 8
trainer:
  _target_: lightning.pytorch.trainer.Trainer
  default_root_dir: /tmp/fx/work/out/run
  max_epochs: 1
  accelerator: cpu
  devices: 1
  precision: 32
  log_every_n_steps: 20
  check_val_every_n_epoch: 1
  deterministic: false
  enable_model_summary: true
  enable_progress_bar: false
  limit_train_batches: null
  limit_val_batches: null
  limit_test_batches: null
  gradient_clip_val: null
  max_steps: -1
  plugins:
  - _target_: trav_nets.tasks.checkpoint_io.AtomicCheckpointIO
model:
  _target_: trav_nets.tasks.HeightmapTraversabilityTask
  _convert_: all
  net: heightmap_cnn
  net_kwargs:
    channels:
    - 16
    - 32
    - 32
    hidden: 64
    dropout: 0.2
    height_scale_m: 0.1
  patch_size: 30
  resolution_m: 0.1
  patch_offset_m: 1.5
  lr: 0.003
  weight_decay: 0.0001
  pos_weight: auto
  flip_augment: true
  noise_augment_m: 0.005
paths:
  root_dir: /tmp/fx/work/out
  data_dir: /tmp/fx/work/out/data
  cache_dir: /tmp/fx/work/out/data/cache
  log_dir: /tmp/fx/work/out/runs
  output_dir: /tmp/fx/work/out/run
