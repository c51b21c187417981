# The patch CNN (trav_nets.nets.PatchCNN): fully convolutional, stride 8, a vibration-cost
# head and a terrain-class head (the latter learned with data.target=class). Trained on
# 64 px rectified patches; exported as a dense whole-frame predictor (kind terrain_image).
# The family's callbacks (conf/callbacks/terrain_image.yaml: best by val/loss) and
# schedule (conf/schedule/terrain_image_cnn.yaml).
defaults:
  - /schedule@_global_.trainer: terrain_image_cnn
  - override /callbacks@_global_.callbacks: terrain_image

_target_: trav_nets.tasks.TerrainImageTask
_convert_: all
net: patch_cnn
net_kwargs:
  width: 32
  dropout: 0.1
  class_pool: mean  # mean of the cells' logits; prob_mean: of their probabilities; centre: at the centre pixel
cost_weight: 1.0
class_weight: 1.0
huber_delta: 1.0
# class targets 1 - e on the label, e / K on every class (0: plain labels)
label_smoothing: 0.0
class_weights: null  # or auto: N / (K n_k) of the training split (docs/vision.md section 7)
lr: 2.0e-3
weight_decay: 1.0e-4
