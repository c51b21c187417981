# Spectrogram CNN on raw proprioceptive windows (BorealTC's design as the starting point):
# Hamming spectrogram inside the net, per-channel normalisation from the training windows.
# The family's callbacks (conf/callbacks/proprio.yaml: best by val/acc, class figures) and its
# schedule (conf/schedule/proprio_cnn.yaml: 30 epochs; trainer.max_epochs=N still overrides).
defaults:
  - /schedule@_global_.trainer: proprio_cnn
  - override /callbacks@_global_.callbacks: proprio

_target_: trav_nets.tasks.ProprioClassificationTask
_convert_: all
net: proprio_cnn
net_kwargs:
  n_fft: 32
  hop_length: 8
  channels: [32, 64, 64]
  dropout: 0.2
class_weights: auto
lr: 3.0e-3
weight_decay: 1.0e-4
label_smoothing: 0.0
gain_augment: 0.0
