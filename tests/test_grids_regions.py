"""Calibration grids, friction cone, regions and region orders (§4.3.2, §4.3.3, C.1)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fingernail.acquisition.grids import (GridSpec, grid_summary, in_friction_cone, make_grid, normal_levels,
                                          random_region_order, region_points)
from fingernail.seeds import derive_rng
from fingernail.io import validate_region_order
from fingernail.vocab import region_of


def test_normal_levels_follow_the_rule():
    assert normal_levels().tolist() == [0, .25, .5, .75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0]


def test_grid_counts():
    assert len(make_grid("cartesian")) == 269
    assert len(make_grid("cylindrical")) == 325
    assert len(make_grid(GridSpec("cartesian", coarsen=2))) == 35
    assert len(make_grid(GridSpec("cylindrical", coarsen=2))) == 67


@pytest.mark.parametrize("kind", ["cartesian", "cylindrical"])
def test_grid_points_inside_cone_and_span(kind):
    g = make_grid(kind)
    assert in_friction_cone(g).all()
    assert g[:, 2].min() == -6.0 and g[:, 2].max() == 0.0
    assert np.abs(g[:, :2]).max() == pytest.approx(4.0)          # ±4 N shear at 6 N (§2.5.2)
    assert len(np.unique(np.round(g, 9), axis=0)) == len(g)
    # shear magnitudes on a level are multiples of that level's ΔF
    lvl = g[np.isclose(g[:, 2], -2.0)]
    assert np.allclose(np.mod(np.round(np.abs(lvl[:, :2]) / 0.5, 9), 1), 0) if kind == "cartesian" else \
        np.allclose(np.mod(np.round(np.hypot(lvl[:, 0], lvl[:, 1]) / 0.5, 9), 1), 0)


def test_cylindrical_angles_30_degrees():
    g = make_grid("cylindrical")
    sh = g[np.hypot(g[:, 0], g[:, 1]) > 0]
    ang = np.degrees(np.arctan2(sh[:, 1], sh[:, 0])) % 360
    assert np.allclose(np.mod(np.round(ang, 6), 30), 0) | np.allclose(np.mod(np.round(ang, 6), 30), 30)


def test_friction_cone():
    f = np.array([[2.0, 0.0, -3.0], [2.01, 0.0, -3.0], [0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [1.2, 1.6, -3.0]])
    assert in_friction_cone(f).tolist() == [True, False, True, False, True]


@pytest.mark.parametrize("theta,region", [(-157.5, 2), (-112.5001, 2), (-112.5, 3), (-67.5, 4), (-22.5, 5),
                                          (0.0, 5), (22.5, 6), (67.5, 7), (112.5, 8), (157.4999, 8),
                                          (157.5, 9), (180.0, 9), (-157.5001, 9)])
def test_region_boundaries(theta, region):
    r = np.deg2rad(theta)
    assert region_of(np.array([2 * np.cos(r), 2 * np.sin(r), -4.0]))[0] == region


def test_core_region():
    assert region_of(np.array([[0.5, 0.0, -1.0], [0.3, 0.4, -1.0], [0.0, 0.0, 0.0]])).tolist() == [1, 1, 1]
    assert region_of(np.array([0.51, 0.0, -1.0]))[0] == 5


@pytest.mark.parametrize("kind", ["cartesian", "cylindrical"])
def test_regions_partition_the_grid_and_order_is_fixed_and_local(kind):
    g = make_grid(kind)
    assert sum(grid_summary(g).values()) == len(g)
    for r in range(1, 10):
        a, b = region_points(g, r), region_points(g, r)
        assert np.array_equal(a, b) and len(a) > 0
        assert np.all(np.diff(-a[:, 2]) >= 0)                           # normal force never decreases
        steps = np.linalg.norm(np.diff(a, axis=0), axis=1)
        assert steps.max() <= 3.0                                       # no jump across the workspace


def test_region_orders_random_across_sessions_and_reproducible():
    orders = [random_region_order(derive_rng(7, f"S0{i}/index_white", "region_order")) for i in range(1, 7)]
    for o in orders:
        validate_region_order(o)
    assert len(set(orders)) == len(orders)
    again = random_region_order(derive_rng(7, "S01/index_white", "region_order"))
    assert again == orders[0]
    assert random_region_order(derive_rng(8, "S01/index_white", "region_order")) != orders[0]


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31))
def test_region_order_has_each_region_three_times(seed):
    validate_region_order(random_region_order(np.random.default_rng(seed)))
