# The patch CNN's training schedule, merged into `trainer` by conf/model/patch_cnn.yaml.
max_epochs: 8
