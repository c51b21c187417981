# Proprioceptive terrain classes (Sarvadevabhatla's accelerometric classifier, BorealTC): windows of
# the IMU (and motors when every recording has them) labelled by terrain class.
# Default data set: a simulated park (Husky, random goals, camera off), simulated into
# default_recordings_dir when absent. Real data: python -m trav_nets import borealtc SRC OUT,
# then data.recordings_dir=OUT. Protocols: data.split=recordings (whole recordings per split, the
# honest one), data.split=partitions (BorealTC's: 5 s partitions of each recording dealt to 5
# folds, windows cut inside them, data.fold=0..4) or data.split=windows (non-overlapping windows
# dealt to 5 folds at random: leakier than BorealTC's).
defaults:
  - /world@simulate.world: park
  - /robot@simulate.robot: husky
  - /driver@simulate.driver: random_goals
  - _self_

_target_: trav_nets.data_modules.ProprioDataModule
_convert_: all
default_recordings_dir: ${paths.data_dir}/proprio_park
recordings_dir: ${.default_recordings_dir}
generate: auto
simulate:
  recordings: 12
  seed: 0
  duration_s: 120.0
  workers: 2
  progress: true
cache_dir: ${paths.cache_dir}
window_s: 1.7              # BorealTC's window
hop_s: null                # null: window_s (windows do not overlap)
train_hop_s: null          # training windows every train_hop_s (overlapping, none touching a val/test window; BorealTC: 0.1); null: hop_s
rate_hz: null              # null: the recordings' common IMU rate (an error when they differ)
channels: auto             # auto: imu, plus motors when every recording has them; or a list
min_class_share: 0.75      # simulated windows whose majority class covers less are dropped
max_yaw_rate: null         # rad/s: windows turning faster are dropped (null: kept)
split: recordings          # recordings | partitions | windows
fold: 0                    # split=partitions|windows: the test fold
n_folds: 5
val_fraction: 0.15         # recordings: of each class's recordings; partitions, windows: of the training folds' partitions or windows
test_fraction: 0.2         # recordings: of each class's recordings
split_seed: 0
partition_s: 5.0           # split=partitions: BorealTC's partition of a recording
partition_hop_s: 0.1       # split=partitions: window starts inside a partition (BorealTC's stride)
test_all_recordings: false
batch_size: 64
num_workers: 0
pin_memory: false
