"""Every number of a job's config is checked where it enters, the key named.

A job (``train``, ``evaluate``, ``export``, ``simulate``) composes its config from the shipped
files and the user's overrides; before it runs, :func:`check_numbers` walks the composed config
and checks each value whose key a rule of :data:`RULES` matches: a number (never a bool or a
string such as ``data.batch_size=abc``), finite, a whole number where the key counts
something, and inside the key's range (``data.patch_resolution_m=0`` is refused, not trained
on one-point patches). Values are refused, never clamped or rounded.

Keys are matched with their list indices dropped (``world.obstacles[2].size_m.min[0]`` is
matched as ``world.obstacles.size_m.min``) by :func:`fnmatch.fnmatchcase` patterns, where
``*`` spans dots; the first rule that matches decides. The simulation's keys have one table,
:data:`SIMULATE_RULES`, used at the top of ``simulate.yaml`` and under ``data.simulate`` of a
training config. A world's keys are checked by the world's own validation
(:func:`trav_nets.sim.world_config.resolve_world_config`, which names them too).

``tests/test_config_numbers.py`` checks that every numeric key of every shipped config has a
rule and that every shipped value passes it, and generates bad values for each key.
"""

from __future__ import annotations

import argparse
import fnmatch
import math
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any


class ConfigNumberError(ValueError):
    """A config key holds a value that is not a number of its kind and range."""


