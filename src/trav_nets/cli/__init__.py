"""The command line: ``trav-nets <command>`` and ``python -m trav_nets <command>`` (one entry).

Two kinds of command:

- the Hydra jobs of :mod:`trav_nets.cli.jobs` (``train``, ``evaluate``, ``export``,
  ``simulate``), whose arguments are Hydra overrides (``model=... data=...``); the top-level
  ``train.py``, ``evaluate.py``, ``export.py`` and ``simulate.py`` call the same function;
- argparse commands, one module per group in :data:`COMMAND_MODULES`, each with
  ``register(subparsers)`` (adding its commands, each with ``set_defaults(func=...)``) and
  optionally ``run(args) -> int`` that turns its own errors into messages. Add a module there
  to add a group. Building the parser imports neither Lightning nor MuJoCo; a command imports
  what it needs when it runs.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = [
    "trav_nets.cli.recordings",
    "trav_nets.cli.spectra",
    "trav_nets.cli.experts",
    "trav_nets.cli.tables",
    "trav_nets.cli.calibrate",
]

#: the Hydra jobs (:mod:`trav_nets.cli.jobs`); their help is Hydra's own (``train --help``)
HYDRA_COMMANDS = ("train", "evaluate", "export", "simulate")


def build_parser(prog: str = "trav-nets") -> tuple[argparse.ArgumentParser, dict[str, object]]:
    """The argparse parser of every command, and the module that owns each command."""
    from trav_nets.cli.jobs import SUMMARIES

    parser = argparse.ArgumentParser(
        prog=prog,
        description="trav_nets: terrain-traversability learning from a robot's own senses. "
        "'<command> --help' says what a command reads and writes.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in HYDRA_COMMANDS:
        sub.add_parser(name, help=f"{SUMMARIES[name]} (Hydra overrides; {name} --help)")
    owners: dict[str, object] = {}
    for name in COMMAND_MODULES:
        module = importlib.import_module(name)
        before = set(sub.choices)
        module.register(sub)
        for cmd in set(sub.choices) - before:
            owners[cmd] = module
    return parser, owners


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run one command; its exit status.

    Args:
        argv: the arguments after the program name (default ``sys.argv[1:]``).
        prog: the name a Hydra job's user errors are printed under (default
            ``trav-nets <command>``; the top-level scripts pass ``train.py`` and so on).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in HYDRA_COMMANDS:
        from trav_nets.cli.jobs import run_job

        return run_job(argv[0], argv[1:], prog)
    parser, owners = build_parser()
    args = parser.parse_args(argv)
    module = owners[args.command]
    if hasattr(module, "run"):
        return int(module.run(args))
    return int(args.func(args))
