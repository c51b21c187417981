# python train.py [model=...] [data=...] [trainer=cpu|gpu|ddp] [experiment=...] [debug=fdr|overfit|limit]
# The default job: the heightmap-patch traversability CNN (the Manta thesis's successor) on
# simulated straight runs over procedural heightmaps.
defaults:
  - _self_
  - data: heightmap
  # before model: a model config may pick its family's callbacks and its training schedule
  # (conf/model/proprio_cnn.yaml: conf/callbacks/proprio.yaml, conf/schedule/proprio_cnn.yaml)
  - callbacks: default
  - trainer: cpu
  - model: heightmap_cnn
  - logger: tensorboard
  - paths: default
  - hydra: default
  - experiment: null
  - debug: null

task_name: train
seed: 0
# resume an interrupted run: ckpt_path=<run>/checkpoints/last.ckpt
ckpt_path: null
test: true
export:
  enabled: true
  formats: [ts, pt2]
  tolerance: 1.0e-4
  # terrain_image models: also frame_predictor.{ts,pt2}, whole frames of the recordings'
  # camera read distance-matched with these factors, e.g. [1,2,3] (docs/vision.md section 5)
  frame_factors: null
