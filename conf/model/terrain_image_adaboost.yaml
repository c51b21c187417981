# Sarvadevabhatla's visual classifier: one-vs-all AdaBoost with softmax confidences (eq. 6-8) on its
# 114 colour and texture features of a patch (Tables 1-2: v1-v4 of R, G, B, H, S, I; k-means
# on RGB, HSV and R/B, G/B; 30 DOOG responses). Learns terrain classes, so it sets
# data.target=class (conf/target/class.yaml). Fitted once (not exported: the features do not
# run as a dense frame predictor).
defaults:
  - /target@_global_.data: class
  - override /callbacks@_global_.callbacks: terrain_image

_target_: trav_nets.tasks.TerrainImageBaselineTask
_convert_: all
baseline: AdaBoost
baseline_kwargs:
  n_rounds: 200
  scheme: one_vs_all
  softmax_k: 5.0
features: sarvadevabhatla
tnud: false
max_train: 6000
seed: 0
