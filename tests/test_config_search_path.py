"""A user's own config folder extends ours: Hydra's composition and the library's look-ups
by name search it (``--config-dir`` or ``TRAV_NETS_CONFIG_PATH``); a bad folder, or a file
of the user's with the name of one of ours (which Hydra would pass over), is an error naming
the flag or variable."""

from __future__ import annotations

import pytest
import yaml

from trav_nets.cli import main
from trav_nets.configs import CONFIG_PATH_ENV, conf_dir, config_dirs, load_group, load_robot_config
from trav_nets.sim.world_config import load_world_config


def _user_conf(tmp_path):
    conf = tmp_path / "my_conf"
    (conf / "robot").mkdir(parents=True)
    (conf / "world").mkdir()
    (conf / "data").mkdir()
    robot = {**load_robot_config("pioneer3at"), "name": "my_robot", "wheel_radius_m": 0.123}
    (conf / "robot" / "my_robot.yaml").write_text(yaml.safe_dump(robot))
    my_park = {**load_group("world", "park"), "size_m": [7.0, 7.0]}
    (conf / "world" / "my_park.yaml").write_text(yaml.safe_dump(my_park))
    my_data = {"defaults": ["heightmap_kinematic", "_self_"], "patch_size": 33}
    (conf / "data" / "my_data.yaml").write_text(yaml.safe_dump(my_data))
    return conf


def test_library_lookups_search_the_users_folder(tmp_path, monkeypatch):
    conf = _user_conf(tmp_path)
    monkeypatch.setenv(CONFIG_PATH_ENV, str(conf))
    assert config_dirs() == [conf_dir(), conf.resolve()]
    assert load_robot_config("my_robot")["wheel_radius_m"] == 0.123
    assert load_world_config("my_park")["size_m"] == [7.0, 7.0]
    assert load_robot_config("pioneer3at")["name"] == "pioneer3at"  # ours still found


def test_hydra_composes_a_users_data_config(tmp_path, capsys):
    conf = _user_conf(tmp_path)
    code = main(["train", "--config-dir", str(conf), "--cfg", "job", "data=my_data"])
    assert code == 0
    job = yaml.safe_load(capsys.readouterr().out)
    assert job["data"]["patch_size"] == 33  # the user's key
    assert job["data"]["source"] == "kinematic"  # from our heightmap_kinematic it extends


def test_the_environment_variable_reaches_hydra(tmp_path, monkeypatch, capsys):
    conf = _user_conf(tmp_path)
    monkeypatch.setenv(CONFIG_PATH_ENV, str(conf))
    assert main(["simulate", "--cfg", "job", "robot=my_robot", "world=my_park"]) == 0
    job = yaml.safe_load(capsys.readouterr().out)
    assert job["robot"]["wheel_radius_m"] == 0.123
    assert job["world"]["size_m"] == [7.0, 7.0]


def test_a_config_folder_that_is_not_one_is_named(tmp_path, monkeypatch, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["simulate", "--config-dir", str(afile), "--cfg", "job"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("trav-nets simulate: --config-dir") and "not a folder" in err
    monkeypatch.setenv(CONFIG_PATH_ENV, str(tmp_path / "missing"))
    assert main(["train", "--cfg", "job"]) == 2
    err = capsys.readouterr().err
    assert CONFIG_PATH_ENV in err and "missing" in err and "not a folder" in err


def test_a_users_file_with_the_name_of_ours_is_refused(tmp_path, monkeypatch, capsys):
    """Hydra searches ``conf/`` first and would read our park.yaml instead of the user's."""
    conf = _user_conf(tmp_path)
    (conf / "world" / "park.yaml").write_text(yaml.safe_dump(load_group("world", "park")))
    assert main(["simulate", "--config-dir", str(conf), "--cfg", "job"]) == 2
    err = capsys.readouterr().err
    assert "--config-dir" in err and str(conf / "world" / "park.yaml") in err
    assert "name of one of trav_nets' configs" in err
    monkeypatch.setenv(CONFIG_PATH_ENV, str(conf))
    with pytest.raises(ValueError, match=r"world/park\.yaml has the name"):
        load_robot_config("my_robot")
