# Where things go. root_dir is the directory train.py was started from.
root_dir: ${oc.env:TRAV_NETS_ROOT,.}
data_dir: ${paths.root_dir}/data
cache_dir: ${paths.data_dir}/cache
log_dir: ${paths.root_dir}/runs
# the run directory: metrics.json, checkpoints/, tensorboard/, predictor.ts, predictor.pt2
output_dir: ${hydra:runtime.output_dir}
