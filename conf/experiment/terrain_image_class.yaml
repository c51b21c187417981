# @package _global_
# The patch CNN's recipe for terrain classes (and the vibration cost beside them), measured
# against Sarvadevabhatla's AdaBoost on five held-out sets of simulated worlds (docs/vision.md
# section 7, "Cell labels with a margin"):
#   python train.py experiment=terrain_image_class [seed=S data.split_seed=S]
#   python evaluate.py ckpt_path=<run> recordings_dir=<held-out recordings>
# - each training patch is cut with 16 px (0.075 m) of real ground around it, so that the
#   net's edge cells see ground, as they do in a whole frame, not zero padding;
# - each 8 px cell of the net's map learns the class under its own centre (the class maps
#   of the recordings' truth/, or the recording's one terrain where there is none);
# - a patch's class is read at its centre cell, whose field then lies wholly on the ground.
# Training takes about 3 times as long as the plain recipe (the 96 px images and their
# class maps are zoomed together). The baselines (model=terrain_image_adaboost, terrain_image_gp) learn
# from one label per patch: train them with data.target=class alone.
defaults:
  - override /data: terrain_image
  - override /model: terrain_image_cnn

task_name: terrain_image_class
data:
  target: class
  class_labels: cells
  margin_px: 16
model:
  net_kwargs:
    class_pool: centre
