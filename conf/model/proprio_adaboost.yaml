# Sarvadevabhatla's accelerometric classifier: one-vs-all AdaBoost with softmax confidences (eq. 6-8)
# on Fourier features of the three accelerometer axes (89 bins each, 267 features).
# The family's callbacks (conf/callbacks/proprio.yaml: best by val/acc, class figures).
defaults:
  - override /callbacks@_global_.callbacks: proprio

_target_: trav_nets.tasks.ProprioBaselineTask
_convert_: all
baseline: AdaBoost
baseline_kwargs:
  n_rounds: 200
  scheme: one_vs_all
  softmax_k: 5.0
feature_channels: [imu.ax, imu.ay, imu.az]
n_coefficients: 89
