model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "best_epoch{epoch:03d}"
  monitor: val/auc
  mode: max
  save_last: true
  auto_insert_metric_name: false
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
figures:
  _target_: trav_nets.tasks.callbacks.TraversabilityFigures
  every_n_epochs: 1
  n_patches: 16
  map_headings: 8