@dataclass(frozen=True)
class Number:
    """What one key holds: a number of a kind in a range.

    Attributes:
        whole: the key counts something: an int (``2``, not ``2.0`` or ``2.5``).
        lo, hi: bounds (None: unbounded).
        lo_open, hi_open: the bound itself is excluded.
        nullable: ``null`` is allowed (the consumer's "not set").
        also: other accepted values (``trainer.max_steps=-1``: no limit).
    """

    whole: bool = False
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    nullable: bool = False
    also: tuple[Any, ...] = ()

    def expected(self) -> str:
        """The rule in words: ``a whole number >= 1``, ``a finite number in (0, 1]``."""
        kind = "a whole number" if self.whole else "a finite number"
        if self.lo is not None and self.hi is not None:
            left, right = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
            text = f"{kind} in {left}{_fmt(self.lo)}, {_fmt(self.hi)}{right}"
        elif self.lo is not None:
            text = f"{kind} {'>' if self.lo_open else '>='} {_fmt(self.lo)}"
        elif self.hi is not None:
            text = f"{kind} {'<' if self.hi_open else '<='} {_fmt(self.hi)}"
        else:
            text = kind
        extras = [repr(v) for v in self.also] + (["null"] if self.nullable else [])
        return text + (f" (or {', '.join(extras)})" if extras else "")

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` is what the key holds."""
        if value is None:
            return self.nullable
        if any(value == v and type(value) is type(v) for v in self.also):
            return True
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if self.whole and not isinstance(value, int):
            return False
        if not math.isfinite(value):
            return False
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return False
        return self.hi is None or not (value > self.hi or (self.hi_open and value == self.hi))


@dataclass(frozen=True)
class Delegated:
    """A numeric key whose value its consumer checks itself, naming it (``reason`` says who)."""

    reason: str


Rule = Number | Delegated


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


FINITE = Number()
POSITIVE = Number(lo=0.0, lo_open=True)
NON_NEGATIVE = Number(lo=0.0)
FRACTION = Number(lo=0.0, hi=1.0)
OPEN_FRACTION = Number(lo=0.0, hi=1.0, lo_open=True, hi_open=True)
COUNT = Number(whole=True, lo=1)
COUNT_OR_ZERO = Number(whole=True, lo=0)
SEED = Number(whole=True, lo=0)
ANGLE = Number(lo=-360.0, hi=360.0)

_WORLD = Delegated("the world's own validation, resolve_world_config, names the key")

#: the simulation's keys: simulate.yaml's top level, train.yaml's ``data.simulate``
SIMULATE_RULES: tuple[tuple[str, Rule], ...] = (
    ("world.*", _WORLD),
    ("recordings", COUNT_OR_ZERO),
    ("start", COUNT_OR_ZERO),
    ("seed", SEED),
    ("duration_s", POSITIVE),
    ("recordings_per_world", COUNT),
    ("workers", COUNT),
    ("physics.timestep_s", Number(lo=0.0, hi=0.1, lo_open=True)),
    ("physics.visual_resolution_m", POSITIVE),
    ("physics.shadow_size", COUNT),
    ("physics.texture_max_px", COUNT),
    ("physics.noslip_iterations", COUNT_OR_ZERO),
    # drivers (conf/driver/*.yaml)
    ("driver.goals", COUNT),
    ("driver.segments_per_recording", COUNT),
    ("driver.trials_per_recording", COUNT),
    ("driver.start_draws", COUNT),
    ("driver.capsize_deg", Number(lo=0.0, hi=180.0, lo_open=True)),
    ("driver.max_start_slope_deg", Number(lo=0.0, hi=90.0)),
    ("driver.heading_gain", POSITIVE),
    ("driver.settle_s", NON_NEGATIVE),
    ("driver.recovery_s", NON_NEGATIVE),
    ("driver.min_judged_s", NON_NEGATIVE),
    ("driver.*_s", POSITIVE),
    ("driver.*_m_s", POSITIVE),
    ("driver.*_rad_s", POSITIVE),
    ("driver.*_m", POSITIVE),
    # robots (conf/robot/*.yaml)
    ("robot.sensors.*.T_base_*.translation", FINITE),
    ("robot.sensors.*.T_base_*.rpy_deg", ANGLE),
    ("robot.sensors.camera.T_base_cam.pitch_down_deg", Number(lo=-90.0, hi=90.0)),
    ("robot.sensors.camera.fovy_deg", Number(lo=0.0, hi=180.0, lo_open=True, hi_open=True)),
    ("robot.sensors.camera.width", COUNT),
    ("robot.sensors.camera.height", COUNT),
    ("robot.sensors.wheels.ticks_per_rev", COUNT),
    ("robot.sensors.*_std*", NON_NEGATIVE),
    ("robot.sensors.*.rate_hz", POSITIVE),
    ("robot.sensors.odometry.track_scale", POSITIVE),
    ("robot.sensors.imu.drivetrain.anti_alias_fraction", Number(lo=0.0, hi=0.5, lo_open=True)),
    ("robot.sensors.imu.drivetrain.amplitudes_m_s2", NON_NEGATIVE),
    ("robot.sensors.imu.drivetrain.broadband_m_s2", NON_NEGATIVE),
    ("robot.sensors.imu.drivetrain.*", POSITIVE),
    ("robot.sensors.camera.*_m", POSITIVE),
    ("robot.max_steer_deg", Number(lo=0.0, hi=90.0, lo_open=True)),
    ("robot.tyre.solimp", Number(lo=0.0, hi=1.0, lo_open=True, hi_open=True)),
    ("robot.tyre.solref", POSITIVE),
    ("robot.tyre.friction_*", NON_NEGATIVE),
    ("robot.ground_clearance_m", NON_NEGATIVE),
    ("robot.*_m", POSITIVE),
    ("robot.*_kg", POSITIVE),
    ("robot.*_n", POSITIVE),
    ("robot.*_nm", POSITIVE),
    ("robot.*_m_s", POSITIVE),
    ("robot.*_gain", POSITIVE),
    ("robot.*_nm_per_rad", POSITIVE),
)

#: train.yaml's keys (besides ``data.simulate``)
TRAIN_RULES: tuple[tuple[str, Rule], ...] = (
    ("seed", SEED),
    ("export.tolerance", POSITIVE),
    ("trainer.max_epochs", Number(whole=True, lo=1, also=(-1,))),
    ("trainer.max_steps", Number(whole=True, lo=1, also=(-1,))),
    ("trainer.check_val_every_n_epoch", COUNT),
    ("trainer.log_every_n_steps", COUNT),
    (
        "trainer.precision",
        Delegated("Lightning's Trainer checks precision (16, 32, 'bf16-mixed'...)"),
    ),
    ("trainer.devices", Delegated("Lightning's Trainer checks devices (1, 'auto', [0, 1]...)")),
    ("trainer.*", Delegated("Lightning's Trainer checks its own arguments")),
    ("callbacks.*.save_top_k", Number(whole=True, lo=-1)),
    ("callbacks.*.every_n_epochs", COUNT),
    ("callbacks.figures.examples_per_class", COUNT),
    ("callbacks.figures.map_headings", COUNT),
    ("callbacks.figures.n_frames", COUNT),
    ("callbacks.figures.n_patches", COUNT),
    ("data.batch_size", COUNT),
    ("data.num_workers", COUNT_OR_ZERO),
    ("data.split_seed", SEED),
    ("data.n_folds", Number(whole=True, lo=2)),
    ("data.fold", COUNT_OR_ZERO),
    ("data.val_worlds", POSITIVE),  # then a fraction in (0, 1) or a count >= 1: split_worlds
    ("data.test_worlds", POSITIVE),
    ("data.val_fraction", OPEN_FRACTION),
    ("data.test_fraction", OPEN_FRACTION),
    ("data.rate_hz", Number(lo=0.0, lo_open=True, nullable=True)),
    ("data.labels.max_tilt_deg", Number(lo=0.0, hi=90.0, lo_open=True)),
    ("data.labels.progress_ratio", Number(lo=0.0, hi=1.0, lo_open=True)),
    ("data.labels.skip_*_s", NON_NEGATIVE),
    ("data.labels.failure_horizon_s", NON_NEGATIVE),
    ("data.labels.threshold_m", Number(lo=0.0, lo_open=True, nullable=True)),
    ("data.labels.*_s", POSITIVE),
    ("data.margin_px", COUNT_OR_ZERO),
    ("data.frame_stride", COUNT),
    ("data.patches_per_frame", COUNT),
    ("data.patch_px", COUNT),
    ("data.patch_size", COUNT),
    ("data.patch_offset_m", FINITE),
    ("data.min_distance_m", NON_NEGATIVE),
    ("data.min_speed_m_s", NON_NEGATIVE),
    ("data.min_class_share", FRACTION),
    ("data.border_paste_p", FRACTION),
    ("data.border_paste_max", Number(lo=0.0, hi=0.5, hi_open=True)),
    ("data.partition_s", POSITIVE),  # split=partitions (BorealTC: 5 s)
    ("data.partition_hop_s", POSITIVE),  # never null, unlike the other hops
    ("data.*hop_s", Number(lo=0.0, lo_open=True, nullable=True)),
    ("data.*_m", POSITIVE),
    ("data.*_m_s", POSITIVE),
    ("data.*_s", POSITIVE),
    ("data.augment.*_p", FRACTION),
    ("data.augment.hue", Number(lo=0.0, hi=0.5)),
    ("data.augment.exposure_stops", Number(lo=-4.0, hi=4.0)),
    ("data.augment.scale", POSITIVE),
    ("data.augment.shadow_strength", FRACTION),
    ("data.augment.shadow_flatten", FRACTION),
    ("data.augment.brightness", NON_NEGATIVE),
    ("data.augment.contrast", NON_NEGATIVE),
    ("data.augment.saturation", NON_NEGATIVE),
    ("data.augment.illuminant", NON_NEGATIVE),
    ("data.augment.shadow_tint", NON_NEGATIVE),
    ("data.augment.shadow_flatten_sigma_px", NON_NEGATIVE),
    ("model.lr", POSITIVE),
    ("model.seed", SEED),
    ("model.weight_decay", NON_NEGATIVE),
    ("model.label_smoothing", Number(lo=0.0, hi=1.0, hi_open=True)),
    ("model.tnud_threshold", FINITE),
    ("model.gain_augment", NON_NEGATIVE),
    ("model.noise_augment_m", NON_NEGATIVE),
    ("model.pos_weight", Number(lo=0.0, lo_open=True, nullable=True, also=("auto",))),
    ("model.*_weight", NON_NEGATIVE),
    ("model.huber_delta", POSITIVE),
    ("model.max_train", Number(whole=True, lo=1, nullable=True)),
    ("model.min_per_class", COUNT),
    ("model.n_coefficients", COUNT),
    ("model.stride", COUNT),
    ("model.net_kwargs.dropout", Number(lo=0.0, hi=1.0, hi_open=True)),
    ("model.net_kwargs.height_scale_m", POSITIVE),
    ("model.net_kwargs.experts.local_norm_px", POSITIVE),
    ("model.net_kwargs.channels", COUNT),
    ("model.net_kwargs.hidden", COUNT),
    ("model.net_kwargs.hop_length", COUNT),
    ("model.net_kwargs.n_fft", COUNT),
    ("model.net_kwargs.width", COUNT),
    ("model.baseline_kwargs.l2", NON_NEGATIVE),
    ("model.baseline_kwargs.softmax_k", POSITIVE),
    ("model.baseline_kwargs.hyper_subset", COUNT),
    ("model.baseline_kwargs.max_exact", COUNT),
    ("model.baseline_kwargs.n_inducing", COUNT),
    ("model.baseline_kwargs.n_rounds", COUNT),
    ("model.baseline_kwargs.restarts", COUNT_OR_ZERO),
)

#: evaluate.yaml's keys
EVALUATE_RULES: tuple[tuple[str, Rule], ...] = (
    ("seed", SEED),
    ("directions.seed", SEED),
    ("batch_size", COUNT),
    ("compare_max_train", COUNT),
    ("compare_cv_folds", Number(whole=True, lo=2, also=(0,))),
    ("headings", COUNT),
    ("directions.headings", COUNT),
    ("directions.cell_m", POSITIVE),
    ("frames", COUNT_OR_ZERO),
    ("pixel_frames", COUNT_OR_ZERO),
    ("maps", COUNT_OR_ZERO),
    ("perturb.*", NON_NEGATIVE),
    ("heightmap.size_m", Number(lo=0.0, lo_open=True, nullable=True)),
    ("heightmap.height_range_m", Number(lo=0.0, lo_open=True, nullable=True)),
)

#: export.yaml's keys
EXPORT_RULES: tuple[tuple[str, Rule], ...] = (("tolerance", POSITIVE),)

#: each job's table, and where in its config the simulation's keys lie
JOB_RULES: dict[str, tuple[tuple[tuple[str, Rule], ...], str | None]] = {
    "train": (TRAIN_RULES, "data.simulate"),
    "evaluate": (EVALUATE_RULES, None),
    "export": (EXPORT_RULES, None),
    "simulate": ((), ""),
}


def leaves(node: Any, key: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted key with list indices, value) of every leaf of a config's mappings and lists."""
    if isinstance(node, Mapping):
        for k, v in node.items():
            yield from leaves(v, f"{key}.{k}" if key else str(k))
    elif isinstance(node, Sequence) and not isinstance(node, str | bytes):
        for i, v in enumerate(node):
            yield from leaves(v, f"{key}[{i}]")
    else:
        yield key, node


def pattern_key(key: str) -> str:
    """``key`` as rules match it: list indices dropped."""
    return re.sub(r"\[\d+\]", "", key)


def rule_for(job: str, key: str) -> Rule | None:
    """The rule for ``key`` (dotted, from the top of ``job``'s config), or None."""
    table, sim_root = JOB_RULES[job]
    bare = pattern_key(key)
    if sim_root is not None and (not sim_root or bare.startswith(sim_root + ".")):
        table, bare = SIMULATE_RULES, bare[len(sim_root) + 1 if sim_root else 0 :]
    return next((rule for pattern, rule in table if fnmatch.fnmatchcase(bare, pattern)), None)


def check_numbers(job: str, cfg: Mapping[str, Any]) -> None:
    """Refuse a value that a rule of ``job``'s table does not accept, naming its key.

    Args:
        job: ``train``, ``evaluate``, ``export`` or ``simulate``.
        cfg: the composed config (resolved values), without ``hydra``.

    Raises:
        ConfigNumberError: ``<key>=<value>: expected <the rule in words>``; every bad key is
            listed, one a line.
    """
    problems = []
    for key, value in leaves(cfg):
        rule = rule_for(job, key)
        if isinstance(rule, Number) and not rule.accepts(value):
            problems.append(f"{key}={value!r}: expected {rule.expected()}")
    if problems:
        raise ConfigNumberError("\n  ".join(problems))


def check_config(job: str, cfg: Mapping[str, Any]) -> None:
    """:func:`check_numbers`, then the world's own validation of the world the job simulates.

    Raises:
        ConfigNumberError: a number refused (every one listed), or a world config key that
            the world's validation refuses, named from the top of the job's config
            (``data.simulate.world: world config key 'relief[0].amplitude_m': ...``).
    """
    check_numbers(job, cfg)
    _, sim_root = JOB_RULES[job]
    if sim_root is None:
        return
    sim = cfg
    for part in sim_root.split(".") if sim_root else []:
        sim = sim.get(part) if isinstance(sim, Mapping) else None
    world = sim.get("world") if isinstance(sim, Mapping) else None
    if not isinstance(world, Mapping):
        return
    from trav_nets.sim.world_config import WorldConfigError, resolve_world_config  # MuJoCo

    try:
        resolve_world_config(world)
    except WorldConfigError as e:
        where = f"{sim_root}.world" if sim_root else "world"
        raise ConfigNumberError(f"{where}: {e}") from None


def argument(rule: Number) -> Callable[[str], float | int]:
    """An argparse ``type=`` that parses a command-line option by ``rule`` (argparse prints
    ``argument --window-s: expected a finite number > 0, got '-1'``, exit 2)."""

    def parse(text: str) -> float | int:
        try:
            value: float | int = int(text) if rule.whole else float(text)
        except ValueError:
            value = math.nan
        if not rule.accepts(value):
            raise argparse.ArgumentTypeError(f"expected {rule.expected()}, got {text!r}")
        return value

    return parse
