"""Blanching from contact mechanics (fingernail.acquisition.sim.mechanics): the Hertz contact's
closed form and its published size, the shear shift, the blanching and pooling laws against a
reference written from the module's equations, the field's bounds and monotony, its
principal-component basis, and the rendered pattern."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from fingernail.acquisition.sim import CameraParams, Perfusion, FingerPose, SubjectParams, make_subject, render
from fingernail.acquisition.sim.mechanics import (ContactParams, ContactSpread, blood_change, contact_basis,
                                                  contact_pressure_kPa)

P = ContactParams()
STEP = 0.1
YS, XS = np.mgrid[-14:14:STEP, -14:14:STEP]
CENTRE = np.array([0.0, 0.0])


def hertz(fn_N: float, radius_mm: float, modulus_kPa: float) -> tuple[float, float]:
    """Hertz's sphere on a flat plate, in SI units and written out here.

    Parameters
    ----------
    fn_N
        Normal force (N).
    radius_mm
        Radius of curvature of the sphere (mm).
    modulus_kPa
        Effective (contact) modulus E* (kPa).

    Returns
    -------
    tuple of float
        The contact radius ``a = (3 F R / 4 E*)^(1/3)`` (mm) and the peak pressure
        ``p0 = 3 F / (2 π a²)`` (kPa).
    """
    a_m = (3.0 * fn_N * radius_mm * 1e-3 / (4.0 * modulus_kPa * 1e3)) ** (1.0 / 3.0)
    return a_m * 1e3, 3.0 * fn_N / (2.0 * np.pi * a_m ** 2) * 1e-3


# the nominal pad and two others: a module that ignored the pad's curvature or stiffness, or
# used the wrong power of either, would match the closed form on one pad at most
PADS = [P, replace(P, pad_radius_mm=20.0), replace(P, pad_modulus_kPa=40.0)]


@pytest.mark.parametrize("pad", PADS, ids=["nominal", "R20mm", "E40kPa"])
@pytest.mark.parametrize("fn", [0.5, 2.0, 6.0])
def test_the_pressure_is_hertz_closed_form_and_carries_the_normal_force(fn, pad):
    p = contact_pressure_kPa(XS, YS, np.array([0.0, 0.0, -fn]), CENTRE, pad)
    a, p0 = hertz(fn, pad.pad_radius_mm, pad.pad_modulus_kPa)
    # p(r) = p0 sqrt(1 − r²/a²) at every point of the plane (zero outside the contact)
    r2 = (XS ** 2 + YS ** 2) / a ** 2
    np.testing.assert_allclose(p, p0 * np.sqrt(np.clip(1.0 - r2, 0.0, None)), rtol=0, atol=1e-9 * p0)
    assert (p.sum() * (STEP * 1e-3) ** 2) * 1e3 == pytest.approx(fn, rel=0.01)        # ∫ p dA = Fn
    radius = np.sqrt((p > 0).sum() * STEP ** 2 / np.pi)
    assert radius == pytest.approx(a, abs=2 * STEP)


def test_the_contact_grows_as_the_cube_root_of_force_and_is_the_published_size_at_6_newtons():
    """The module docstring's numbers: a 15-mm contact at 6 N, ≈ 1.5–2 cm² (fingertip contact
    areas measured at a few newtons); and Hertz's a ∝ Fn^(1/3), p0 ∝ Fn^(1/3)."""
    forces = np.array([0.5, 1.0, 2.0, 4.0, 6.0, 10.0])
    maps = [contact_pressure_kPa(XS, YS, np.array([0.0, 0.0, -fn]), CENTRE, P) for fn in forces]
    area_mm2 = np.array([(m > 0).sum() * STEP ** 2 for m in maps])
    peak = np.array([m.max() for m in maps])
    assert np.all(np.diff(area_mm2) > 0) and np.all(np.diff(peak) > 0)
    # area ∝ Fn^(2/3): the log-log slope of the measured areas
    assert np.polyfit(np.log(forces), np.log(area_mm2), 1)[0] == pytest.approx(2 / 3, abs=0.01)
    assert np.polyfit(np.log(forces), np.log(peak), 1)[0] == pytest.approx(1 / 3, abs=0.01)
    at6 = area_mm2[forces == 6.0][0]
    assert 150 <= at6 <= 200                                             # 1.5–2 cm²
    assert 2 * np.sqrt(at6 / np.pi) == pytest.approx(15.3, abs=0.3)      # "a 15-mm contact at 6 N"
    # no normal force, no contact, whatever the shear; a pulling (+Fz) plate does not press either
    for f in ([1.0, 1.0, 0.0], [0.0, 0.0, 2.0], [-2.0, 3.0, 0.5]):
        assert np.all(contact_pressure_kPa(XS, YS, np.array(f), CENTRE, P) == 0)


