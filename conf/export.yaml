# python export.py ckpt_path=<run>/checkpoints/best*.ckpt [out_dir=...] [formats=[ts,pt2,onnx]]
defaults:
  - _self_
  - paths: default
  - hydra: default

task_name: export
ckpt_path: ???
# default: the training run directory of the checkpoint
out_dir: null
# file name; default: predictor (frame_predictor when distance-matched)
name: null
# terrain_image models: read frames distance-matched, enlarging far rows by these factors,
# e.g. [1,2,3] (docs/vision.md); frames must then have the calibrated camera's size
frame_factors: null
# calibration.json, recording or folder of recordings; default: the run's recordings
frame_calibration: null
formats: [ts, pt2]
tolerance: 1.0e-4
