# @package _global_
# The Manta thesis's protocol: the Manta's 3 m runs on Poisson/blur worlds, path squares, the CNN.
# python train.py experiment=manta_thesis [model=heightmap_logreg]
defaults:
  - override /data: heightmap_manta_thesis

task_name: manta_thesis
