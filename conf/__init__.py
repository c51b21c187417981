"""The configs of trav_nets, installed as the package ``trav_nets.conf`` (see setup.py)."""
