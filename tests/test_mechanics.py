"""Blanching from contact mechanics (fingernail.acquisition.sim.mechanics): the Hertz contact's
known values, the field's bounds and monotony, its principal-component basis, and the rendered
pattern."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fingernail.acquisition.sim import CameraParams, Perfusion, Pose, SubjectParams, make_subject, render
from fingernail.acquisition.sim.mechanics import (ContactParams, ContactSpread, blood_change, contact_basis,
                                                  contact_pressure_kPa)

P = ContactParams()
STEP = 0.1
YS, XS = np.mgrid[-14:14:STEP, -14:14:STEP]
CENTRE = np.array([0.0, 0.0])


@pytest.mark.parametrize("fn", [0.5, 2.0, 6.0])
def test_the_hertz_pressure_carries_the_normal_force_over_its_contact_radius(fn):
    p = contact_pressure_kPa(XS, YS, np.array([0.0, 0.0, -fn]), CENTRE, P)
    assert (p.sum() * (STEP * 1e-3) ** 2) * 1e3 == pytest.approx(fn, rel=0.01)        # ∫ p dA = Fn
    a = (3 * fn * 0.010 / (4 * 100e3)) ** (1 / 3) * 1e3
    radius = np.sqrt((p > 0).sum() * STEP ** 2 / np.pi)
    assert radius == pytest.approx(a, abs=2 * STEP)
    assert np.isclose(2 * a, 15.4, atol=0.2) if fn == 6.0 else True     # 15 mm across at 6 N


def test_shear_moves_the_pressure_centre_by_force_over_tangential_stiffness():
    def centre(f):
        p = contact_pressure_kPa(XS, YS, np.array(f), CENTRE, P)
        return np.array([(p * XS).sum(), (p * YS).sum()]) / p.sum()
    assert centre([3.0, 0.0, -4.0]) == pytest.approx([2.0, 0.0], abs=0.02)       # +Fx: towards +x
    assert centre([0.0, 3.0, -4.0]) == pytest.approx([0.0, -2.0], abs=0.02)      # +Fy: distal (−y)
    assert np.all(contact_pressure_kPa(XS, YS, np.array([1.0, 1.0, 0.0]), CENTRE, P) == 0)   # no touch, no load


def test_the_field_is_bounded_grows_with_force_and_pools_round_the_blanched_zone():
    blood = np.ones_like(XS, dtype=np.float32)
    tip = -12.0
    fields = [blood_change(XS, YS, 1 / STEP, np.array([0.0, 0.0, -fn]), np.array([0.0, tip + 6.0]), blood, P, tip)
              for fn in (0.0, 1.0, 3.0, 6.0, 10.0)]
    assert np.all(fields[0] == 0)
    for f in fields:
        assert f.min() >= -1 and f.max() <= 1
    distal = (np.abs(XS) < 2) & (np.abs(YS - (tip + 4)) < 1)
    means = [f[distal].mean() for f in fields]
    assert np.all(np.diff(means) > 0) and means[-1] > 0.5
    # the bone shields the proximal dorsum: blood pools there instead (the proximal nail reddens)
    proximal = (np.abs(XS) < 2) & (np.abs(YS - (tip + 13)) < 1)
    assert fields[3][proximal].mean() < 0
    # pooled blood is at most the pooling share of the blood pressed out
    f = fields[3]
    assert -f[f < 0].sum() <= P.pooling_share * f[f > 0].sum() + 1e-6


def test_the_basis_reproduces_the_field_on_and_between_grid_forces():
    step = 0.25
    ys, xs = np.mgrid[-14:8:step, -10:10:step]
    blood = np.ones_like(xs, dtype=np.float32)
    tip, centre = -12.0, np.array([0.0, -6.0])
    basis = contact_basis(xs, ys, 1 / step, centre, blood, P, tip)
    assert basis.explained > 0.999 and basis.maps.shape == (P.components, *xs.shape)
    for f in ([0.0, 0.0, -6.0], [2.5, -1.2, -3.0], [0.6, 1.9, -5.2], [-3.3, 0.4, -1.5]):
        direct = blood_change(xs, ys, 1 / step, np.array(f), centre, blood, P, tip)
        approx = np.tensordot(basis.weights(np.array(f)), basis.maps, axes=1)
        assert np.abs(approx - direct).max() < 0.06, f
        assert np.abs(approx - direct).mean() < 0.01, f
    assert np.allclose(basis.weights(np.zeros(3)), 0.0)


CAM = CameraParams(frame_width=512, frame_height=384, finger_scale=0.5, read_noise_dn=0.0, shot_dn_per_e=0.0,
                   drift_amplitude=(0.0, 0.0))


def test_pressing_whitens_the_distal_nail_and_shear_the_side_it_pushes():
    subj = make_subject(5, "index", SubjectParams(blanching="contact", cardiac_pulse=False, vasomotion=False,
                                                  slow_pooling=False), camera=CAM)
    assert all(cm.basis is not None for cm in subj.colour_maps) and len(subj.colour_maps) >= 12

    def green(f):
        f = np.asarray(f, float)
        # the colour of the settled force without its deformation: the blanching alone
        img, t = render(subj, np.zeros(3), Perfusion.settled(subj, f), Pose(), "white", np.random.default_rng(0), CAM)
        return img[..., 1].astype(float), t

    rest, t = green([0, 0, 0])
    lo, hi = t.nail.min(axis=0), t.nail.max(axis=0)
    ys, xs = np.indices(rest.shape)
    inside = (xs > lo[0] + 3) & (xs < hi[0] - 3)
    distal = inside & (ys > lo[1] + 3) & (ys < lo[1] + 0.3 * (hi[1] - lo[1]))       # index up: distal is −y
    proximal = inside & (ys > lo[1] + 0.75 * (hi[1] - lo[1])) & (ys < hi[1] - 3)
    d = {fn: green([0, 0, -fn])[0] - rest for fn in (1.0, 3.0, 6.0)}
    assert 0 < d[1.0][distal].mean() < d[3.0][distal].mean() < d[6.0][distal].mean()
    assert d[6.0][proximal].mean() < d[6.0][distal].mean() / 3
    right, left = inside & (xs > 0.5 * (lo[0] + hi[0])), inside & (xs < 0.5 * (lo[0] + hi[0]))
    plus = green([3.0, 0.0, -4.0])[0] - rest
    assert plus[right & distal].mean() > plus[left & distal].mean()            # +Fx whitens the +x half


def test_people_differ_in_their_pads_and_a_person_keeps_one_pad_on_both_fingers():
    """Each person's contact constants are drawn (ContactSpread): they differ between people,
    the thumb's pad is the index's scaled by the wider finger, and the draws leave the rest of
    the subject (anatomy, rest colour) as it is."""
    cam = CameraParams(frame_width=256, frame_height=192, finger_scale=0.3)
    P = SubjectParams(cardiac_pulse=False, vasomotion=False)
    people = [make_subject(s, "index", P, camera=cam).info["contact"] for s in range(6)]
    moduli = [c["pad_modulus_kPa"] for c in people]
    assert len(set(np.round(moduli, 6))) == 6 and max(moduli) / min(moduli) > 1.3
    index, thumb = (make_subject(3, f, P, camera=cam) for f in ("index", "thumb"))
    ci, ct = index.info["contact"], thumb.info["contact"]
    assert ci["pad_modulus_kPa"] == ct["pad_modulus_kPa"] and ci["capillary_closing_kPa"] == ct["capillary_closing_kPa"]
    widths = thumb.info["finger_width_mm"] / index.info["finger_width_mm"]
    assert ct["pad_radius_mm"] / ci["pad_radius_mm"] == pytest.approx(widths)
    nominal = make_subject(3, "index", replace(P, contact_spread=ContactSpread(scale=0.0)), camera=cam)
    assert nominal.info["contact"]["pad_modulus_kPa"] == ContactParams().pad_modulus_kPa
    np.testing.assert_array_equal(nominal.base, index.base)
    np.testing.assert_array_equal(nominal.finger_contour, index.finger_contour)
