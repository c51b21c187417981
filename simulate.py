"""Generate simulated recordings:
python simulate.py world=park robot=pioneer3at recordings=8 out=data/sim/park"""

import hydra
from omegaconf import DictConfig

from trav_nets.configs import to_plain
from trav_nets.sim import simulate_recordings


@hydra.main(config_path="conf", config_name="simulate", version_base="1.3")
def main(cfg: DictConfig) -> None:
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
    )
    print(f"recordings: {cfg.out}")


if __name__ == "__main__":
    main()
