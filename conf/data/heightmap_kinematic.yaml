# Same data module, recordings from the kinematic stand-in rover (seconds, not minutes):
# for tests, laptops and when MuJoCo is not available. Not the simulator's labels.
defaults:
  - heightmap
  - _self_

default_recordings_dir: ${paths.data_dir}/heightmap_kinematic
source: kinematic
simulate:
  recordings: 12
