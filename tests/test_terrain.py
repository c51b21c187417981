"""World generator: determinism, geometry of each generator, classes, stones, obstacles, texture."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from trav_nets.sim.terrain import (
    World,
    WorldConfigError,
    bumps,
    generate_world,
    holes,
    load_world_config,
    rails,
    slope,
    smooth_noise,
    steps,
)

RES = 0.04


def small(**over) -> dict:
    """A small flat world config (10 m x 8 m at 4 cm) with ``over`` on top."""
    cfg = {
        "name": "small",
        "size_m": [10.0, 8.0],
        "resolution_m": RES,
        "texture_resolution_m": 0.04,
        "relief": [],
        "regions": {"background": "grass", "layers": []},
    }
    cfg.update(over)
    return cfg


@pytest.fixture(scope="module")
def park() -> World:
    return generate_world(load_world_config("park"), 3)


@pytest.fixture(scope="module")
def flat() -> World:
    return generate_world(load_world_config("flat_test"), 0)


# ----------------------------------------------------------------------------- determinism


def test_same_seed_gives_bitwise_identical_world(park):
    again = generate_world(load_world_config("park"), 3)
    for key, arr in park.truth_arrays().items():
        assert np.array_equal(arr, again.truth_arrays()[key]), key
    assert np.array_equal(park.texture, again.texture)
    assert park.obstacles == again.obstacles


def test_different_seed_gives_different_world(park):
    other = generate_world(load_world_config("park"), 4)
    assert not np.array_equal(park.heights, other.heights)
    assert not np.array_equal(park.class_map, other.class_map)
    assert park.obstacles != other.obstacles


def test_obstacle_config_does_not_change_relief_or_classes(park):
    cfg = load_world_config("park")
    cfg["obstacles"] = cfg["obstacles"][:1]
    other = generate_world(cfg, 3)
    assert np.array_equal(park.heights, other.heights)
    assert np.array_equal(park.class_map, other.class_map)
    assert len(other.obstacles) < len(park.obstacles)


# ----------------------------------------------------------------------------- layout


def test_array_conventions(park):
    h, w = park.heights.shape
    assert (h, w) == (750, 750)
    assert park.heights.dtype == np.float32 and park.heights_macro.dtype == np.float32
    assert park.class_map.dtype == np.uint8 and park.obstacle_map.dtype == np.uint8
    assert park.size_m == pytest.approx((30.0, 30.0))
    np.testing.assert_allclose(park.origin_xy, [-15.0 + RES / 2, -15.0 + RES / 2])
    # cell [i, j] at x = origin_x + j * res, y = origin_y + i * res
    i, j = 123, 456
    x = park.origin_xy[0] + j * RES
    y = park.origin_xy[1] + i * RES
    assert park.height_at(x, y) == pytest.approx(park.heights[i, j], abs=1e-6)
    assert park.class_at(x, y) == park.class_map[i, j]
    # bilinear between two cells, vectorised
    xs = np.array([x + RES / 2, x])
    ys = np.array([y, y + RES / 4])
    got = park.height_at(xs, ys)
    want0 = 0.5 * (park.heights[i, j] + park.heights[i, j + 1])
    want1 = 0.75 * park.heights[i, j] + 0.25 * park.heights[i + 1, j]
    np.testing.assert_allclose(got, [want0, want1], atol=1e-6)
    assert abs(float(park.heights_macro.mean())) < 1e-3


def test_flat_test_strips_in_configured_order(flat):
    names = flat.class_names()
    h, w = flat.class_map.shape
    assert (h, w) == (400, 1000)
    order = [names[int(flat.class_at(x, 0.0))] for x in (-15.0, -5.0, 5.0, 15.0)]
    assert order == ["road", "grass", "concrete", "gravel"]
    counts = np.bincount(flat.class_map.ravel(), minlength=4)
    np.testing.assert_array_equal(counts[:4], [h * w // 4] * 4)
    assert flat.obstacles == [] and len(flat.stones) == 0
    np.testing.assert_array_equal(flat.heights_macro, 0.0)

    cfg = load_world_config("flat_test")
    cfg["regions"]["layers"][0]["classes"] = ["gravel", "road", "grass", "concrete"]
    other = generate_world(cfg, 0)
    names = other.class_names()
    assert names[int(other.class_at(-15.0, 0.0))] == "gravel"


def test_park_contains_all_four_classes_and_features(park):
    names = park.class_names()
    frac = {
        names[k]: v / park.class_map.size for k, v in enumerate(np.bincount(park.class_map.ravel()))
    }
    for name in ("road", "grass", "concrete", "gravel"):
        assert frac.get(name, 0.0) > 0.02, name
    labels = {o.label for o in park.obstacles}
    assert {"rock", "trunk", "wall", "grass_tuft", "sapling"} <= labels
    assert len(park.obstacles) <= 400
    assert len(park.stones) > 50 and len(park.root_segments) > 0


# ----------------------------------------------------------------------------- roughness


def test_roughness_per_class_ordered_and_as_configured(flat):
    rough = (flat.heights - flat.heights_macro).astype(np.float64)
    cfg = flat.config["classes"]
    stds = {}
    for c in flat.classes[:4]:
        cols = np.flatnonzero(np.any(flat.class_map == c.id, axis=0))
        inner = rough[:, cols[0] + 10 : cols[-1] - 10]  # away from the blended borders
        stds[c.name] = inner.std()
        assert stds[c.name] == pytest.approx(cfg[c.name]["roughness_amplitude_m"], rel=0.15)
    assert stds["gravel"] > stds["grass"] > max(stds["road"], stds["concrete"])
    assert stds["gravel"] > 3 * stds["road"]


# ----------------------------------------------------------------------------- generators


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_smooth_noise_std_and_gaussian_correlation():
    amp, scale = 0.2, 0.4
    z = smooth_noise((400, 400), RES, rng(), amplitude_m=amp, scale_m=scale)
    assert z.dtype == np.float32 and z.shape == (400, 400)
    assert z.std() == pytest.approx(amp, rel=1e-4)
    # white noise blurred by a Gaussian of sigma s has autocorrelation exp(-d^2 / (4 s^2))
    zz = z.astype(np.float64)
    for lag_m in (0.4, 0.8):
        k = int(round(lag_m / RES))
        rho = np.mean(zz[:, :-k] * zz[:, k:]) / zz.var()
        assert rho == pytest.approx(math.exp(-(lag_m**2) / (4 * scale**2)), abs=0.06)


def test_step_has_the_configured_jump():
    z = steps((100, 120), RES, rng(), count=1, height_m=0.23, direction_deg=0.0)
    jumps = np.diff(z.astype(np.float64), axis=1)
    # one jump of 0.23 m per row, rising towards +x, at the same column in every row
    np.testing.assert_allclose(jumps.max(axis=1), 0.23, atol=1e-6)
    assert np.all(np.sum(np.abs(jumps) > 1e-6, axis=1) == 1)
    assert np.unique(np.argmax(jumps, axis=1)).size == 1
    np.testing.assert_allclose(np.unique(z), [0.0, 0.23], atol=1e-6)


def test_rail_has_the_configured_height_and_width():
    z = rails(
        (200, 200),
        RES,
        rng(),
        count=1,
        height_m=0.15,
        width_m=0.2,
        length_m=None,
        direction_deg=0.0,
    )
    assert float(z.max()) == pytest.approx(0.15)
    raised = z > 0.075
    # along x it crosses the whole map; across it is width / res cells wide in every column
    assert np.all(raised.any(axis=0))
    np.testing.assert_array_equal(raised.sum(axis=0), round(0.2 / RES))
    short = rails(
        (200, 200),
        RES,
        rng(1),
        count=1,
        height_m=0.1,
        width_m=0.12,
        length_m=3.0,
        direction_deg=90.0,
    )
    cols = np.flatnonzero(short.any(axis=0))
    rows = np.flatnonzero(short.any(axis=1))
    assert cols.size == 3  # 0.12 m at 4 cm
    assert rows.size * RES == pytest.approx(3.0, abs=2 * RES)


def test_hole_depth_and_area():
    z = holes((200, 200), RES, rng(), count=1, depth_m=0.3, radius_m=0.5)
    assert float(z.min()) == pytest.approx(-0.3)
    assert np.count_nonzero(z < 0) * RES**2 == pytest.approx(math.pi * 0.5**2, rel=0.05)
    np.testing.assert_allclose(np.unique(z), [-0.3, 0.0], atol=1e-6)


@pytest.mark.parametrize("angle_deg, direction_deg", [(20.0, 30.0), (35.0, 200.0)])
def test_slope_angle_and_direction_from_gradient(angle_deg, direction_deg):
    z = slope((150, 150), RES, rng(), angle_deg=angle_deg, direction_deg=direction_deg)
    gy, gx = np.gradient(z.astype(np.float64), RES)
    measured = math.degrees(math.atan(np.median(np.hypot(gx, gy))))
    assert measured == pytest.approx(angle_deg, abs=0.05)
    heading = math.degrees(math.atan2(np.median(gy), np.median(gx))) % 360
    assert heading == pytest.approx(direction_deg, abs=0.1)


def test_ramp_is_flat_beyond_its_length():
    z = slope((100, 300), RES, rng(), angle_deg=30.0, direction_deg=0.0, length_m=4.0)
    profile = z[50].astype(np.float64)
    assert np.ptp(profile) == pytest.approx(math.tan(math.radians(30.0)) * 4.0, abs=0.03)
    slopes = np.abs(np.diff(profile)) / RES
    assert np.sum(slopes > 0.5) * RES == pytest.approx(4.0, abs=2 * RES)


@pytest.mark.parametrize("profile", ["gaussian", "dome", "cone"])
def test_single_bump_has_the_configured_height(profile):
    z = bumps((100, 100), RES, rng(), count=1, height_m=0.25, radius_m=0.4, shape_profile=profile)
    assert float(z.max()) == pytest.approx(0.25, abs=1e-6)
    if profile != "gaussian":
        assert np.count_nonzero(z > 0) * RES**2 < math.pi * 0.4**2 * 1.05


def test_mix_picks_a_different_generator_set_per_seed():
    cfg = load_world_config("heightmap_mix")
    cfg["regions"] = {"background": "grass", "layers": []}
    cfg["texture_resolution_m"] = 0.2
    reliefs = [generate_world(cfg, s).heights_macro for s in range(3)]
    assert not np.array_equal(reliefs[0], reliefs[1])
    again = generate_world(cfg, 1).heights_macro
    assert np.array_equal(reliefs[1], again)


# ----------------------------------------------------------------------------- classes, stones


def test_patches_cover_the_configured_fraction():
    layers = [{"type": "patches", "class": "gravel", "fraction": 0.3, "scale_m": 0.8}]
    w = generate_world(small(regions={"background": "grass", "layers": layers}), 0)
    gravel = w.class_by_name("gravel").id
    assert np.mean(w.class_map == gravel) == pytest.approx(0.3, abs=0.002)
    # irregular, natural borders: several patches, not one disc
    n_patches = ndimage.label(w.class_map == gravel)[1]
    assert n_patches >= 3


def test_strip_and_rect_have_the_configured_size():
    layers = [
        {"type": "rect", "class": "concrete", "center_m": [2.0, 1.0], "size_m": [3.0, 2.0]},
        {"type": "strip", "class": "road", "points_m": [[-5.0, -2.0], [5.0, -2.0]], "width_m": 1.6},
    ]
    w = generate_world(small(regions={"background": "grass", "layers": layers}), 0)
    road = w.class_map == w.class_by_name("road").id
    np.testing.assert_array_equal(road.sum(axis=0), round(1.6 / RES))
    concrete = w.class_map == w.class_by_name("concrete").id
    assert concrete.sum() * RES**2 == pytest.approx(6.0, rel=0.03)
    assert w.class_at(2.0, 1.0) == w.class_by_name("concrete").id
    assert w.class_at(2.0, -2.0) == w.class_by_name("road").id


def test_stones_have_configured_heights_and_density():
    classes = {"grass": {"stone_density_per_m2": 2.0}, "gravel": {"stone_density_per_m2": 0.0}}
    regions = {
        "background": "grass",
        "layers": [{"type": "strips_x", "classes": ["grass", "gravel"]}],
    }
    with_stones = generate_world(small(classes=classes, regions=regions), 5)
    no_stones = generate_world(small(classes={"grass": {}, "gravel": {}}, regions=regions), 5)
    s = with_stones.stones
    area = 0.5 * 10.0 * 8.0
    assert len(s) == pytest.approx(2.0 * area, abs=4 * math.sqrt(2.0 * area))
    assert np.all((s[:, 2] >= 0.04) & (s[:, 2] <= 0.08))
    assert np.all(with_stones.class_at(s[:, 0], s[:, 1]) == with_stones.class_by_name("grass").id)
    # the stones are in the geometry: same roughness, raised by each stone's height at its centre
    bump = (with_stones.heights - no_stones.heights).astype(np.float64)
    assert bump.min() > -1e-6 and 0.04 <= bump.max() <= 0.08 + 1e-6
    i = np.rint((s[:, 1] - with_stones.origin_xy[1]) / RES).astype(int)
    j = np.rint((s[:, 0] - with_stones.origin_xy[0]) / RES).astype(int)
    np.testing.assert_array_less(s[:, 2] - 1e-5, bump[i, j] + 1e-9)
    np.testing.assert_array_equal(with_stones.heights_macro, no_stones.heights_macro)
    # ... and in the texture
    diff = np.abs(with_stones.texture.astype(int) - no_stones.texture.astype(int)).sum(axis=2)
    assert np.mean(diff[i, j] > 30) > 0.9


def test_roots_are_ridges_of_the_configured_height():
    classes = {"grass": {"root_density_per_m2": 0.2}}
    w = generate_world(small(classes=classes), 2)
    ref = generate_world(small(classes={"grass": {}}), 2)
    seg = w.root_segments
    assert len(seg) > 0
    assert np.all((seg[:, 4] >= 0.04) & (seg[:, 4] <= 0.08))
    bump = (w.heights - ref.heights).astype(np.float64)
    assert 0.04 <= bump.max() <= 0.08 + 1e-6


# ----------------------------------------------------------------------------- obstacles


def test_obstacles_inside_map_grounded_and_typed(park):
    half_x, half_y = (s / 2 for s in park.size_m)
    for ob in park.obstacles:
        x, y, z = ob.pos
        assert abs(x) < half_x and abs(y) < half_y, ob
        assert ob.kind in {"box", "cylinder", "capsule", "ellipsoid", "sphere"}
        assert len(ob.size) == 3 and len(ob.rgba) == 4
        assert np.linalg.norm(ob.quat) == pytest.approx(1.0)
        if ob.label in ("grass_tuft", "sapling"):
            assert not ob.rigid
        else:
            assert ob.rigid
    rigid = [o for o in park.obstacles if o.rigid]
    veg = [o for o in park.obstacles if not o.rigid]
    assert len(rigid) >= 5 and len(veg) >= 50
    at = {
        id(ob): park.obstacle_map[
            int(round((ob.pos[1] - park.origin_xy[1]) / RES)),
            int(round((ob.pos[0] - park.origin_xy[0]) / RES)),
        ]
        for ob in park.obstacles
    }
    assert all(at[id(ob)] == 1 for ob in rigid)
    # vegetation marks its cells 2, unless a rigid geom stands there
    assert all(at[id(ob)] in (1, 2) for ob in veg)
    # footprints stay inside the map: no footprint cell on the map border
    om = park.obstacle_map
    assert not (om[0].any() or om[-1].any() or om[:, 0].any() or om[:, -1].any())
    assert np.any(om == 2)


def test_rocks_rest_on_the_ground(park):
    for ob in park.obstacles:
        if ob.label != "rock":
            continue
        bottom = ob.pos[2] - ob.size[2]
        ground = park.height_at(ob.pos[0], ob.pos[1])
        # sunk by at most the configured sink plus the relief under its footprint
        assert -0.3 < bottom - ground < 0.01


def test_sample_free_pose_is_clear_of_rigid_obstacles_and_edges(park):
    r = np.random.default_rng(0)
    clearance = 0.6
    ii, jj = np.nonzero(park.obstacle_map == 1)
    rigid_xy = np.stack([park.origin_xy[0] + jj * RES, park.origin_xy[1] + ii * RES], axis=1)
    half = np.array(park.size_m) / 2
    for _ in range(100):
        x, y, yaw = park.sample_free_pose(r, clearance_m=clearance, max_slope_deg=12.0)
        assert -math.pi <= yaw <= math.pi
        assert np.all(np.abs([x, y]) < half - clearance + RES)
        assert np.min(np.hypot(rigid_xy[:, 0] - x, rigid_xy[:, 1] - y)) > clearance
    r1, r2 = np.random.default_rng(7), np.random.default_rng(7)
    assert park.sample_free_pose(r1) == park.sample_free_pose(r2)


def test_sample_free_pose_avoids_steep_ground():
    cfg = small(relief=[{"type": "steps", "count": 1, "height_m": 0.3, "direction_deg": 0.0}])
    w = generate_world(cfg, 0)
    jump_col = int(np.argmax(np.abs(np.diff(w.heights_macro[10]))))
    x_step = w.origin_xy[0] + (jump_col + 0.5) * RES
    r = np.random.default_rng(1)
    xs = [w.sample_free_pose(r, clearance_m=0.4)[0] for _ in range(200)]
    assert np.min(np.abs(np.array(xs) - x_step)) > 0.4


# ----------------------------------------------------------------------------- texture


def test_texture_shape_orientation_and_class_colours(flat):
    tex = flat.texture
    assert tex.dtype == np.uint8 and tex.shape == (800, 2000, 3)
    means = {}
    for k, name in enumerate(["road", "grass", "concrete", "gravel"]):
        strip = tex[:, k * 500 + 50 : (k + 1) * 500 - 50].reshape(-1, 3).astype(np.float64)
        means[name] = strip.mean(axis=0)
        # the photograph-based texture varies, it is not a flat colour
        assert strip.std(axis=0).mean() > 5, name
        want = 255 * np.asarray(flat.config["classes"][name]["color"])
        assert np.abs(means[name] - want).max() < 40, name
    names = list(means)
    for a in range(4):
        for b in range(a + 1, 4):
            assert np.linalg.norm(means[names[a]] - means[names[b]]) > 30, (names[a], names[b])


def test_texture_rows_start_at_the_south_edge():
    layers = [{"type": "rect", "class": "concrete", "center_m": [0.0, -3.0], "size_m": [10.0, 2.0]}]
    w = generate_world(small(regions={"background": "grass", "layers": layers}), 0)
    south, north = w.texture[:20].mean(), w.texture[-20:].mean()
    assert south > north + 40  # concrete (light) at the south, grass (dark green) at the north


# ----------------------------------------------------------------------------- all configs, errors


def test_every_world_config_generates():
    conf = Path(__file__).resolve().parents[1] / "conf" / "world"
    names = sorted(p.stem for p in conf.glob("*.yaml"))
    assert {"park", "flat_test", "heightmap_mix"} <= set(names)
    for name in names:
        if name in ("park", "flat_test"):
            continue  # the module fixtures build those
        cfg = load_world_config(name)
        w = generate_world(cfg, 1)
        assert w.resolution_m == cfg["resolution_m"]
        assert w.size_m == pytest.approx(tuple(cfg["size_m"]))
        assert np.isfinite(w.heights).all()
        json.dumps(w.config)


@pytest.mark.parametrize(
    "over, key",
    [
        ({"resolution_m": -0.1}, "resolution_m"),
        ({"size_m": [10.0]}, "size_m"),
        ({"sise_m": [10.0, 10.0]}, "sise_m"),
        ({"classes": {"grass": {"friction": -1.0}}}, "classes.grass.friction"),
        ({"classes": {"grass": {"colour": [1, 0, 0]}}}, "colour"),
        ({"classes": {"grass": {"texture_image": "moon"}}}, "classes.grass.texture_image"),
        ({"classes": {"lava": {"friction": 1.0}}}, "classes.lava.id"),
        ({"relief": [{"type": "volcano"}]}, "relief[0].type"),
        ({"relief": [{"type": "steps", "heigth_m": 0.1}]}, "heigth_m"),
        ({"relief": [{"type": "steps", "height_m": [0.3, 0.1]}]}, "height_m"),
        ({"relief": [{"type": "bumps", "height_m": -0.1}]}, "height_m"),
        ({"regions": {"background": "lava"}}, "regions.background"),
        (
            {"regions": {"layers": [{"type": "patches", "class": "gravel", "fraction": 1.5}]}},
            "regions.layers[0].fraction",
        ),
        ({"stones": {"height_m": [0.08, 0.04]}}, "stones.height_m"),
        ({"obstacles": [{"kind": "cone", "size_m": [1, 1]}]}, "obstacles[0].kind"),
        ({"obstacles": [{"kind": "box", "size_m": [1, 1]}]}, "obstacles[0].size_m"),
        (
            {"obstacles": [{"kind": "box", "size_m": [1, 1, 1], "tilt_deg": 10}]},
            "obstacles[0].tilt_deg",
        ),
        (
            {"obstacles": [{"kind": "sphere", "size_m": [0.2], "classes": ["lava"]}]},
            "obstacles[0].classes[0]",
        ),
    ],
)
def test_bad_config_values_name_the_key(over, key):
    with pytest.raises(WorldConfigError, match=re.escape(key)):
        generate_world(small(**over), 0)


def test_bad_seed_and_missing_config():
    with pytest.raises(WorldConfigError, match="seed"):
        generate_world(small(), -1)
    with pytest.raises(FileNotFoundError, match="no_such_world"):
        load_world_config("no_such_world")


def test_builtin_classes_always_present_and_new_class_added():
    from trav_nets.sim.terrain import DEFAULT_CLASSES

    mud = {**DEFAULT_CLASSES["sand"], "id": 9, "friction": 0.3, "color": [0.3, 0.25, 0.2]}
    layers = [{"type": "strips_y", "classes": ["grass", "mud"]}]
    w = generate_world(
        small(classes={"mud": mud}, regions={"background": "grass", "layers": layers}), 0
    )
    names = w.class_names()
    assert names[9] == "mud" and names[0] == "road" and names[5] == "woodchip"
    assert w.class_by_name("mud").friction == 0.3
    assert names[int(w.class_at(0.0, 3.0))] == "mud"  # strips_y: second strip is the northern one


def test_hydra_composes_the_world_group_with_overrides():
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    conf = Path(__file__).resolve().parents[1] / "conf"
    overrides = [
        "+world=flat_test",
        "world.regions.layers=[{type:strips_x,classes:[gravel,road,grass,concrete]}]",
        "world.size_m=[8.0,4.0]",
    ]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(conf), version_base=None):
            cfg = compose(overrides=overrides)
    finally:
        GlobalHydra.instance().clear()
    w = generate_world(cfg.world, 0)
    names = w.class_names()
    assert [names[int(w.class_at(x, 0.0))] for x in (-3.0, -1.0, 1.0, 3.0)] == [
        "gravel",
        "road",
        "grass",
        "concrete",
    ]
