# python simulate.py world=<name> robot=<name> recordings=N duration_s=T seed=S out=DIR
# The default: a small park data set (both lighting conditions) in under 3 minutes on 2 cores.
defaults:
  - world: park
  - robot: pioneer3at
  - driver: random_goals
  - paths: default
  - hydra: default
  - _self_

task_name: simulate
recordings: 8           # recordings to generate: indices start .. start + recordings - 1
start: 0                # first index (shards of one data set on several machines)
seed: 0                 # data-set seed: world and drive of recording i derive from (seed, i)
duration_s: 40.0        # simulated time per recording, seconds
recordings_per_world: 2 # consecutive recordings sharing one world (alternate lighting on the same terrain)
lighting: alternate     # uniform | nonuniform | alternate | random
camera: true            # render RGB + depth frames (rate and size from robot.sensors.camera)
workers: 2              # parallel worker processes
progress: true
overwrite: false        # re-simulate requested recordings of another config or damaged ones (else: error)
out: ${paths.data_dir}/sim/${world.name}
physics:
  timestep_s: 0.005
  visual_resolution_m: 0.10   # rendered surface; collisions use the world's full resolution
  shadow_size: 2048
  texture_max_px: 2048
  noslip_iterations: 3        # friction re-solved without soft-contact slip: held wheels do not creep on slopes (docs/simulation.md)
