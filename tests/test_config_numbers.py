"""Principle 1 of docs/reliability.md: every number of a job's config is checked where it
enters, the key named (trav_nets.cli.numbers)."""

from __future__ import annotations

import copy
import math
import os
import re
from functools import cache
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf

from helpers import EXPERIMENTS, compose_config, file_states
from trav_nets.cli import main
from trav_nets.cli.numbers import (
    ConfigNumberError,
    Delegated,
    Number,
    check_config,
    leaves,
    rule_for,
)

#: every shipped config a job composes: train with each experiment and each data/model pair
#: the configs pair by default, the other jobs as they are
COMPOSITIONS = [
    ("train", ()),
    *(("train", (f"experiment={e}",)) for e in EXPERIMENTS),
    ("train", ("data=heightmap_kinematic",)),
    ("train", ("data=proprio", "model=proprio_adaboost")),
    ("train", ("data=terrain_image", "model=terrain_image_adaboost")),
    ("train", ("data=terrain_image", "model=terrain_image_gp")),
    ("evaluate", ()),
    ("export", ("ckpt_path=some.ckpt",)),
    ("simulate", ()),
]


@cache
def _composed(job: str, overrides: tuple[str, ...]) -> dict:
    cfg = compose_config(job, list(overrides))
    values = OmegaConf.to_container(cfg, resolve=False)
    values.pop("hydra", None)
    return values


def _is_number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _numeric_keys() -> list[tuple[str, tuple[str, ...], str]]:
    return sorted(
        {
            (job, ov, key)
            for job, ov in COMPOSITIONS
            for key, value in leaves(_composed(job, ov))
            if _is_number(value)
        }
    )


NUMERIC_KEYS = _numeric_keys()


def _set(cfg: dict, key: str, value: object) -> None:
    """Set the leaf at a dotted key with list indices (``a.b[2].c``)."""
    parts = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", key)]
    node = cfg
    for p in parts[:-1]:
        node = node[p]
    node[parts[-1]] = value


def test_every_numeric_key_of_the_shipped_configs_has_a_rule_its_values_pass():
    uncovered, refused = [], []
    for job, ov in COMPOSITIONS:
        for key, value in leaves(_composed(job, ov)):
            rule = rule_for(job, key)
            if _is_number(value) and rule is None:
                uncovered.append(f"{job} {key}")
            interpolation = isinstance(value, str) and value.startswith("${")
            if isinstance(rule, Number) and not rule.accepts(value) and not interpolation:
                refused.append(f"{job} {' '.join(ov)} {key}={value!r}")
    assert not uncovered, "numeric keys without a rule in trav_nets.cli.numbers:\n" + "\n".join(
        uncovered
    )
    assert not refused, "shipped values a rule refuses:\n" + "\n".join(refused)
    for job, ov in COMPOSITIONS:  # and the composed configs themselves pass, resolved
        cfg = OmegaConf.to_container(compose_config(job, list(ov), Path("/tmp/x")), resolve=True)
        cfg.pop("hydra", None)
        check_config(job, cfg)


def _bad_values(rule: Number | Delegated) -> st.SearchStrategy:
    """Values ``rule`` refuses: not numbers, not finite, fractional counts, out of range."""
    common = st.sampled_from(["abc", "1e3x", "", True, float("nan"), float("inf"), -math.inf])
    if not isinstance(rule, Number):
        return common
    options = [common.filter(lambda v, r=rule: not r.accepts(v))]
    if rule.whole:
        options.append(st.floats(0.5, 1e6).filter(lambda v: not float(v).is_integer()))
    if rule.lo is not None:
        below = st.floats(-1e9, rule.lo, exclude_max=not rule.lo_open)
        options.append(below.filter(lambda v, r=rule: not r.accepts(v)))
    if rule.hi is not None:
        above = st.floats(rule.hi, 1e9, exclude_min=not rule.hi_open)
        options.append(above.filter(lambda v, r=rule: not r.accepts(v)))
    return st.one_of(*options)


@st.composite
def _bad_config(draw: st.DrawFn) -> tuple[str, str, dict, object]:
    job, ov, key = draw(st.sampled_from(NUMERIC_KEYS))
    rule = rule_for(job, key)
    if isinstance(rule, Delegated) and "world" not in rule.reason:
        return job, key, {}, None  # Lightning's own checks: not ours to test
    value = draw(_bad_values(rule))
    cfg = copy.deepcopy(_composed(job, ov))
    _set(cfg, key, value)
    return job, key, cfg, value


