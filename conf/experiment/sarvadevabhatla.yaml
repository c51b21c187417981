# @package _global_
# Sarvadevabhatla (visual and accelerometric correlation): the patch CNN trained for terrain classes
# (and the vibration cost) on Sarvadevabhatla's ground-grid cells of the simulated park, both
# lightings. python evaluate.py ckpt_path=<run> then prints the model beside Sarvadevabhatla's
# visual, accelerometric and fused AdaBoost classifiers (Tables 3-5, eq. 15, section 4.2.1;
# docs/vision.md).
defaults:
  - override /data: terrain_image
  - override /model: terrain_image_cnn

task_name: sarvadevabhatla
data:
  target: class
  patch_kind: cell
