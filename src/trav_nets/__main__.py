"""``python -m trav_nets <command>``: a small dispatcher.

Each entry of ``COMMAND_MODULES`` is a module with ``register(subparsers)`` (adding its
commands, each with ``set_defaults(func=...)``) and optionally ``run(args) -> int`` that
turns its own errors into messages. Add a module here to add commands.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = ["trav_nets.recordings.cli", "trav_nets.spectra_cli", "trav_nets.experts_cli"]


def build_parser() -> tuple[argparse.ArgumentParser, dict[str, object]]:
    parser = argparse.ArgumentParser(
        prog="python -m trav_nets", description="trav_nets command-line tools"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    owners: dict[str, object] = {}
    for name in COMMAND_MODULES:
        module = importlib.import_module(name)
        before = set(sub.choices)
        module.register(sub)
        for cmd in set(sub.choices) - before:
            owners[cmd] = module
    return parser, owners


def main(argv: list[str] | None = None) -> int:
    parser, owners = build_parser()
    args = parser.parse_args(argv)
    module = owners[args.command]
    if hasattr(module, "run"):
        return int(module.run(args))
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
