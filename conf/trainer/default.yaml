_target_: lightning.pytorch.trainer.Trainer
default_root_dir: ${paths.output_dir}
max_epochs: 4
accelerator: cpu
devices: 1
precision: 32
log_every_n_steps: 20
check_val_every_n_epoch: 1
deterministic: false
enable_model_summary: true
enable_progress_bar: true
limit_train_batches: null
limit_val_batches: null
limit_test_batches: null
gradient_clip_val: null
max_steps: -1
# checkpoints are written beside their name and renamed: never a truncated file under it
plugins:
  - _target_: trav_nets.tasks.checkpoint_io.AtomicCheckpointIO
