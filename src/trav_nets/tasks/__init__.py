"""Thin LightningModules around plain nets and baseline learners."""

from trav_nets.tasks.traversability import ClassicalTask, HeightmapTraversabilityTask

__all__ = ["ClassicalTask", "HeightmapTraversabilityTask"]
