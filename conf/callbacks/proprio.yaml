# The proprio family: best checkpoint by val/acc; confusion matrix and spectrograms per class.
# best: highest val/acc (tested and exported at the end); last: every epoch, for resuming
model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "best_epoch{epoch:03d}"
  monitor: val/acc
  mode: max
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
  _target_: trav_nets.tasks.callbacks.TerrainClassFigures
  every_n_epochs: 1
  examples_per_class: 4
