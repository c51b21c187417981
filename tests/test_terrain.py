"""World generator: determinism, geometry of each generator, classes, stones, obstacles, texture."""

from __future__ import annotations

import numpy as np
import pytest

from trav_nets.sim.terrain import (
    World,
    generate_world,
    load_world_config,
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
