# @package _global_
# The paper setting: CNN on 60x60 patches at 2 cm from the physics simulator.
# python train.py experiment=heightmap_cnn
defaults:
  - override /data: heightmap
  - override /model: heightmap_cnn

task_name: heightmap_cnn
