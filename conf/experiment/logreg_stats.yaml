# @package _global_
# Seed 004's baseline: logistic regression on six patch statistics, same data and split.
defaults:
  - override /data: heightmap_sim
  - override /model: logreg_stats

task_name: logreg_stats
