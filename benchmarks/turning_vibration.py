"""Turning vibration of the simulated skid-steer rover (issue 10, section 3).

    python benchmarks/turning_vibration.py                       # the robot as configured
    python benchmarks/turning_vibration.py --variants            # + one change at a time
    python benchmarks/turning_vibration.py --robot husky --set tyre.solimp=[0.9,0.95,0.002]
    python benchmarks/turning_vibration.py --physics noslip_iterations=0
    python benchmarks/turning_vibration.py --skip-park --skip-borealtc

Prints the standard deviation of the IMU's vertical specific force `az` (as recorded:
averaged over the IMU period, noise and bias included) in 1 s windows, averaged over the
windows, for short drives on the flat_test strips (physics only, no camera):

- `road`, `gravel`: straight at 0.4 m/s;
- `turn`, `g.turn`: turning in place at 0.8 rad/s (on road: both directions);
- `arc`: 0.3 m/s and 0.5 rad/s on road;
- `turn_w / road_w`: turning in place at the drivers' maximum yaw rate (random_goals,
  1.2 rad/s) against driving straight at the same wheel speed (`omega * track / 2`);

with the in-place yaw rate reached (gyro `wz`) over the command, the share of (step, wheel)
pairs with the wheel out of contact while turning in place (`lift`), and the ratios the issue
asks for (turning / straight on road: at most 1.5; gravel / road: at least 3). Then the first
recordings of the default park data set (`conf/simulate.yaml`: random_goals, 40 s; camera
off), cut into 1 s windows labelled by the truth class under the robot, and the gravel / road
ratio over all windows, turns included. Also one wheel alone, a sphere sliding on a plane
(the mechanism: with a contact that is rigid from first touch it hops), and the side effects on road slopes of 10-30 deg:
the creep of the parked rover and its climbing speed. Last, when ../shared/data/borealtc is present, the same
statistic on the real Husky recordings, straight (|wz| < 0.1 rad/s) against turning
(|wz| > 0.3 rad/s) windows.
"""

from __future__ import annotations

import argparse
import copy
import os
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from trav_nets.recordings import open_recording  # noqa: E402
from trav_nets.sim import (  # noqa: E402
    Lighting,
    ModelOptions,
    Rover,
    build_model,
    generate_world,
    load_robot_config,
    load_world_config,
    simulate_recording,
)
from trav_nets.sim.drivers import driver_defaults  # noqa: E402
from trav_nets.sim.sensors import Sensors  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BOREALTC = ROOT.parent / "shared" / "data" / "borealtc"

# (name, robot overrides, physics overrides), each applied to the configured robot and
# physics: one change at a time, so a row that repeats the configured value repeats its figures
VARIANTS: list[tuple[str, dict[str, Any], dict[str, Any]]] = [
    ("as configured", {}, {}),
    ("timestep 1 ms", {}, {"timestep_s": 0.001}),
    ("timestep 0.5 ms", {}, {"timestep_s": 0.0005}),
    ("noslip_iterations 0", {}, {"noslip_iterations": 0}),
    ("noslip_iterations 3", {}, {"noslip_iterations": 3}),
    ("cone pyramidal", {"friction_cone": "pyramidal"}, {}),
    ("cone elliptic", {"friction_cone": "elliptic"}, {}),
    ("solimp [0.9, 0.95, 0.002]", {"tyre.solimp": [0.9, 0.95, 0.002]}, {}),
    ("solimp [0.01, 0.95, 0.003]", {"tyre.solimp": [0.01, 0.95, 0.003]}, {}),
    ("solref [0.05, 1]", {"tyre.solref": [0.05, 1.0]}, {}),
    ("solref [0.02, 2]", {"tyre.solref": [0.02, 2.0]}, {}),
    ("wheel cylinder", {"wheel_shape": "cylinder"}, {}),
    ("torsional friction 0.1", {"tyre.friction_torsional": 0.1}, {}),
    ("wheel torque 10 N m", {"max_wheel_torque_nm": 10.0}, {}),
    ("impratio 0.1", {"impratio": 0.1}, {}),
    ("impratio 0.05", {"impratio": 0.05}, {}),
]


