# Oriented heightmap patches labelled by simulated straight runs (Chavez-Garcia et al. 2018):
# Pioneer 3-AT at 0.15 m/s over procedural 10 m x 10 m maps at 2 cm, physics simulator.
_target_: trav_nets.data_modules.HeightmapTraversalDataModule
_convert_: all
recordings_dir: ${paths.data_dir}/heightmap_sim
source: simulator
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
cache_dir: ${paths.cache_dir}
patch_size: 60
patch_resolution_m: 0.02
labels:
  window_s: 0.75
  progress_ratio: 0.8889      # threshold = ratio * speed * window = 0.10 m at 0.15 m/s, 0.75 s
  threshold_m: null           # set to override the derived threshold
  skip_start_s: 1.0
  skip_end_s: 1.0
  stride_s: 0.25
  max_tilt_deg: 70.0
  drivers: [straight_runs]
val_maps: 0.15
test_maps: 0.2
split_seed: 0
test_all_maps: false
batch_size: 128
num_workers: 0
pin_memory: false
