# Merged into `data` by a model config that learns terrain classes (conf/model/terrain_image_adaboost.yaml):
# the patch data's training labels are then the classes, not only the vibration cost.
target: class
