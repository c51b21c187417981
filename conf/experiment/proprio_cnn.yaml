# @package _global_
# The spectrogram CNN on proprioceptive windows (30 epochs, the model's own schedule,
# conf/schedule/proprio_cnn.yaml). On imported real data:
#   python -m trav_nets import borealtc SRC OUT
#   python train.py experiment=proprio_cnn data.recordings_dir=OUT data.split=windows
# (the same as model=proprio_cnn data=proprio ...)
defaults:
  - override /data: proprio
  - override /model: proprio_cnn

task_name: proprio_cnn