def _pressure_centre(f, p=P):
    """Pressure-weighted centre (mm) of the module's contact under the force ``f``."""
    m = contact_pressure_kPa(XS, YS, np.asarray(f, float), CENTRE, p)
    return np.array([(m * XS).sum(), (m * YS).sum()]) / m.sum()


def test_shear_moves_the_pressure_centre_by_force_over_tangential_stiffness():
    # 3 N over k_t = 1.5 N/mm: 2 mm; +Fx towards +x, +Fy distally (−y), the study's convention
    assert _pressure_centre([3.0, 0.0, -4.0]) == pytest.approx([2.0, 0.0], abs=0.02)
    assert _pressure_centre([0.0, 3.0, -4.0]) == pytest.approx([0.0, -2.0], abs=0.02)
    # odd in the shear, linear in it, independent of the normal force, inverse in the stiffness
    assert _pressure_centre([-3.0, 0.0, -4.0]) == pytest.approx([-2.0, 0.0], abs=0.02)
    assert _pressure_centre([1.5, -1.5, -4.0]) == pytest.approx([1.0, 1.0], abs=0.02)
    assert _pressure_centre([3.0, 0.0, -1.0]) == pytest.approx([2.0, 0.0], abs=0.02)
    stiff = replace(P, tangential_stiffness_N_per_mm=3.0)
    assert _pressure_centre([3.0, 0.0, -4.0], stiff) == pytest.approx([1.0, 0.0], abs=0.02)
    # shear moves the contact without changing it: the sheared map is the unsheared one moved
    # by 20 grid steps (2 mm)
    still = contact_pressure_kPa(XS, YS, np.array([0.0, 0.0, -4.0]), CENTRE, P)
    moved = contact_pressure_kPa(XS, YS, np.array([3.0, 0.0, -4.0]), CENTRE, P)
    np.testing.assert_allclose(moved[:, 20:], still[:, :-20], atol=1e-6 * still.max())


def reference_field(xs, ys, step, force, centre, blood, p, tip_y):
    """The blood moved by a force, written out from the module docstring's steps 1–5.

    Independent of the module's code: the Hertz pressure of :func:`hertz`, the pulp's spread
    by ``scipy.ndimage.gaussian_filter`` (the module uses OpenCV), and the proximal drainage as
    an explicit row-by-row recursion (the module uses ``scipy.signal.lfilter``).

    Parameters
    ----------
    xs, ys
        Plan-view grid (mm; +y proximal), 2-D, of spacing ``step`` (mm).
    step
        Grid spacing (mm).
    force
        Force on the pad (N), ``[Fx, Fy, Fz]`` with ``Fz < 0`` pressing.
    centre
        Contact centre without shear (mm).
    blood
        Resting perfused fraction at each grid point.
    p
        The contact constants.
    tip_y
        The fingertip's y (mm).

    Returns
    -------
    numpy.ndarray
        Fraction of the resting blood removed (> 0) or pooled in (< 0), in [−1, 1].
    """
    fn = max(-force[2], 0.0)
    a, p0 = hertz(fn, p.pad_radius_mm, p.pad_modulus_kPa)
    dx = xs - centre[0] - force[0] / p.tangential_stiffness_N_per_mm
    dy = ys - centre[1] + force[1] / p.tangential_stiffness_N_per_mm
    pressure = p0 * np.sqrt(np.clip(1.0 - (dx ** 2 + dy ** 2) / a ** 2, 0.0, None))
    # 2: the Boussinesq spread; 3: the bone's shield proximal of its tip
    spread = gaussian_filter(pressure, p.depth_mm / step, mode="constant")
    shield = np.exp(-np.maximum(ys - (tip_y + p.bone_tip_from_tip_mm), 0.0) / p.shield_mm)
    felt = p.transmission * spread * shield
    # 4: capillaries close against p_c
    perfused = blood > 1e-3
    removed = (1.0 - np.exp(-felt / p.capillary_closing_kPa)) * perfused
    # 5: each row receives the blood pressed out at and distal of it, settled over pool_length_mm
    keep = np.exp(-step / p.pool_length_mm)
    moved = np.zeros_like(removed)
    carried = np.zeros(removed.shape[1])
    for row in range(removed.shape[0]):
        carried = keep * carried + (1.0 - keep) * removed[row] * blood[row]
        moved[row] = carried
    pooled = p.pooling_share * moved * (1.0 - removed) / np.maximum(blood, 0.2)
    return np.clip(np.where(perfused, removed - pooled, 0.0), -1.0, 1.0)


