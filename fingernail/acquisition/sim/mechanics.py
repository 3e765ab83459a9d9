"""Blanching from contact mechanics (the default, ``simulation.blanching: contact``).

Instead of drawn maps, the blood the force moves follows from the pad's contact with the plate:

1. **Contact.** The fingertip pad is an elastic sphere on a flat plate (Hertz): under the
   normal force ``Fn`` the contact radius is ``a = (3 Fn R / 4E*)^(1/3)`` and the pressure
   ``p(r) = p0 sqrt(1 − r²/a²)``, ``p0 = 3 Fn / (2π a²)``. ``R`` = 10 mm (the pad's curvature)
   and ``E*`` = 0.1 MPa (the pulp's effective modulus) give a 15-mm contact at 6 N, the size
   of fingertip contact areas measured at a few newtons (≈ 1.5–2 cm²).
2. **Where.** Seen from above (the camera), the contact lies under the distal nail:
   its centre ``contact_from_tip_mm`` (6 mm) proximal of the fingertip. Shear moves the pressure
   centre relative to the bone by ``F_t / k_t`` (``k_t`` = 1.5 N/mm, the pulp's tangential
   stiffness), towards +x under +Fx and distally under +Fy, the study's sign convention
   (``subject.py``).
3. **Transmission.** The dorsal tissue (nail bed, fold and tip skin) feels a share ``τ`` (0.3,
   a choice: not measured) of the pad's pressure, spread through the pulp: a Gaussian of
   ``σ = depth`` (3 mm), the half-width of a Boussinesq load at that depth. Over the distal
   phalanx the rigid bone shields the dorsal side: proximal of the bone's tip
   (``bone_tip_from_tip_mm``, 4 mm from the fingertip) the share falls off as
   ``exp(−d / shield_mm)`` (3 mm); distal of it the pulp wraps the tip and presses the
   hyponychium and the distal nail bed up against the plate.
4. **Blanching.** Capillaries close where the external pressure exceeds their inner pressure:
   the fraction of blood removed is ``β = 1 − exp(−p_t / p_c)``, ``p_c`` = 4.3 kPa (32 mmHg,
   the capillary pressure at the arteriolar end; Landis 1930).
5. **Pooling.** The blood pressed out drains proximally, towards the hand, and a share ``κ``
   (0.5) of it stays in the uncompressed tissue it reaches: along the finger it settles with an
   exponential profile of length ``pool_length_mm`` (4 mm), so the proximal nail bed and fold
   redden while the rest leaves through the veins.

People differ (:class:`ContactSpread`, :func:`draw_contact`): each person's pad radius scales
with the finger's width, and the pulp's stiffness, where the pad meets the plate, the tangential
stiffness, the transmitted share and the capillary pressure are drawn around the nominal values
above, from a stream of the person's seed of their own (the other anatomy draws are unchanged).

The camera needs the field as a few maps times force-dependent weights: :func:`contact_basis`
evaluates it on a grid of lagged forces and keeps the principal components (the rest of the
render is unchanged: each component is a colour map whose response is interpolated in that grid).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.signal import lfilter


@dataclass(frozen=True)
class ContactParams:
    """The contact model's constants (module docstring for each and its source)."""

    pad_radius_mm: float = 10.0
    pad_modulus_kPa: float = 100.0
    contact_from_tip_mm: float = 6.0
    tangential_stiffness_N_per_mm: float = 1.5
    transmission: float = 0.3
    depth_mm: float = 3.0
    bone_tip_from_tip_mm: float = 4.0
    shield_mm: float = 3.0
    capillary_closing_kPa: float = 4.3
    pooling_share: float = 0.5
    pool_length_mm: float = 4.0
    grid_fx_N: tuple[float, ...] = (-4.0, -2.5, -1.2, 0.0, 1.2, 2.5, 4.0)
    grid_fy_N: tuple[float, ...] = (-4.0, -2.5, -1.2, 0.0, 1.2, 2.5, 4.0)
    grid_fn_N: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0, 3.0, 4.5, 6.0, 8.0, 10.0, 12.0)
    components: int = 12


