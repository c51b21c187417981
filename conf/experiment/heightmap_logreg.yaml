# @package _global_
# The Manta thesis's baseline: logistic regression on six patch statistics, same data and split.
defaults:
  - override /data: heightmap
  - override /model: heightmap_logreg

task_name: heightmap_logreg
