"""The LSM's compiled per-pixel passes and its blocked held-out product equal their NumPy forms."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.models.lsm import SINGULAR_RCOND, LinearizedSigmoid, local_design
from fingernail.models.lsm_kernels import gradient_norms_from_sums, response_range_sums, solve_hyperplanes
from fingernail.models.neighbour_blocks import BlockedRows, force_groups, group_slices


def test_gradient_norms_from_sums_is_the_norm_of_the_shifted_sums_minus_the_correction():
    rng = np.random.default_rng(0)
    m, n, c = 7, 11, 13
    dmat = rng.normal(size=(m, 3, 4)).astype(np.float32)
    sums = rng.normal(size=(n, 4, c)).astype(np.float32)
    train = rng.choice(n, m, replace=False)
    corr = rng.normal(size=(3 * m, c)).astype(np.float32)
    g = np.matmul(dmat, sums[train]) - corr.reshape(m, 3, c)
    np.testing.assert_allclose(gradient_norms_from_sums(dmat, sums, train, corr),
                               np.sqrt((g ** 2).sum(axis=1)), rtol=1e-5, atol=1e-5)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), fraction=st.sampled_from([0.0, 0.2, 0.5, 0.9]))
def test_response_range_sums_match_the_masked_numpy_sums(seed, fraction):
    rng = np.random.default_rng(seed)
    m, c = 40, 17
    pc = rng.normal(0, 10, (m, c)).astype(np.float32)
    gnorm = np.abs(rng.normal(size=(m, c))).astype(np.float32)
    gnorm[:, 0] = 0.0                                              # a flat pixel: empty range
    gmax, rm, pm, top, bottom, cnt, s1, s2, t1, t2 = response_range_sums(pc, gnorm, np.float32(fraction))
    resp = gnorm > np.float32(fraction) * gnorm.max(axis=0)
    np.testing.assert_array_equal(gmax, gnorm.max(axis=0))
    np.testing.assert_array_equal(rm, resp.astype(np.float32))
    np.testing.assert_array_equal(pm, np.where(resp, pc, 0))
    np.testing.assert_array_equal(top, np.where(resp, pc, -np.inf).max(axis=0))
    np.testing.assert_array_equal(bottom, np.where(resp, pc, np.inf).min(axis=0))
    np.testing.assert_array_equal(cnt, resp.sum(axis=0))
    p64 = np.where(resp, pc, 0).astype(np.float64)
    np.testing.assert_allclose(s1, p64.sum(axis=0), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(s2, (p64 ** 2).sum(axis=0), rtol=1e-12)
    np.testing.assert_allclose(t1, pc.astype(np.float64).sum(axis=0), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(t2, (pc.astype(np.float64) ** 2).sum(axis=0), rtol=1e-12)
    assert top[0] == -np.inf and bottom[0] == np.inf and cnt[0] == 0


def test_solve_hyperplanes_leaves_every_near_singular_system_to_the_eigenvalue_test():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(300, 20, 4))
    a[:100, :, 3] = a[:100, :, 0] + a[:100, :, 1]                  # on a plane: exactly singular
    off_plane = rng.normal(size=(300, 20))
    a[100:150, :, 3] = a[100:150, :, 0] + 1e-6 * off_plane[100:150]  # λ_min/λ_max ≈ 1e-13: singular
    a[150:200, :, 3] = a[150:200, :, 0] + 3e-4 * off_plane[150:200]  # ≈ 1e-8: well posed, barely
    normal = np.einsum("pki,pkj->pij", a, a)
    rhs = rng.normal(size=(300, 4))
    skip = np.zeros(300, bool)
    skip[250:] = True
    beta, unsure = solve_hyperplanes(normal, rhs, skip, SINGULAR_RCOND)
    ev = np.linalg.eigvalsh(normal)
    singular = ev[:, 0] <= SINGULAR_RCOND * ev[:, -1]
    assert singular[:150].all() and not singular[150:].any()
    # every system the kernel solves is well posed, and solved as np.linalg.solve does (to the
    # rounding a condition number of up to 1e8 allows)
    solved = ~unsure & ~skip
    assert not (solved & singular).any() and solved[150:250].all()
    np.testing.assert_allclose(beta[solved], np.linalg.solve(normal[solved], rhs[solved][..., None])[..., 0],
                               rtol=1e-6)
    assert not unsure[skip].any() and (beta[skip] == 0).all()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n_groups=st.integers(1, 9), width=st.sampled_from([1, 3]))
def test_a_blocked_product_equals_the_dense_one(seed, n_groups, width):
    rng = np.random.default_rng(seed)
    n_rows, n_cols, k = 30, 25, 6
    f = rng.uniform(-4, 4, (n_rows, 3))
    labels = np.sort(force_groups(f, n_groups))
    m = rng.normal(size=(width * n_rows, n_cols)).astype(np.float32)
    m[rng.random(m.shape) < 0.6] = 0.0
    q = rng.normal(size=(n_cols, k)).astype(np.float32)
    blocked = BlockedRows.build(m, group_slices(labels, width=width))
    np.testing.assert_allclose(blocked.matmul(q), m @ q, rtol=1e-5, atol=1e-5)
    assert blocked.density <= 1.0
    by_index = BlockedRows.build(m, [np.flatnonzero(np.repeat(labels, width) == g) for g in np.unique(labels)])
    np.testing.assert_allclose(by_index.matmul(q), m @ q, rtol=1e-5, atol=1e-5)
    out = np.full((width * n_rows, k + 3), np.nan, np.float32)     # into a view, as the LSM does
    blocked.matmul(q, out=out[:, :k])
    np.testing.assert_allclose(out[:, :k], m @ q, rtol=1e-5, atol=1e-5)


def test_force_groups_are_reproducible_and_the_kernel_blocks_skip_its_zeros():
    rng = np.random.default_rng(5)
    f = np.column_stack([rng.uniform(-4, 4, 400), rng.uniform(-4, 4, 400), rng.uniform(-6, 0, 400)])
    a, b = force_groups(f), force_groups(f)
    np.testing.assert_array_equal(a, b)
    order = np.argsort(a, kind="stable")
    w = local_design(f[order], f[order], 1.0, 3.0)[0]
    blocked = BlockedRows.build(w, group_slices(a[order]))
    # a truncated kernel over a default-sized force space is about half zeros; by groups of
    # neighbours most of those are skipped
    assert blocked.density < 0.8 * 1.0 and blocked.density >= (w != 0).mean()
    assert group_slices(np.array([0, 0, 2, 2, 2, 5]), width=3) == [slice(0, 6), slice(6, 15), slice(15, 18)]


def test_force_groups_of_repeated_forces_are_at_most_the_distinct_forces_and_raise_no_warning():
    import warnings

    two = np.repeat(np.array([[0.0, 0.0, -1.0], [1.0, 0.0, -3.0]]), 10, axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert (force_groups(np.zeros((30, 3))) == 0).all()
        labels = force_groups(two)
        assert force_groups(np.zeros((0, 3))).size == 0
    assert np.unique(labels).size == 2 and (labels[:10] == labels[0]).all() and (labels[10:] == labels[10]).all()


@pytest.mark.parametrize("weights", ["intensity", "residual"])
def test_the_validation_shortcut_still_equals_plain_fits_over_several_force_groups(weights):
    rng = np.random.default_rng(8)
    n = 240
    f = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), rng.uniform(-6, 0, n)])
    u = rng.normal(size=(1300, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    x = (100 + 60 / (1 + np.exp(-((f - [0, 0, -3]) @ u.T) / 1.5)) + rng.normal(0, 1, (n, 1300))).astype(np.float32)
    model = LinearizedSigmoid(weights=weights)
    state = model.prepare(x, f)
    assert np.unique(state["groups"]).size > 4
    test = np.flatnonzero(rng.random(n) < 0.25)
    train = np.setdiff1d(np.arange(n), test)
    fast = model.fit_predict(state, train, test, f[train])
    plain = model.fit(x[train], f[train]).predict(x[test])
    np.testing.assert_allclose(fast, plain, atol=1e-4)