@dataclass(frozen=True)
class ContactSpread:
    """Between-person spread of the contact constants: a constant ``c`` becomes
    ``c · exp(N(0, sd))`` (log-normal: each stays positive), the contact's distance from the tip
    ``+ N(0, sd_mm)``. ``scale`` multiplies every spread (0: everyone has the nominal pad).

    Sources of the spreads: fingertip pulp stiffness differs about two-fold between adults
    (Serina et al. 1997; Pawluk & Howe 1999: force–displacement curves of the pad), so the
    modulus ``sd`` is 0.3; the pad's curvature follows the finger's width (``pad_radius_mm`` is
    for a 15.5-mm index finger) with a residual 10 %; where people touch a plate with the pad
    varies by about a millimetre; the tangential stiffness of the pulp varies like its modulus
    (0.25); the transmitted share is a modelling choice (0.25, wide); capillary pressure at the
    arteriolar end varies by about 20 % between people (Landis 1930; 30–40 mmHg in later
    capillaroscopy).
    """

    scale: float = 1.0
    pad_radius_sd: float = 0.10
    pad_modulus_sd: float = 0.3
    contact_from_tip_sd_mm: float = 1.0
    tangential_stiffness_sd: float = 0.25
    transmission_sd: float = 0.25
    capillary_closing_sd: float = 0.2
    reference_width_mm: float = 15.5


def draw_contact(rng: np.random.Generator, nominal: ContactParams, spread: ContactSpread,
                 finger_width_mm: float) -> ContactParams:
    """One person's finger's contact constants: ``nominal`` scaled by the finger's width and
    drawn with ``spread`` (always six draws from ``rng``, in a fixed order, whatever the scale)."""
    z = rng.normal(0.0, 1.0, 6) * spread.scale
    transmission = nominal.transmission * np.exp(z[4] * spread.transmission_sd)
    return replace(
        nominal,
        pad_radius_mm=float(nominal.pad_radius_mm * finger_width_mm / spread.reference_width_mm
                            * np.exp(z[0] * spread.pad_radius_sd)),
        pad_modulus_kPa=float(nominal.pad_modulus_kPa * np.exp(z[1] * spread.pad_modulus_sd)),
        contact_from_tip_mm=float(max(nominal.contact_from_tip_mm + z[2] * spread.contact_from_tip_sd_mm,
                                      nominal.bone_tip_from_tip_mm)),
        tangential_stiffness_N_per_mm=float(nominal.tangential_stiffness_N_per_mm
                                            * np.exp(z[3] * spread.tangential_stiffness_sd)),
        transmission=float(min(transmission, 0.9)),
        capillary_closing_kPa=float(nominal.capillary_closing_kPa * np.exp(z[5] * spread.capillary_closing_sd)))


def contact_pressure_kPa(x_mm: np.ndarray, y_mm: np.ndarray, force_N: np.ndarray, centre_mm: np.ndarray,
                         p: ContactParams) -> np.ndarray:
    """Hertz pressure of the pad on the plate (kPa) at plan-view points, shear-shifted."""
    fn = max(-float(force_N[2]), 0.0)
    if fn == 0.0:
        return np.zeros(np.broadcast(x_mm, y_mm).shape)
    a = (3.0 * fn * p.pad_radius_mm * 1e-3 / (4.0 * p.pad_modulus_kPa * 1e3)) ** (1.0 / 3.0) * 1e3   # mm
    p0 = 3.0 * fn / (2.0 * np.pi * (a * 1e-3) ** 2) * 1e-3                                            # kPa
    shift = np.array([force_N[0], -force_N[1]]) / p.tangential_stiffness_N_per_mm    # +Fy: distal (−y)
    r2 = ((x_mm - centre_mm[0] - shift[0]) ** 2 + (y_mm - centre_mm[1] - shift[1]) ** 2) / (a * a)
    return p0 * np.sqrt(np.clip(1.0 - r2, 0.0, None))