# another person's constants, every one off its nominal value: the module must use each
OTHER = replace(P, pad_radius_mm=8.0, pad_modulus_kPa=140.0, tangential_stiffness_N_per_mm=1.1, transmission=0.45,
                depth_mm=2.2, bone_tip_from_tip_mm=5.0, shield_mm=2.0, capillary_closing_kPa=5.5,
                pooling_share=0.3, pool_length_mm=6.0)


@pytest.mark.parametrize("p", [P, OTHER], ids=["nominal", "other"])
@pytest.mark.parametrize("force", [[0.0, 0.0, -6.0], [2.0, -1.0, -3.0], [-3.0, 2.5, -1.0]])
def test_the_blood_moved_follows_the_documented_laws(force, p):
    """Blanching ``1 − exp(−p_t / p_c)`` of the transmitted, spread and shielded pressure, and
    pooling of the pressed-out blood proximally, on an unevenly perfused finger (no blood at
    its edges, thin near them): the module's field is the reference's everywhere."""
    step = 0.25
    ys, xs = np.mgrid[-14:8:step, -10:10:step]
    blood = np.clip(1.2 - np.abs(xs) / 7.0, 0.0, 1.0).astype(np.float32)
    blood[np.abs(xs) > 8.0] = 0.0
    tip, centre = -12.0, np.array([0.0, -6.0])
    got = blood_change(xs, ys, 1 / step, np.array(force), centre, blood, p, tip)
    ref = reference_field(xs, ys, step, np.array(force), centre, blood.astype(np.float64), p, tip)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-4)
    assert got.max() > 0.3 and got.min() < -0.01           # the comparison is not of two blank maps


def test_the_limits_of_the_blanching_law():
    """Far stiffer capillaries (p_c → ∞) blanch nothing; far weaker ones (p_c → 0) empty every
    perfused point the pressure reaches; no transmitted share, no change."""
    step = 0.25
    ys, xs = np.mgrid[-14:8:step, -10:10:step]
    blood = np.ones_like(xs, dtype=np.float32)
    f, tip, centre = np.array([0.0, 0.0, -6.0]), -12.0, np.array([0.0, -6.0])
    dry = replace(P, pooling_share=0.0)
    stiff = blood_change(xs, ys, 1 / step, f, centre, blood, replace(dry, capillary_closing_kPa=1e9), tip)
    assert np.abs(stiff).max() < 1e-6
    weak = blood_change(xs, ys, 1 / step, f, centre, blood, replace(dry, capillary_closing_kPa=1e-6), tip)
    contact = contact_pressure_kPa(xs, ys, f, centre, P) > 0
    assert weak[contact].min() > 0.999
    none = blood_change(xs, ys, 1 / step, f, centre, blood, replace(P, transmission=0.0), tip)
    assert np.all(none == 0)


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
        img, t = render(subj, np.zeros(3), Perfusion.settled(subj, f), FingerPose(), "white", np.random.default_rng(0), CAM)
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
