"""trav_nets: terrain traversability learned from a ground robot's own senses."""

__version__ = "0.1.0"
