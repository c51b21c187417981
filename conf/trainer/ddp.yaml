# Lightning's DDP: several GPUs (devices) and machines (num_nodes) without code change.
defaults:
  - default

accelerator: auto
strategy: ddp
devices: auto
num_nodes: 1
sync_batchnorm: true
