# @package _global_
# learn one batch by heart: loss must go to ~0
trainer:
  overfit_batches: 1
  max_epochs: 40
  log_every_n_steps: 1
model:
  flip_augment: false
callbacks:
  figures: null
