# Oriented heightmap patches labelled by simulated straight segments (Chavez-Garcia et al.
# 2018): Pioneer 3-AT over procedural 10 m x 10 m worlds at 2 cm, MuJoCo simulator. The
# world, robot and driver are the conf/world, conf/robot and conf/driver groups, composed
# into data.simulate (override e.g. world@data.simulate.world=heightmap_steps).
defaults:
  - /world@simulate.world: heightmap_mix
  - /robot@simulate.robot: pioneer3at
  - /driver@simulate.driver: straight_segments
  - _self_

_target_: trav_nets.data_modules.HeightmapTraversalDataModule
_convert_: all
# Recordings are read from recordings_dir; when it is empty they are simulated, but only
# into default_recordings_dir (generate: auto) or when asked (generate: true).
default_recordings_dir: ${paths.data_dir}/heightmap
recordings_dir: ${.default_recordings_dir}
generate: auto
source: sim
simulate:
  recordings: 32
  seed: 0
  driver:
    segments_per_recording: 20
  workers: 2
cache_dir: ${paths.cache_dir}
patch_size: 60
patch_resolution_m: 0.02
# patch centre this far ahead of the robot along its heading (0: centred on the robot)
patch_offset_m: 0.0
labels:
  window_s: 0.75
  progress_ratio: 0.8889      # threshold = ratio * speed * window = 0.10 m at 0.15 m/s, 0.75 s
  threshold_m: null           # set to override the derived threshold
  skip_start_s: 1.0
  skip_end_s: 1.0
  stride_s: 0.25
  max_tilt_deg: 70.0
  # windows ending less than this before a capsize or getting stuck are not traversable
  failure_horizon_s: 1.0
  drivers: [straight_segments]
val_worlds: 0.15
test_worlds: 0.2
split_seed: 0
test_all_recordings: false
batch_size: 128
num_workers: 0
pin_memory: false
