# @package _global_
# one batch of train, val and test: does the whole path run?
trainer:
  fast_dev_run: true
  enable_model_summary: false
export:
  tolerance: 1.0e-4
