"""Procrustes alignment and the shape model (§3.4.3, B.3)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.spatial
from hypothesis import given, settings
from hypothesis import strategies as st

from fingernail.aam.shape import (align_to, apply_similarity, centre_scale, compose, fit_shape_model,
                                  generalised_procrustes, invert, rotation_onto, similarity_fit)


def base_shape(n=20, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1.0 + 0.3 * np.cos(2 * t) + 0.05 * rng.normal(size=n)
    return np.column_stack([r * np.cos(t) * 50, r * np.sin(t) * 30])


def similarity(x, ang, s, t):
    c, sn = np.cos(ang), np.sin(ang)
    return s * x @ np.array([[c, sn], [-sn, c]]) + t


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10_000), ang=st.floats(-3.1, 3.1), s=st.floats(0.2, 5.0),
       noise=st.floats(0.0, 3.0))
def test_alignment_equals_scipy(seed, ang, s, noise):
    # align_to (centre, unit norm, best rotation) leaves the Procrustes disparity scipy computes
    rng = np.random.default_rng(seed)
    a = base_shape(seed=seed)
    b = similarity(a, ang, s, rng.normal(0, 50, 2)) + rng.normal(0, noise, a.shape)
    _, _, d_scipy = scipy.spatial.procrustes(a, b)
    _, a1, _ = centre_scale(a)
    b1 = align_to(b, a1)
    assert np.linalg.norm(b1) == pytest.approx(1.0) and np.allclose(b1.mean(axis=0), 0.0)
    assert 1.0 - np.sum(b1 * a1) ** 2 == pytest.approx(d_scipy, abs=1e-9)


def test_generalised_procrustes_aligns_similar_copies_exactly():
    rng = np.random.default_rng(1)
    x = base_shape()
    shapes = np.stack([similarity(x, rng.uniform(-1, 1), rng.uniform(0.5, 2), rng.normal(0, 9, 2))
                       for _ in range(6)])
    aligned, mean, it = generalised_procrustes(shapes)
    assert np.allclose(aligned, aligned[0], atol=1e-10)
    assert np.sqrt((mean ** 2).sum()) == pytest.approx(1.0)
    assert np.allclose(mean.mean(axis=0), 0, atol=1e-12)
    assert it <= 5


def test_generalised_procrustes_converges_on_noisy_shapes():
    rng = np.random.default_rng(2)
    x = base_shape()
    shapes = np.stack([similarity(x + rng.normal(0, 2, x.shape), rng.uniform(-1, 1),
                                  rng.uniform(0.5, 2), rng.normal(0, 9, 2)) for _ in range(10)])
    aligned, mean, it = generalised_procrustes(shapes, tol=1e-4)
    assert it < 100
    # each aligned shape is the unit-scale shape at its best rotation onto the mean
    for a in aligned:
        assert np.sqrt((a ** 2).sum()) == pytest.approx(1.0)
        assert np.allclose(rotation_onto(a, mean), np.eye(2), atol=1e-3)


def test_shape_pca_keeps_99_percent_and_reconstructs():
    rng = np.random.default_rng(3)
    x = base_shape()
    modes = rng.normal(size=(2,) + x.shape)
    shapes = np.stack([
        similarity(x + 4 * rng.normal() * modes[0] + 2 * rng.normal() * modes[1]
                   + rng.normal(0, 0.01, x.shape), rng.uniform(-0.5, 0.5), rng.uniform(0.8, 1.2),
                   rng.normal(0, 5, 2)) for _ in range(12)])
    pca, b_s, size = fit_shape_model(shapes)
    assert pca.explained_fraction >= 0.99
    aligned, _, _ = generalised_procrustes(shapes)
    flat = aligned.reshape(len(shapes), -1)
    rec = pca.reconstruct(b_s)
    resid = ((flat - rec) ** 2).sum()
    total = ((flat - flat.mean(0)) ** 2).sum()
    assert resid <= 0.01 * total + 1e-12
    assert size == pytest.approx(np.mean([np.sqrt(((s - s.mean(0)) ** 2).sum()) for s in shapes]))


def test_similarity_helpers_round_trip():
    rng = np.random.default_rng(4)
    x = base_shape()
    q = np.array([1.1 * np.cos(0.3), 1.1 * np.sin(0.3), 5.0, -7.0])
    y = apply_similarity(q, x)
    assert np.allclose(similarity_fit(x, y), q)
    assert np.allclose(apply_similarity(compose(invert(q), q), x), x)
    q2 = np.array([0.9, -0.2, 1.0, 2.0])
    assert np.allclose(apply_similarity(compose(q, q2), x), apply_similarity(q, apply_similarity(q2, x)))
    _ = rng
