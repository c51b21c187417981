# The terrain_image family: best checkpoint by the lowest val/loss, the training objective
# (the cost's Huber loss, plus the class head's NLL when data.target=class: val/rmse alone
# would pick a class head at random); frames with the predicted classes and cost over them
# in TensorBoard.
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "best_epoch{epoch:03d}"
  monitor: val/loss
  mode: min
  save_top_k: 1
  save_last: false
  auto_insert_metric_name: false
last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  every_n_epochs: 1
  enable_version_counter: false
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
figures:
  _target_: trav_nets.tasks.callbacks.TerrainImageFigures
  every_n_epochs: 2
  n_frames: 3
