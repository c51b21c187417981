# @package _global_
# learn one batch by heart: the training loss must go to ~0 (add model.flip_augment=false
# for the CNN so the batch is really the same every step)
trainer:
  overfit_batches: 1
  max_epochs: 40
  log_every_n_steps: 1
