# The spectrogram CNN's training schedule, merged into `trainer` by conf/model/proprio_cnn.yaml:
# BorealTC's validation accuracy reaches 92 % at epoch 5 and 96 % by epoch 21
# (docs/proprioception.md), so the model trains for 30 epochs unless told otherwise.
max_epochs: 30
