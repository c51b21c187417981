"""Self-supervised labellers: pure functions from the robot's own streams to labels."""

from trav_nets.labels.advancement import AdvancementLabels, advancement_labels

__all__ = ["AdvancementLabels", "advancement_labels"]
