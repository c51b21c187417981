"""The package list, which pyproject.toml cannot state with a found and a mapped package at once:
every package under src/, and the top-level conf/ as ``trav_nets.conf`` (mapped in
pyproject.toml's ``[tool.setuptools.package-dir]``). Everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(packages=[*find_packages("src"), "trav_nets.conf"])