def apply_overrides(robot: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``robot`` with dotted keys (``tyre.solref``) set; unknown parents are errors."""
    out = copy.deepcopy(dict(robot))
    for key, value in overrides.items():
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            if not isinstance(node.get(p), dict):
                raise KeyError(f"--set {key}: robot config has no mapping '{p}'")
            node = node[p]
        node[leaf] = value
    return out


def flat_world():
    """flat_test at 20 x 6 m: road x in [-10, -5], grass [-5, 0], concrete [0, 5], gravel [5, 10]."""
    cfg = load_world_config("flat_test")
    cfg["size_m"] = [20.0, 6.0]
    return generate_world(cfg, seed=3)


def window_std(x: np.ndarray, n: int) -> np.ndarray:
    """(len(x) // n,) standard deviation of each whole window of ``n`` samples."""
    k = len(x) // n
    return x[: k * n].reshape(k, n).std(axis=1)


def drive(
    world: Any,
    robot: Mapping[str, Any],
    physics: Mapping[str, Any],
    start: tuple[float, float, float],
    v: float,
    omega: float,
    seconds: float,
) -> dict[str, Any]:
    """Constant command from rest, measured over ``seconds`` after one second of spin-up.

    Returns:
        ``std``: (n,) std of IMU az in each 1 s window; ``wz``: mean gyro yaw rate;
        ``speed``: mean ground speed; ``lift``: share of (step, wheel) pairs without contact.
    """
    options = ModelOptions.from_config(physics)
    timestep_s = options.timestep_s
    built = build_model(world, robot, Lighting("uniform"), options)
    rover = Rover(built, world)
    rover.place(*start)
    sensors = Sensors(rover, robot["sensors"], timestep_s, np.random.default_rng(0))
    friction_stride = max(1, int(round(0.02 / timestep_s)))
    settle = int(round(0.5 / timestep_s))
    spin_up = int(round(1.0 / timestep_s))
    measured = int(round(seconds / timestep_s))
    lifted = 0
    for k in range(settle + spin_up + measured):
        if k == settle:
            rover.command(v, omega)
        if k % friction_stride == 0:
            rover.update_wheel_friction()
        rover.step()
        sensors.after_step()
        if k == settle + spin_up - 1:
            xy0, t0 = rover.pose()[0][:2].copy(), rover.t
        if k >= settle + spin_up:
            c = rover.data.contact
            touching = np.union1d(c.geom1[: rover.data.ncon], c.geom2[: rover.data.ncon])
            lifted += int(np.sum(~np.isin(built.wheel_geoms, touching)))
    t, imu = sensors.streams()["imu"]
    keep = t > t0
    rate = int(round(float(robot["sensors"]["imu"]["rate_hz"])))
    return {
        "std": window_std(imu[keep, 2], rate),
        "wz": float(imu[keep, 5].mean()),
        "speed": float(np.linalg.norm(rover.pose()[0][:2] - xy0)) / (rover.t - t0),
        "lift": lifted / (measured * len(built.wheel_geoms)),
    }


def flat_cases(
    robot: Mapping[str, Any], physics: Mapping[str, Any], seconds: float
) -> dict[str, float]:
    """The drives of the table on the flat_test strips (see the module docstring)."""
    world = flat_world()
    omega_max = float(driver_defaults("random_goals")["max_yaw_rate_rad_s"])
    wheel_speed = omega_max * float(robot["track_m"]) / 2

    def run(x0, y0, yaw, v, omega):
        return drive(world, robot, physics, (x0, y0, yaw), v, omega, seconds)

    road = run(-9.5, 0.0, 0.0, 0.4, 0.0)
    turn_l = run(-7.5, 0.0, 0.0, 0.0, 0.8)
    turn_r = run(-7.5, 0.0, 1.0, 0.0, -0.8)
    road_w = run(-9.5, 0.0, 0.0, wheel_speed, 0.0)
    turn_w = run(-7.5, 0.0, 0.0, 0.0, omega_max)
    arc = run(-7.5, -1.0, 0.0, 0.3, 0.5)
    gravel = run(5.6, 0.0, 0.0, 0.4, 0.0)
    g_turn = run(7.5, 0.0, 0.0, 0.0, 0.8)
    return {
        "road": road["std"].mean(),
        "turn": np.concatenate([turn_l["std"], turn_r["std"]]).mean(),
        "arc": arc["std"].mean(),
        "gravel": gravel["std"].mean(),
        "g.turn": g_turn["std"].mean(),
        "road_w": road_w["std"].mean(),
        "turn_w": turn_w["std"].mean(),
        "yaw": 0.5 * (turn_l["wz"] - turn_r["wz"]) / 0.8,
        "lift": 0.5 * (turn_l["lift"] + turn_r["lift"]),
    }


def sphere_slide(
    robot: Mapping[str, Any], physics: Mapping[str, Any], v: float
) -> tuple[float, float]:
    """One wheel alone: a sphere of the wheel's radius carrying a quarter of the robot's mass,
    with the robot's tyre contact and friction cone, dragged at ``v`` on a flat plane (no
    rotation: pure sliding, as a skid-steer wheel scrubs). Returns the share of steps without
    contact and the std of its vertical acceleration, m/s^2, over 5 s."""
    tyre = robot.get("tyre", {})
    solref = " ".join(str(x) for x in tyre.get("solref", [0.02, 1.0]))
    solimp = " ".join(str(x) for x in tyre.get("solimp", [0.9, 0.95, 0.002]))
    r = robot["wheel_radius_m"]
    xml = f"""<mujoco>
  <option timestep="{physics["timestep_s"]}" integrator="implicitfast"
          cone="{robot.get("friction_cone", "pyramidal")}" impratio="{robot.get("impratio", 1.0)}"
          noslip_iterations="{physics.get("noslip_iterations", 0)}"/>
  <worldbody>
    <geom type="plane" size="5 5 0.1" friction="0 0 0"/>
    <body pos="0 0 {r}">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint type="slide" axis="0 1 0"/>
      <joint type="slide" axis="0 0 1"/>
      <geom type="sphere" size="{r}" mass="{robot["mass_kg"] / 4}" priority="1"
            friction="0.9 0.01 0.001" solref="{solref}" solimp="{solimp}"/>
    </body>
  </worldbody>
  <actuator><velocity joint="x" kv="2000"/></actuator>
</mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    dt = model.opt.timestep
    for k in range(int(round(1.5 / dt))):
        data.ctrl[0] = v if k * dt >= 1.0 else 0.0
        mujoco.mj_step(model, data)
    airborne, acc = 0, []
    for _ in range(int(round(5.0 / dt))):
        mujoco.mj_step(model, data)
        airborne += data.ncon == 0
        acc.append(data.qacc[2])
    return airborne / len(acc), float(np.std(acc))


def slope_world(angle_deg: float):
    """12 m x 6 m of road rising towards +x at ``angle_deg``."""
    cfg = load_world_config("flat_test")
    cfg.update(
        size_m=[12.0, 6.0],
        relief=[{"type": "slope", "angle_deg": angle_deg, "direction_deg": 0.0}],
        regions={"background": "road", "layers": []},
    )
    return generate_world(cfg, seed=1)


def slope_cases(
    robot: Mapping[str, Any], physics: Mapping[str, Any]
) -> list[tuple[float, float, float]]:
    """(angle, creep of the parked rover in m/s, climbing speed at 0.4 m/s along the slope)."""
    rows = []
    for angle in (10.0, 20.0, 30.0):
        world = slope_world(angle)
        parked = drive(world, robot, physics, (0.0, 0.0, 0.0), 0.0, 0.0, 5.0)
        climb = drive(world, robot, physics, (-4.5, 0.0, 0.0), 0.4, 0.0, 5.0)
        rows.append((angle, parked["speed"], climb["speed"]))
    return rows


def park_windows(
    robot: Mapping[str, Any], physics: Mapping[str, Any], recordings: int, out: Path
) -> dict[str, list[tuple[float, float]]]:
    """(az std, mean |wz|) of every 1 s window of the first ``recordings`` of the default park
    data set (seed 0), by the truth class under the robot (windows with a class covering
    less than 80 % of the window's pose samples are left out)."""
    by_class: dict[str, list[tuple[float, float]]] = {}
    for index in range(recordings):
        path = simulate_recording(
            out,
            index,
            seed=0,
            world="park",
            robot=dict(robot),
            driver=driver_defaults("random_goals"),
            duration_s=40.0,
            camera=False,
            lighting="alternate",
            recordings_per_world=2,
            physics=dict(physics),
            overwrite=True,
        )
        rec = open_recording(path)
        imu, pose = rec.stream("imu"), rec.stream("pose")
        names = rec.truth.classes
        classes = rec.truth.class_at(pose["x"], pose["y"])
        for t0 in np.arange(imu.t[0], imu.t[-1] - 1.0, 1.0):
            sel = (imu.t >= t0) & (imu.t < t0 + 1.0)
            psel = (pose.t >= t0) & (pose.t < t0 + 1.0)
            ids, counts = np.unique(classes[psel], return_counts=True)
            if not len(ids) or counts.max() < 0.8 * psel.sum():
                continue
            name = names.get(int(ids[counts.argmax()]), str(ids[counts.argmax()]))
            by_class.setdefault(name, []).append(
                (float(imu["az"][sel].std()), float(np.abs(imu["wz"][sel]).mean()))
            )
    return by_class


def borealtc_windows(root: Path) -> dict[str, dict[str, list[float]]]:
    """BorealTC: az std of 1 s windows (100 Hz) by class, straight (|wz| < 0.1) and turning (> 0.3)."""
    out: dict[str, dict[str, list[float]]] = {}
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        for csv in sorted(folder.glob("imu_*.csv")):
            data = np.genfromtxt(csv, delimiter=",", names=True)
            az, wz = data["az"], data["wz"]
            for s in range(0, len(az) - 100, 100):
                w = np.abs(wz[s : s + 100]).mean()
                kind = "straight" if w < 0.1 else "turning" if w > 0.3 else None
                if kind:
                    out.setdefault(folder.name, {"straight": [], "turning": []})[kind].append(
                        float(az[s : s + 100].std())
                    )
    return out


def print_flat(
    robot: Mapping[str, Any], physics: Mapping[str, Any], variants, seconds: float
) -> None:
    omega_max = float(driver_defaults("random_goals")["max_yaw_rate_rad_s"])
    print(
        f"  road, gravel: straight 0.4 m/s; turn, g.turn: in place 0.8 rad/s; arc: 0.3 m/s 0.5 rad/s;"
        f" turn_w / road_w: in place at {omega_max:g} rad/s / straight at the same wheel speed;"
        f" yaw: in-place yaw rate / command; lift: wheels without contact in place, %"
    )
    print(
        f"{'variant':28s} {'road':>5s} {'turn':>5s} {'arc':>5s} {'gravel':>6s} {'g.turn':>6s} "
        f"{'turn/road':>9s} {'turn_w/road_w':>13s} {'grav/road':>9s} {'yaw':>5s} {'lift':>5s} {'s':>4s}"
    )
    for name, change, physics_change in variants:
        t0 = time.perf_counter()
        r = flat_cases(apply_overrides(robot, change), {**physics, **physics_change}, seconds)
        print(
            f"{name:28s} {r['road']:5.2f} {r['turn']:5.2f} {r['arc']:5.2f} {r['gravel']:6.2f} "
            f"{r['g.turn']:6.2f} {r['turn'] / r['road']:9.1f} "
            f"{r['turn_w']:4.2f}/{r['road_w']:4.2f}={r['turn_w'] / r['road_w']:3.1f} "
            f"{r['gravel'] / r['road']:9.1f} {r['yaw']:5.2f} {100 * r['lift']:5.1f} "
            f"{time.perf_counter() - t0:4.0f}",
            flush=True,
        )
    print(
        "\non road slopes: creep of the parked rover (zero command, wheels held by their servos) "
        "and its horizontal speed climbing at 0.4 m/s"
    )
    for angle, creep, climb in slope_cases(robot, physics):
        print(f"{angle:4.0f} deg  creep {creep * 1e3:5.1f} mm/s  climbing {climb:5.3f} m/s")


def print_sphere(robot: Mapping[str, Any], physics: Mapping[str, Any]) -> None:
    print(
        f"\none wheel alone (sphere r {robot['wheel_radius_m']} m, {robot['mass_kg'] / 4:g} kg) "
        "sliding on a plane: share of steps airborne, std of vertical acceleration (m/s^2)"
    )
    for label, solimp in (
        ("former tyre", [0.9, 0.95, 0.002]),
        ("as configured", robot["tyre"]["solimp"]),
    ):
        tyre = {**robot["tyre"], "solimp": solimp}
        cells = []
        for v in (0.1, 0.3, 0.6, 1.0):
            air, std = sphere_slide({**robot, "tyre": tyre}, physics, v)
            cells.append(f"{v:3.1f} m/s {100 * air:3.0f} % {std:5.2f}")
        print(f"{label:13s} solimp {str(solimp):18s} " + "  ".join(cells))


def print_park(robot: Mapping[str, Any], physics: Mapping[str, Any], recordings: int) -> None:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        by_class = park_windows(robot, physics, recordings, Path(tmp))
    wall = time.perf_counter() - t0
    print(
        f"\npark, recordings 0..{recordings - 1} of seed 0 (40 s, random_goals, "
        f"camera off: {wall / recordings:.1f} s each), 1 s windows by truth class"
    )
    print(f"{'class':10s} {'windows':>7s} {'az std':>7s} {'turning':>7s} {'az std':>7s}")
    means = {}
    for name, rows in sorted(by_class.items()):
        a = np.array(rows)
        turning = a[a[:, 1] > 0.3, 0]
        means[name] = a[:, 0].mean()
        print(
            f"{name:10s} {len(a):7d} {means[name]:7.2f} {len(turning):7d} "
            f"{turning.mean() if len(turning) else float('nan'):7.2f}"
        )
    if "gravel" in means and "road" in means:
        print(f"gravel / road over all windows: {means['gravel'] / means['road']:.1f}")
    else:
        print("no road or no gravel windows: increase --park-recordings")


def print_borealtc(root: Path) -> None:
    print(
        "\nBorealTC (Husky A200, 100 Hz), az std in 1 s windows: straight |wz| < 0.1, "
        "turning |wz| > 0.3 rad/s"
    )
    for name, kinds in borealtc_windows(root).items():
        s, tr = np.array(kinds["straight"]), np.array(kinds["turning"])
        print(
            f"{name:12s} straight {s.mean() if len(s) else float('nan'):5.2f} ({len(s):4d})  "
            f"turning {tr.mean() if len(tr) else float('nan'):5.2f} ({len(tr):4d})"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", default="pioneer3at")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="robot config override, dotted key, YAML value (repeatable)",
    )
    parser.add_argument(
        "--physics",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="physics option override (conf/simulate.yaml physics:), YAML value (repeatable)",
    )
    parser.add_argument("--seconds", type=float, default=8.0, help="measured seconds per drive")
    parser.add_argument("--variants", action="store_true", help="also the one-change variants")
    parser.add_argument("--park-recordings", type=int, default=8)
    parser.add_argument("--skip-park", action="store_true")
    parser.add_argument("--skip-borealtc", action="store_true")
    args = parser.parse_args()

    def key_values(items: list[str], flag: str) -> dict[str, Any]:
        out = {}
        for item in items:
            key, sep, value = item.partition("=")
            if not sep:
                parser.error(f"{flag} {item!r}: expected KEY=VALUE")
            out[key] = yaml.safe_load(value)
        return out

    overrides = key_values(args.set, "--set")
    robot = apply_overrides(load_robot_config(args.robot), overrides)
    sim_cfg = yaml.safe_load((ROOT / "conf" / "simulate.yaml").read_text())
    physics = {**sim_cfg["physics"], **key_values(args.physics, "--physics")}
    print(
        f"robot {args.robot} {overrides or ''}, physics {physics}, "
        f"{args.seconds:g} s per drive; std of IMU az in 1 s windows, m/s^2"
    )
    print_flat(robot, physics, VARIANTS if args.variants else VARIANTS[:1], args.seconds)
    print_sphere(robot, physics)
    if not args.skip_park:
        print_park(robot, physics, args.park_recordings)
    if not args.skip_borealtc and BOREALTC.is_dir():
        print_borealtc(BOREALTC)


if __name__ == "__main__":
    main()
