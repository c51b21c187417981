# The patch CNN's training schedule, merged into `trainer` by conf/model/terrain_image_cnn.yaml.
max_epochs: 8
