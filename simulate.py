"""Generate simulated recordings: python simulate.py world=park robot=pioneer3at runs=8 out=data/sim/park"""

import hydra
from omegaconf import DictConfig


@hydra.main(config_path="conf", config_name="simulate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from trav_nets.configs import to_plain
    from trav_nets.sim import simulate_recordings

    world = to_plain(cfg.world)
    world.setdefault("name", cfg.world.get("name", "world"))
    simulate_recordings(
        cfg.out,
        runs=cfg.runs,
        seed=cfg.seed,
        start=cfg.start,
        world=world,
        robot=to_plain(cfg.robot),
        driver=to_plain(cfg.driver),
        duration_s=cfg.duration_s,
        camera=cfg.camera,
        lighting=cfg.lighting,
        runs_per_world=cfg.runs_per_world,
        physics=to_plain(cfg.physics),
        workers=cfg.workers,
        progress=cfg.progress,
    )
    print(f"recordings: {cfg.out}")


if __name__ == "__main__":
    main()
