# @package _global_
# The spectrogram CNN on proprioceptive windows, trained to convergence (30 epochs; BorealTC's
# 2,700 windows: about 9 minutes on 2 CPU cores). On imported real data:
#   python -m trav_nets import borealtc SRC OUT
#   python train.py experiment=proprio_cnn data.recordings_dir=OUT data.split=windows
defaults:
  - override /data: proprio
  - override /model: proprio_cnn

task_name: proprio_cnn
trainer:
  max_epochs: 30
