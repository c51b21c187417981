# @package _global_
# The spectrogram CNN on proprioceptive windows (30 epochs, the model's own schedule,
# conf/schedule/proprio_cnn.yaml) under BorealTC's protocol (data.split=partitions: 5 s
# partitions dealt to 5 folds, 1.7 s windows cut inside them), the figure to compare with
# the paper's 93.96 %. On imported real data:
#   python -m trav_nets import borealtc SRC OUT
#   python train.py experiment=proprio_cnn data.recordings_dir=OUT data.fold=F    # F = 0..4
# data.split=recordings gives the figure on new drives, data.split=windows the older, leakier one.
defaults:
  - override /data: proprio
  - override /model: proprio_cnn

task_name: proprio_cnn
data:
  split: partitions
