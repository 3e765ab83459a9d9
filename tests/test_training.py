"""Training image selection by force-space groups (§3.4.1, appendix C.1)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from fingernail.registration.training import group_images, pick_representatives, select_training
from fingernail.vocab import region_of


def _at(shear, angle_deg, fz=-2.0):
    a = np.deg2rad(angle_deg)
    return [shear * np.cos(a), shear * np.sin(a), fz]


def test_regions_match_appendix_c1():
    f = np.array([
        _at(0.0, 0), _at(0.5, 90),  # core, boundary |Fs| = 0.5 is inside
        _at(1.0, -157.5), _at(1.0, -135), _at(1.0, -112.6),  # region 2
        _at(1.0, -112.5),  # region 3 starts
        _at(1.0, 0.0), _at(1.0, 157.4), _at(1.0, 157.5), _at(1.0, 180), _at(1.0, -170),
    ])
    assert region_of(f).tolist() == [1, 1, 2, 2, 2, 3, 5, 8, 9, 9, 9]


def test_select_training_one_per_group_and_reproducible():
    rng = np.random.default_rng(3)
    f = np.column_stack([rng.uniform(-4, 4, 600), rng.uniform(-4, 4, 600), rng.uniform(-6, 0, 600)])
    t1 = select_training(f, np.random.default_rng(7))
    t2 = select_training(f, np.random.default_rng(7))
    assert t1.equals(t2)
    chosen = t1[t1.chosen]
    assert sorted(chosen.group) == list(range(1, 10))
    assert len(chosen) == 9
    assert (t1.group.to_numpy() == region_of(f)).all()
    t3 = select_training(f, np.random.default_rng(8))
    assert not t3.chosen.equals(t1.chosen)  # another seed, another choice


def test_core_normal_split_gives_tenth_group():
    rng = np.random.default_rng(0)
    f = np.column_stack([rng.uniform(-4, 4, 800), rng.uniform(-4, 4, 800), rng.uniform(-6, 0, 800)])
    t = select_training(f, rng, core_normal_edges_N=[-3.0])
    assert t.chosen.sum() == 10
    core = t[(np.hypot(f[:, 0], f[:, 1]) <= 0.5)]
    assert set(core.group) == {1, 10}
    assert (core.group[f[core.image_index, 2] >= -3.0] == 10).all()


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 60), st.just(3)),
              elements=st.floats(-6, 6, allow_nan=False)), st.integers(0, 2**32 - 1))
def test_one_representative_per_nonempty_group(f, seed):
    t = select_training(f, np.random.default_rng(seed))
    groups = set(t.group)
    chosen = t[t.chosen]
    assert sorted(chosen.group) == sorted(groups)
    assert chosen.group.is_unique
    assert set(t.group) <= set(range(1, 10))


def test_group_images_runs_and_all():
    f = np.zeros((20, 3))
    idx = [2, 3, 4, 9, 10, 15]
    assert group_images(f, idx, method="runs").tolist() == [1, 1, 1, 2, 2, 3]
    assert group_images(f, [10, 2, 3], method="runs").tolist() == [2, 1, 1]
    assert group_images(f, idx, method="runs", max_gap=5).tolist() == [1] * 6
    assert group_images(f, idx, method="all").tolist() == [1] * 6
    # force grouping of a subset equals the grouping of all images restricted to it
    rng = np.random.default_rng(1)
    g = rng.uniform(-3, 3, (50, 3))
    assert (group_images(g, idx, method="force") == group_images(g)[idx]).all()


def test_pick_representatives_uniform():
    groups = np.array([5, 5, 5, 5, 2])
    rng = np.random.default_rng(0)
    counts = np.zeros(4)
    for _ in range(2000):
        p = pick_representatives(groups, rng)
        assert groups[p].tolist() == [2, 5]
        counts[p[1]] += 1
    assert np.all(np.abs(counts / 2000 - 0.25) < 0.05)


def test_errors():
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        select_training(np.zeros((5, 2)), np.random.default_rng(0))
    with pytest.raises(ValueError, match="non-finite.*\\[1\\]"):
        select_training(np.array([[0, 0, 0], [np.nan, 0, 0]]), np.random.default_rng(0))
    with pytest.raises(ValueError, match="empty"):
        select_training(np.zeros((0, 3)), np.random.default_rng(0))
    with pytest.raises(ValueError, match="method"):
        group_images(np.zeros((3, 3)), method="bogus")
    with pytest.raises(ValueError, match="indices"):
        group_images(np.zeros((3, 3)), [5])



def test_a_training_image_out_of_view_is_swapped_for_its_nearest_group_mate():
    from pathlib import Path

    import pandas as pd

    from fingernail.io import DataError
    from fingernail.registration.training import in_view_member

    training = pd.DataFrame({"image": [1, 2, 3, 4, 5, 6], "group": [1, 1, 1, 2, 2, 2],
                             "chosen": [False, True, False, False, False, True]})
    in_view = lambda k: k not in (2, 4, 5, 6)  # noqa: E731
    path = lambda k: Path(f"data/raw/S01/index_white/images/{k:06d}.png")  # noqa: E731
    assert in_view_member(training, 2, in_view, path) == 1   # nearest in capture order, earlier first
    assert in_view_member(training, 3, in_view, path) == 3
    with pytest.raises(DataError, match=r"000006\.png: the finger is partly outside the frame in this and every "
                                        r"other image of its training group \(2\)"):
        in_view_member(training, 6, in_view, path)
