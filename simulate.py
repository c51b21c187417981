"""Generate simulated recordings:
python simulate.py world=park robot=pioneer3at recordings=8 out=data/sim/park

A user error (a bad argument, an unknown key, an output folder holding recordings of another
config) is one line ``simulate.py: <message>`` on stderr and exit status 2."""

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from trav_nets.configs import reject_added_keys, to_plain
from trav_nets.entry import report_errors
from trav_nets.sim import simulate_recordings


@hydra.main(config_path="conf", config_name="simulate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with report_errors("simulate.py"):
        reject_added_keys(
            HydraConfig.get().overrides.task, Path(__file__).parent / "conf", "simulate"
        )
        world = to_plain(cfg.world)
        world.setdefault("name", cfg.world.get("name", "world"))
        simulate_recordings(
            cfg.out,
            recordings=cfg.recordings,
            seed=cfg.seed,
            start=cfg.start,
            world=world,
            robot=to_plain(cfg.robot),
            driver=to_plain(cfg.driver),
            duration_s=cfg.duration_s,
            camera=cfg.camera,
            lighting=cfg.lighting,
            recordings_per_world=cfg.recordings_per_world,
            physics=to_plain(cfg.physics),
            workers=cfg.workers,
            progress=cfg.progress,
            overwrite=cfg.overwrite,
        )
    print(f"recordings: {cfg.out}")


if __name__ == "__main__":
    main()
