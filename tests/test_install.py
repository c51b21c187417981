"""The package installed from a wheel works outside the checkout: ``trav-nets train``, its
``--help`` and ``--cfg job``, a user's own config folder, and ``trav-nets export``.

The wheel is built from a copy of the sources (nothing is written into the checkout) and
installed without dependencies into a fresh virtual environment that sees this one's
packages through a ``.pth`` line (which adds the folder but runs none of its ``.pth`` files,
so this environment's editable install of trav_nets stays invisible there).
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import venv
from pathlib import Path

import pytest
import yaml

from helpers import ROOT, tiny_world


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: int = 600) -> str:
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{cmd}\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return res.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """(the fresh environment's bin folder, the environment to run it in)."""
    tmp = tmp_path_factory.mktemp("install")
    source = tmp / "source"
    for name in ("src", "conf"):
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy(ROOT / name, source / name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TRAV_NETS_CONF_DIR")}
    pip = [sys.executable, "-m", "pip"]
    _run(
        [*pip, "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(tmp), "."], source, env
    )
    (wheel,) = tmp.glob("trav_nets-*.whl")
    fresh = tmp / "env"
    venv.create(fresh, with_pip=False)
    (purelib,) = (fresh / "lib").glob("python*/site-packages")
    (purelib / "current_env.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    _run(
        [*pip, "--python", str(fresh / "bin" / "python"), "install", "-q", "--no-deps", str(wheel)],
        tmp,
        env,
    )
    shutil.rmtree(source)
    return fresh / "bin", {**env, "MUJOCO_GL": env.get("MUJOCO_GL", "egl")}


def test_the_wheel_carries_the_configs(installed):
    bin_dir, env = installed
    out = _run(
        [
            str(bin_dir / "python"),
            "-c",
            "import trav_nets, trav_nets.configs as c; print(trav_nets.__file__); print(c.conf_dir())",
        ],
        bin_dir.parent,
        env,
    )
    package, conf = (Path(line) for line in out.split())
    assert package.is_relative_to(bin_dir.parent), package  # the wheel's copy, not the checkout
    assert conf == package.parent / "conf"
    assert (conf / "train.yaml").is_file() and (conf / "world" / "park.yaml").is_file()


def test_help_and_cfg_job_from_anywhere(installed, tmp_path):
    bin_dir, env = installed
    listing = _run([str(bin_dir / "trav-nets"), "--help"], tmp_path, env)
    for command in ("train", "evaluate", "export", "simulate", "bag", "validate"):
        assert command in listing
    helped = _run([str(bin_dir / "trav-nets"), "train", "--help"], tmp_path, env)
    assert "run directory" in helped and "model: " in helped  # our header, Hydra's groups
    job = yaml.safe_load(
        _run(
            [
                str(bin_dir / "trav-nets"),
                "train",
                "--cfg",
                "job",
                "model=proprio_cnn",
                "data=proprio",
            ],
            tmp_path,
            env,
        )
    )
    assert job["model"]["_target_"] == "trav_nets.tasks.ProprioClassificationTask"
    assert job["data"]["_target_"] == "trav_nets.data_modules.ProprioDataModule"


def test_train_export_evaluate_simulate_outside_the_checkout_with_a_users_world(
    installed, tmp_path
):
    """A user's own world (their config folder, through --config-dir) trains, exports and
    evaluates, and the simulator drives it."""
    bin_dir, env = installed
    user_conf = tmp_path / "my_conf"
    (user_conf / "world").mkdir(parents=True)
    world = {**tiny_world(), "name": "my_world"}
    (user_conf / "world" / "my_world.yaml").write_text(yaml.safe_dump(world))
    work = tmp_path / "elsewhere"
    work.mkdir()
    out = _run(
        [
            str(bin_dir / "trav-nets"),
            "train",
            "--config-dir",
            str(user_conf),
            "data=heightmap_kinematic",
            "world@data.simulate.world=my_world",
            "data.simulate.recordings=4",
            "data.simulate.driver.segments_per_recording=12",
            "data.patch_size=24",
            "data.patch_resolution_m=0.04",
            "data.val_worlds=1",
            "data.test_worlds=1",
            "trainer.max_epochs=1",
            "trainer.enable_progress_bar=false",
            "logger=[]",
            "callbacks.lr_monitor=null",
            "export.formats=[ts]",
        ],
        work,
        env,
    )
    run = Path(out.strip().splitlines()[-1].removeprefix("run directory:").strip())
    assert run.is_relative_to(work / "runs" / "train"), run
    assert (run / "predictor.ts").is_file() and (run / "metrics.json").is_file()
    recordings = sorted((work / "data" / "heightmap_kinematic").glob("*/recording.json"))
    assert len(recordings) == 4
    for path in recordings:  # driven in the user's own world
        assert json.loads(path.read_text())["meta"]["world"]["name"] == "my_world", path
    (best,) = (run / "checkpoints").glob("best*.ckpt")
    exported = _run(
        [
            str(bin_dir / "trav-nets"),
            "export",
            f"ckpt_path={best}",
            f"out_dir={tmp_path / 'exported'}",
            "formats=[ts,pt2]",
        ],
        work,
        env,
    )
    assert "ts:" in exported and "pt2:" in exported
    assert {p.name for p in (tmp_path / "exported").iterdir()} >= {"predictor.ts", "predictor.pt2"}
    evaluated = _run(
        [str(bin_dir / "trav-nets"), "evaluate", f"ckpt_path={run}", "maps=0"], work, env
    )
    out_dir = Path(evaluated.strip().splitlines()[-1].removeprefix("run directory:").strip())
    assert out_dir.is_relative_to(work / "runs") and (out_dir / "metrics.json").is_file()
    sim_out = tmp_path / "simulated"
    _run(
        [str(bin_dir / "trav-nets"), "simulate", "--config-dir", str(user_conf),
         "world=my_world", "recordings=1", "duration_s=1", "camera=false", "workers=1",
         f"out={sim_out}"],
        work, env,
    )  # fmt: skip
    (recording,) = sim_out.glob("*/recording.json")
    assert json.loads(recording.read_text())["meta"]["world"]["name"] == "my_world"
