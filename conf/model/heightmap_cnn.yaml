# Fully convolutional CNN on oriented heightmap patches (zero-sum first layer: offset invariant).
_target_: trav_nets.tasks.HeightmapTraversabilityTask
_convert_: all
net: heightmap_cnn
net_kwargs:
  channels: [16, 32, 32]
  hidden: 64
  dropout: 0.2
  height_scale_m: 0.1
patch_size: ${data.patch_size}
resolution_m: ${data.patch_resolution_m}
patch_offset_m: ${data.patch_offset_m}
lr: 3.0e-3
weight_decay: 1.0e-4
pos_weight: auto
flip_augment: true
# height noise (std drawn per patch in [0, 5 mm]): robustness to noisy, quantised real maps
noise_augment_m: 0.005
