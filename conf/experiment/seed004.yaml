# @package _global_
# Seed 004's protocol: the Manta's 3 m runs on Poisson/blur worlds, path squares, the CNN.
# python train.py experiment=seed004 [model=logreg_stats]
defaults:
  - override /data: seed004

task_name: seed004
