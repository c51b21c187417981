# Lightning's DDP: several GPUs (devices) and machines (num_nodes) without code change.
defaults:
  - default

accelerator: auto
strategy: ddp
devices: auto
num_nodes: 1
# set sync_batchnorm=true on GPUs to share batch-norm statistics (not supported on CPU)
sync_batchnorm: false
