# @package _global_
# a few batches per epoch, two epochs
trainer:
  max_epochs: 2
  limit_train_batches: 3
  limit_val_batches: 2
  limit_test_batches: 2
  log_every_n_steps: 1