def blood_change(x_mm: np.ndarray, y_mm: np.ndarray, px_per_mm: float, force_N: np.ndarray,
                 centre_mm: np.ndarray, blood: np.ndarray, p: ContactParams, tip_y_mm: float) -> np.ndarray:
    """Fraction of the resting blood removed (> 0) or pooled in (< 0), in [−1, 1], on a pixel
    grid (``x_mm``, ``y_mm`` 2-D, +y proximal; ``blood`` the resting perfused fraction there;
    ``tip_y_mm`` the fingertip)."""
    pressure = contact_pressure_kPa(x_mm, y_mm, force_N, centre_mm, p).astype(np.float32)
    sigma = p.depth_mm * px_per_mm
    spread = cv2.GaussianBlur(pressure, (0, 0), sigma, borderType=cv2.BORDER_CONSTANT)
    beyond_bone = np.maximum(y_mm - (tip_y_mm + p.bone_tip_from_tip_mm), 0.0)
    felt = p.transmission * spread * np.exp(-beyond_bone / p.shield_mm)
    removed = (1.0 - np.exp(-felt / p.capillary_closing_kPa)) * (blood > 1e-3)
    # the pressed-out blood carried proximally (+y, rows) and settling within pool_length_mm: a
    # one-pole filter down each column, so what a row receives is Σ_{rows above} e^(−Δy/ℓ) · share
    keep = np.exp(-1.0 / (p.pool_length_mm * px_per_mm))
    moved = lfilter([1.0 - keep], [1.0, -keep], (removed * blood).astype(np.float64), axis=0)
    # blood pooled in as a fraction of the tissue's own (thinly perfused edges are not divided by ~0)
    pooled = p.pooling_share * moved * (1.0 - removed) / np.maximum(blood, 0.2)
    return np.clip(np.where(blood > 1e-3, removed - pooled, 0.0), -1.0, 1.0).astype(np.float32)


@dataclass(frozen=True)
class ContactBasis:
    """``maps`` (k, h, w) and the weights ``coef`` (nfx, nfy, nfn, k) on the force grid
    (``axes``): ``field(F) ≈ Σ_j coef_j(F) maps_j``; ``explained`` the variance kept."""

    maps: np.ndarray
    coef: np.ndarray
    axes: tuple[np.ndarray, np.ndarray, np.ndarray]
    explained: float

    def weights(self, force_N: np.ndarray) -> np.ndarray:
        """Each component's weight at a force (trilinear in the grid, clipped to its range)."""
        f = np.array([force_N[0], force_N[1], max(-float(force_N[2]), 0.0)], float)
        idx, frac = [], []
        for axis, v in zip(self.axes, f):
            v = float(np.clip(v, axis[0], axis[-1]))
            i = int(np.clip(np.searchsorted(axis, v) - 1, 0, len(axis) - 2))
            idx.append(i)
            frac.append((v - axis[i]) / (axis[i + 1] - axis[i]))
        out = np.zeros(self.coef.shape[-1])
        for corner in range(8):
            bits = [(corner >> k) & 1 for k in range(3)]
            w = np.prod([fr if b else 1.0 - fr for fr, b in zip(frac, bits)])
            if w:
                out += w * self.coef[idx[0] + bits[0], idx[1] + bits[1], idx[2] + bits[2]]
        return out


def contact_basis(x_mm: np.ndarray, y_mm: np.ndarray, px_per_mm: float, centre_mm: np.ndarray,
                  blood: np.ndarray, p: ContactParams, tip_y_mm: float) -> ContactBasis:
    """The field of :func:`blood_change` on every force of the grid, reduced to its first
    ``p.components`` principal components (uncentred: zero force is zero field)."""
    axes = (np.asarray(p.grid_fx_N), np.asarray(p.grid_fy_N), np.asarray(p.grid_fn_N))
    forces = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    fields = np.stack([blood_change(x_mm, y_mm, px_per_mm, np.array([fx, fy, -fn]), centre_mm, blood, p,
                                    tip_y_mm).ravel()
                       for fx, fy, fn in forces])                                     # (n_forces, h·w)
    # the SVD through the (n_forces × n_forces) Gram matrix: a few hundred forces, many pixels
    f64 = fields.astype(np.float64)
    evals, evecs = np.linalg.eigh(f64 @ f64.T)
    order = np.argsort(evals)[::-1]
    s = np.sqrt(np.clip(evals[order], 0.0, None))
    u = evecs[:, order]
    k = max(1, min(p.components, int(np.sum(s > 1e-6 * s[0])) if s[0] > 0 else 1))
    explained = float(np.sum(s[:k] ** 2) / max(np.sum(s ** 2), 1e-300))
    maps = ((u[:, :k].T @ f64) / np.maximum(s[:k], 1e-300)[:, None]).reshape(k, *x_mm.shape).astype(np.float32)
    coef = (u[:, :k] * s[:k]).reshape(len(axes[0]), len(axes[1]), len(axes[2]), k)
    return ContactBasis(maps=maps, coef=coef, axes=axes, explained=explained)
