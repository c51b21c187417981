# python export.py ckpt_path=<run>/checkpoints/best*.ckpt [out_dir=...] [formats=[ts,pt2,onnx]]
defaults:
  - _self_
  - paths: default
  - hydra: default

task_name: export
ckpt_path: ???
# default: the training run directory of the checkpoint
out_dir: null
name: predictor
formats: [ts, pt2]
tolerance: 1.0e-4
