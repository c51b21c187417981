"""simulate.py: user errors are one line on stderr with exit status 2 (no traceback), the
``overwrite`` key, and ``reject_added_keys`` (``+key=value`` adding an undeclared key)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from trav_nets.configs import UnknownKeyError, added_keys, reject_added_keys
from trav_nets.sim import recording_name

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MUJOCO_GL": "egl"}


def _simulate_py(tmp_path: Path, *overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            sys.executable,
            str(ROOT / "simulate.py"),
            "camera=false",
            "progress=false",
            f"hydra.run.dir={tmp_path / 'hydra'}",
            *overrides,
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
        timeout=300,
    )


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("recordings=abc", "simulate.py: recordings='abc': expected a whole number >= 0"),
        ("out={afile}", "simulate.py: output folder {afile}: {afile} is a file, not a folder"),
        ("+foo=1", "simulate.py: override '+foo=1': 'foo' is not a key of simulate.yaml"),
    ],
)
def test_simulate_py_reports_user_errors_in_one_line(tmp_path, override, expected):
    afile = tmp_path / "afile"
    afile.write_text("")
    res = _simulate_py(tmp_path, f"out={tmp_path / 'out'}", override.format(afile=afile))
    assert res.returncode == 2, res.stderr[-3000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(expected.format(afile=afile)), res.stderr
    assert "Traceback" not in res.stderr + res.stdout
    assert not (tmp_path / "out").exists()


def test_simulate_py_overwrite_key_redoes_a_recording_of_another_config(tmp_path):
    out = tmp_path / "out"
    common = ("world=flat_test", "recordings=1", "seed=3", f"out={out}", "workers=1")
    assert _simulate_py(tmp_path, *common, "duration_s=1").returncode == 0
    res = _simulate_py(tmp_path, *common, "duration_s=2")
    assert res.returncode == 2
    assert "duration_s: 1 -> 2" in res.stderr and "overwrite=true" in res.stderr
    res = _simulate_py(tmp_path, *common, "duration_s=2", "overwrite=true")
    assert res.returncode == 0, res.stderr[-3000:]
    rec = json.loads((out / recording_name("flat_test", 3, 0) / "recording.json").read_text())
    assert rec["meta"]["duration_budget_s"] == 2


def test_reject_added_keys_allows_groups_and_declared_keys_only():
    conf = ROOT / "conf"
    declared = set(yaml.safe_load((conf / "simulate.yaml").read_text())) - {"defaults"}
    declared |= {"world", "robot", "driver", "paths", "hydra"}  # its defaults list
    allowed = [
        "duration_s=3",
        "+world=park",  # a config group
        "+experiment=heightmap_baby",
        "++world.zero_mean=false",  # nested: the world config validates it
        "++seed=2",
        "+hydra.job.env_set.X=1",
        "~physics.shadow_size",
    ]
    reject_added_keys(allowed, conf, "simulate")
    for bad, key in [
        ("+foo=1", "foo"),
        ("++bar.x=2", "bar.x"),
        ("+worlds.size_m=1", "worlds.size_m"),
    ]:
        with pytest.raises(UnknownKeyError) as err:
            reject_added_keys(["seed=1", bad], conf, "simulate")
        message = str(err.value)
        assert f"'{key}' is not a key of simulate.yaml" in message
        listed = set(
            message.split("valid top-level keys: ")[1].strip("[]").replace("'", "").split(", ")
        )
        assert listed == declared


def test_added_keys_agree_with_hydras_parser():
    from hydra.core.override_parser.overrides_parser import OverridesParser

    overrides = [
        "+foo=1",
        "++bar.x=2",
        "+world=park",
        "world=park",
        "+experiment/x@y=z",
        "~a",
        "duration_s=5",
        "+a.b='c=d'",
        "++x@_global_=1",
        "+w.classes.road.friction=[0.8,0.1]",
    ]
    parsed = OverridesParser.create().parse_overrides(overrides)
    expected = [(o.input_line, o.key_or_group) for o in parsed if o.is_add() or o.is_force_add()]
    assert added_keys(overrides) == expected