def _named(message: str, key: str) -> bool:
    """Whether ``message`` names ``key``: all of it, or (a world's key, which the world's
    validation names from the world down) the world and the key's name."""
    if key in message:
        return True
    head, _, rest = key.partition("world.")
    leaf = re.sub(r"\[\d+\]$", "", rest.rsplit(".", 1)[-1])
    top = rest.split(".", 1)[0]
    return f"{head}world" in message and leaf in message and top.split("[")[0] in message


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_bad_config())
def test_a_bad_value_of_any_numeric_key_is_refused_naming_it(case):
    job, key, cfg, value = case
    if not cfg:
        return
    with pytest.raises(ConfigNumberError) as e:
        check_config(job, cfg)
    assert _named(str(e.value), key), (key, value, str(e.value))


@pytest.mark.parametrize(
    "rule,good,bad",
    [
        (Number(whole=True, lo=1), [1, 7], [0, 1.0, 2.5, "2", True, None]),
        (Number(lo=0.0, lo_open=True), [1e-9, 3, 2.5], [0, 0.0, -1, math.nan, math.inf]),
        (Number(lo=0.0, hi=1.0), [0, 0.0, 0.5, 1], [-1e-12, 1.0000001, math.nan]),
        (Number(whole=True, lo=1, also=(-1,)), [-1, 1], [0, -2, -1.0]),
        (Number(lo=0.0, nullable=True, also=("auto",)), [None, "auto", 0.0], ["Auto", -1]),
    ],
)
def test_rules_accept_and_refuse_as_their_words_say(rule, good, bad):
    assert all(rule.accepts(v) for v in good), rule.expected()
    assert not any(rule.accepts(v) for v in bad), rule.expected()


def test_rules_in_words():
    assert Number(whole=True, lo=1).expected() == "a whole number >= 1"
    assert Number(lo=0.0, hi=1.0, lo_open=True).expected() == "a finite number in (0, 1]"
    assert Number(whole=True, lo=1, also=(-1,)).expected() == "a whole number >= 1 (or -1)"


def test_every_bad_key_is_listed_at_once():
    cfg = copy.deepcopy(_composed("train", ()))
    cfg["data"]["batch_size"] = "abc"
    cfg["data"]["patch_resolution_m"] = 0
    with pytest.raises(ConfigNumberError) as e:
        check_config("train", cfg)
    assert sorted(line.strip() for line in str(e.value).splitlines()) == [
        "data.batch_size='abc': expected a whole number >= 1",
        "data.patch_resolution_m=0: expected a finite number > 0",
    ]


@pytest.mark.parametrize(
    "job,argv,message",
    [
        ("train", ["data.batch_size=abc"], "data.batch_size='abc': expected a whole number >= 1"),
        ("train", ["data.patch_resolution_m=0"], "data.patch_resolution_m=0: expected"),
        (
            "train",
            ["data.simulate.world.relief.0.amplitude_m=nan"],
            "data.simulate.world: relief[0] (smooth_noise): world config key 'amplitude_m'",
        ),
        ("evaluate", ["batch_size=0", "predictor_path=p.ts"], "batch_size=0: expected"),
        ("export", ["ckpt_path=x.ckpt", "tolerance=-1"], "tolerance=-1: expected"),
        ("simulate", ["duration_s=-1"], "duration_s=-1: expected a finite number > 0"),
    ],
)
def test_each_job_refuses_a_bad_number_before_writing_anything(
    job, argv, message, tmp_path, capsys, monkeypatch
):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "keep.txt").write_text("a file of the user's")
    before = file_states(tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("TRAV_NETS_TRACEBACK", raising=False)
    code = main([job, *argv, f"paths.root_dir={tmp_path}"])
    err = capsys.readouterr().err
    assert code == 2, err[-2000:]
    line = next(x for x in err.splitlines() if x.startswith(f"trav-nets {job}: "))
    assert message in line, line
    after = file_states(tmp_path)
    changed = {k for k in after if before.get(k) != after[k] and not k.startswith("runs" + os.sep)}
    assert changed == set(), changed
    assert not (tmp_path / "data" / "heightmap").exists()


@pytest.mark.parametrize(
    "argv,message",
    [
        (["calibrate", "speed", "x", "--window-s", "-1"], "argument --window-s: expected a finite"),
        (["calibrate", "speed", "x", "--min-speed", "nan"], "argument --min-speed: expected"),
        (
            ["spectra", "--sim", "a", "--real", "b", "--out", "c", "--segment-samples", "1.5"],
            "argument --segment-samples: expected a whole number >= 2, got '1.5'",
        ),
        (["table", "paired", "a", "b", "--replicates", "0"], "argument --replicates: expected"),
    ],
)
def test_command_options_are_checked_by_the_same_rules(argv, message, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    assert message in capsys.readouterr().err
