"""Result tables over runs and seeds: ``table runs|heightmap|patches|paired`` and ``combine``.
Registered by :mod:`trav_nets.cli`; the tables are :mod:`trav_nets.eval.runs`,
:mod:`trav_nets.eval.over_seeds` and :mod:`trav_nets.eval.paired`.

The commands import :mod:`trav_nets.eval` when they run (it imports torch and MuJoCo), so
that building the parser stays light; the library checks the flags' values. A bad input (a missing folder or file, a folder without the method named, folders of other
patches) prints one line ``trav_nets <command>: <message>`` naming the file, and exits with
status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from trav_nets.cli.numbers import COUNT, SEED, argument


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``table`` group and the ``combine`` command."""
    _register_tables(sub)
    _register_combine(sub)


def _register_tables(sub: argparse._SubParsersAction) -> None:
    table = sub.add_parser(
        "table",
        help="tables over the runs of a sweep or the seeds of evaluate.py folders",
        description="Print result tables (markdown) of train.py and evaluate.py output folders.",
    )
    table_sub = table.add_subparsers(
        dest="table_command", required=True, metavar="{runs,heightmap,patches,paired}"
    )
    runs = table_sub.add_parser(
        "runs",
        help="mean and spread of test metrics over a sweep's runs, grouped by what varies",
        description="Reads every <run>/metrics.json and <run>/config.yaml below FOLDER (a "
        "train.py -m multirun); prints one row per group of runs (by --by, default every config "
        "key that differs, seeds excepted): runs, mean +- std [min, max] of each metric, and for "
        "two groups the paired differences per seed. Writes nothing.",
    )
    runs.add_argument("folder", type=Path, help="a folder of train.py runs")
    runs.add_argument("--by", nargs="*", default=None, help="config keys to group by")
    runs.add_argument(
        "--metric", nargs="*", default=None, help="default: test/auc test/acc test/bacc"
    )
    runs.set_defaults(func=_runs)
    _register_seed_tables(table_sub)


def _register_seed_tables(table_sub: argparse._SubParsersAction) -> None:
    hm = table_sub.add_parser(
        "heightmap",
        help="the heightmap family's Table 5 over several evaluations: mean and spread",
        description="Reads the table.json of each heightmap evaluate.py folder (one per seed); "
        "prints per table (held_out, cross_validation) each method's mean +- std of AUC, "
        "accuracy and balanced accuracy, and its AUC minus the first row's. Writes nothing.",
    )
    hm.add_argument("dirs", nargs="+", type=Path, help="evaluate.py output folders")
    hm.set_defaults(func=_heightmap)

    pt = table_sub.add_parser(
        "patches",
        help="the terrain_image comparison table over seeds, with paired differences",
        description="Reads the table.json (and metrics.json) of each terrain_image evaluate.py "
        "folder, given as DIR or LABEL=DIR (a variant's rows: '<method> (LABEL)'); prints each "
        "method's mean +- std over the seeds (the _s<seed> in the folder's name) and its "
        "per-seed difference to --paired-with. Writes nothing.",
    )
    pt.add_argument("dirs", nargs="+", help="evaluate.py output folders, each DIR or LABEL=DIR")
    pt.add_argument("--paired-with", default="patch_cnn", help="the reference method")
    pt.set_defaults(func=_patches)

    pp = table_sub.add_parser(
        "paired",
        help="two terrain_image methods patch by patch, with a bootstrap over recordings, seeds",
        description="Reads the predictions.csv of evaluate.py folders of method A and B (paired "
        "by held-out set and by the _s<seed> in the folder's name); prints per set the accuracy "
        "of A and B and A - B per seed, and 95 %% intervals of A - B with recordings and seeds "
        "resampled and with the seeds fixed. Writes nothing.",
    )
    pp.add_argument("--a", nargs="+", required=True, type=Path, help="folders of method A")
    pp.add_argument("--b", nargs="+", required=True, type=Path, help="folders of method B")
    pp.add_argument("--method-a", default=None, help="A's method name, if a folder has several")
    pp.add_argument("--method-b", default=None)
    pp.add_argument("--lighting", default="all", help="all, uniform or nonuniform")
    pp.add_argument("--purity", default="all", help="all, pure (purity 1) or mixed")
    pp.add_argument("--replicates", type=argument(COUNT), default=10000)
    pp.add_argument("--rng", type=argument(SEED), default=0, help="the bootstrap's random seed")
    pp.set_defaults(func=_paired)


def _register_combine(sub: argparse._SubParsersAction) -> None:
    cb = sub.add_parser(
        "combine",
        help="two methods' class probabilities combined patch by patch, as a third method",
        description="Reads the predictions.csv of two terrain_image evaluate.py folders of the "
        "same test patches; writes OUT/predictions.csv (through a temporary file) holding the "
        "patches and the combined method's NAME/class and NAME/p_<class> (product: normalised "
        "a_k b_k; mean: (a_k + b_k) / 2), which 'table paired' reads as any other method. Give "
        "OUT the seed in its name (..._s0).",
    )
    cb.add_argument("a", type=Path, help="evaluate.py folder of method A")
    cb.add_argument("b", type=Path, help="evaluate.py folder of method B")
    cb.add_argument("out", type=Path, help="folder for the combined predictions.csv")
    cb.add_argument("--rule", default="product", help="product or mean")
    cb.add_argument("--name", default=None, help="the combined method's name")
    cb.add_argument("--method-a", default=None)
    cb.add_argument("--method-b", default=None)
    cb.set_defaults(func=_combine)


def _runs(args: argparse.Namespace) -> int:
    from trav_nets.eval.runs import load_runs, runs_table  # deferred: torch

    runs = load_runs(args.folder)
    print(runs_table(runs, args.by, args.metric, folder=args.folder))
    return 0


def _heightmap(args: argparse.Namespace) -> int:
    from trav_nets.eval.over_seeds import heightmap_spread, heightmap_tables  # deferred: torch

    tables = heightmap_tables(args.dirs)
    for which in ("held_out", "cross_validation"):
        text = heightmap_spread(tables, which)
        if text:
            print(text)
    return 0


def _patches(args: argparse.Namespace) -> int:
    from trav_nets.eval.over_seeds import patch_rows, patch_table  # deferred: torch

    print(patch_table(patch_rows(args.dirs), args.paired_with))
    return 0


def _paired(args: argparse.Namespace) -> int:
    from trav_nets.eval.paired import paired_report, read_predictions  # deferred: torch

    a = [read_predictions(d, args.method_a) for d in args.a]
    b = [read_predictions(d, args.method_b) for d in args.b]
    report = paired_report(
        a, b, lighting=args.lighting, purity=args.purity, replicates=args.replicates, rng=args.rng
    )
    print(report)
    return 0


def _combine(args: argparse.Namespace) -> int:
    from trav_nets.eval.paired import combine_predictions  # deferred: torch

    acc = combine_predictions(
        args.a,
        args.b,
        args.out,
        rule=args.rule,
        name=args.name,
        method_a=args.method_a,
        method_b=args.method_b,
    )
    name = args.name or f"{args.rule} of two"
    print(
        f"{args.out / 'predictions.csv'}: {int(acc['patches'])} patches; accuracy a "
        f"{acc['a']:.4f}, b {acc['b']:.4f}, {name} {acc['combined']:.4f}"
    )
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the command; a ValueError or a missing file becomes one line and exit status 2."""
    command = " ".join(c for c in (args.command, getattr(args, "table_command", None)) if c)
    try:
        return args.func(args)
    except (ValueError, OSError) as e:
        print(f"trav_nets {command}: {e}", file=sys.stderr)
        return 2
