"""trav_nets: terrain traversability learned from a ground robot's own senses.

Data flows top to bottom (docs/frames.md has the frames and units):

- ``sim``: procedural worlds (terrain classes, stones, obstacles, vegetation) and a MuJoCo
  rover with IMU, wheels, odometry, bumper and RGB-D camera; writes recordings.
- ``recordings``: the on-disk format of one drive (atomic writer, lazy reader, validator),
  ROS bag and BorealTC import/export, ``inspect``.
- ``geometry``: rigid transforms and the pinhole camera.
- ``labels`` / ``features``: pure functions: self-supervised labels from the robot's own
  streams, the papers' hand-made features.
- ``baselines``: the papers' classical learners, checked against scikit-learn.
- ``data_modules``: cached datasets and LightningDataModules built from recordings.
- ``nets`` (plain nn.Modules) and ``tasks`` (thin LightningModules): what ``train.py`` fits,
  per model family: ``heightmap`` (traversability of heightmap patches) and ``proprio``
  (terrain classes from IMU and motor windows).
- ``export``: TorchScript / torch.export predictors with preprocessing and metadata inside.
- ``eval`` (metrics, tables, figures) and ``maps`` (grid and traversability maps).
- ``run``: orchestration of ``train.py``, ``evaluate.py`` and ``export.py``; reopening
  run directories.
- ``configs``: loading ``conf/`` without Hydra.

docs/architecture.md has the import layers (checked by ``lint-imports``) and how a model
family is added.
"""

__version__ = "0.2.0"
