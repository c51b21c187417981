# @package _global_
# The class recipe (experiment=terrain_image_class) as a product of two experts
# (trav_nets.nets.PatchCNNExperts): the patch CNN and the same net without brightness (its
# input log RGB less the local mean of its log intensity, sigma 16 px). Under non-uniform
# light the first names shaded ground by its brightness and the second loses the sunlit
# concrete that only brightness tells from road; the product of their class probabilities
# keeps what each gets right (docs/vision.md, section 7, "A product of two experts"):
#   python train.py experiment=terrain_image_class_experts [seed=S data.split_seed=S]
#   python evaluate.py ckpt_path=<run> recordings_dir=<held-out recordings>
# Each expert learns from its own loss on the same batches (train_each). Training and the
# exported predictor cost about twice the class recipe's.
defaults:
  - terrain_image_class

task_name: terrain_image_class_experts
model:
  net: patch_cnn_experts
  net_kwargs:
    experts:
      - {}
      - local_norm_px: 16.0
    train_each: true
