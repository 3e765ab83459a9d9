"""One subject's finger as precomputed maps, drawn from a seed.

Geometry and colour are built once per subject and finger in a *canonical patch*: the
finger points up (−y), the nail centre is the canonical origin, x is lateral (image right
for an index finger), one patch pixel is one image pixel at pose scale 1. Per render the
camera only combines these maps (:mod:`fingernail.acquisition.sim.camera`).

Sources: §1.3.2 and §2.3.1 (colour patterns from blood flow under the nail), §3.3
(1024×768 camera, finger region ≈300×300 px near the centre, index up / thumb left,
figs 3.6–3.7), §3.4 and fig 3.5 (nail outline, lunula, free margin vary between
subjects), figs 2.23–2.24 and 3.13 (where colour responds to Fx, Fy, Fz), fig 3.11 (nail
moves relative to the finger edge), figs 4.4–4.5 (saturating sigmoid response).

Colour response (fig 4.4): each region *k* has a map ``M_k`` (reflectance change per
unit response, RGB) and a response ``s_k = sigma(w_k . f + b_k) - sigma(b_k)`` of the
lagged force ``f`` of its tissue group (zero at zero force). Normal-force regions of the
nail bed saturate near 6 N (half response at ``nail_f50_N``), skin regions keep
responding towards 10 N; shear regions use the odd response ``2 sigma(w . f) - 1``. Blood
absorbs green most, so every map changes green most, red least.

Sign conventions (force frame of §1.1: x lateral, y distal, z away from the nail, so
pressing is Fz < 0; canonical patch: x = the lateral force axis, −y = distal):

- **+Fx** moves the nail towards +x relative to the finger edges (the rigid nail and bone
  follow the load while the side skin is compressed on the +x side and stretched on the
  −x side) and whitens the +x half of the nail while the −x half reddens.
- **+Fy** moves the nail distally relative to the finger edges; the distal band of the
  nail whitens and the band across the middle reddens (the opposing bands of fig 2.23b).
- **Pressing (Fz < 0)** whitens a band near the distal end of the nail and the distal
  skin, darkens the skin along the nail sides, reddens the proximal nail and skin, and
  flattens/widens the distal finger (its sides move outwards, the tip distally).

Physiological nuisance (not force): each person also gets a :class:`.perfusion.Physiology`
(heart rate with respiratory/Mayer-wave variability, PPG depth, vasomotion components) and
a slow pooling component of the force response (``slow_tau_s``, ``slow_weight``), drawn
from a separate stream of the person's seed so switching them (``SubjectParams.cardiac_pulse``,
``.vasomotion``, ``.slow_pooling``) leaves the anatomy unchanged; ``perfused`` maps where
blood is (nail bed 1, under the lunula ``lunula_perfusion_frac``, dorsal skin
``skin_perfusion_frac``, free margin 0).

In the image an index finger points up, so +Fx is image +x (right) and +Fy image −y; a
thumb points left (canonical frame rotated by −90°), so +Fx is image −y (up) and +Fy
image −x.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING

import cv2
import numpy as np

from fingernail.acquisition.sim import optics
from fingernail.acquisition.sim.mechanics import (ContactBasis, ContactParams, ContactSpread, contact_basis,
                                                  draw_contact)
from fingernail.acquisition.sim.optics import TissueOptics
from fingernail.acquisition.sim.perfusion import Physiology, draw_physiology
from fingernail.vocab import FINGERS, LEDS

if TYPE_CHECKING:  # pragma: no cover
    from fingernail.acquisition.sim.camera import CameraParams

PX_PER_MM_PAPER = 13.6  # ≈22 mm field across the 300 px finger region of §3.3
N_FINGER_POINTS = 400   # dense truth contours have a fixed length (contours.npz is (n, m, 2))
N_NAIL_POINTS = 320
SUPERSAMPLE = 4         # masks are drawn 4× finer and area-averaged (sub-pixel edges)
LINE_SUPERSAMPLE = 2    # creases and the hangnail are drawn 2× finer, then area-averaged
# fixed palette: reflectance change at full response of the pressed distal nail bed and tip skin
NAIL_DISTAL_RGB = np.array([0.04, 0.13, 0.085], np.float32)
SKIN_DISTAL_RGB = np.array([0.045, 0.12, 0.085], np.float32)


@dataclass(frozen=True)
class SubjectParams:
    """Distribution of subject anatomy, colour and response (all draws are per subject).

    Pairs ``(a, b)`` named ``*_range`` are uniform ranges, pairs named ``*_mean_sd`` are
    normal; lengths in mm (scaled by ``PX_PER_MM_PAPER * finger_scale``), pixel shifts at
    paper scale (scaled by ``finger_scale``). Person-level draws (finger width, thumb ratio,
    skin tone, blood, nail proportions, hemodynamic lag, response gain) are shared by the
    index finger and thumb of one seed; the rest is drawn per finger.

    Response (fig 4.4): normal-force regions use ``sigma((-Fz - f50) / width)``, so the
    nail bed (``nail_f50_N``, ``nail_width_N``) is ≈96 % saturated at 6 N while the skin
    (``skin_f50_N``, ``skin_width_N``) is ≈94 % at 10 N; shear regions use
    ``2 sigma(F / shear_width_N) - 1``. ``cross_weight_sd_per_N`` adds the other two force
    directions to every region (fig 4.5); ``response_gain_sd`` spreads amplitudes. The
    deformation magnitudes follow fig 3.11 ("a few pixels"): lateral and longitudinal nail
    shift in px per N, and the widening of each side of the distal finger at 6 N.

    Physiology (one line of justification next to each field): cardiac pulsation as a
    photoplethysmographic modulation of the perfused reflectance (``pulse_ptp_range``
    peak-to-peak in green, ``pulse_rgb`` per channel, heart rate and its respiratory /
    Mayer-wave variability), vasomotion (``vasomotion_rms_range`` in the
    ``vasomotion_band_hz`` band) and slow pooling (``slow_tau_s_range``,
    ``slow_weight_range``); each has a switch (``cardiac_pulse``, ``vasomotion``,
    ``slow_pooling``). Relative reflectance values are fractions (0.01 = 1 %).
    """

    finger_width_mm_mean_sd: tuple[float, float] = (15.5, 1.1)   # index, across the nail
    thumb_width_ratio_mean_sd: tuple[float, float] = (1.27, 0.05)
    finger_taper_range: tuple[float, float] = (0.0, 0.06)         # widening per finger width proximally
    nail_width_frac_mean_sd: tuple[float, float] = (0.66, 0.035)  # nail width / finger width
    nail_aspect_index_mean_sd: tuple[float, float] = (1.05, 0.1)  # nail-bed length / width
    nail_aspect_thumb_mean_sd: tuple[float, float] = (0.88, 0.08)
    nail_squareness_range: tuple[float, float] = (2.2, 4.0)       # superellipse exponent (2 = ellipse)
    tip_gap_mm_range: tuple[float, float] = (2.6, 4.2)            # onychodermal band -> fingertip
    free_margin_mm_range: tuple[float, float] = (0.3, 2.2)        # white tip length
    lunula_prob_index: float = 0.45
    lunula_prob_thumb: float = 0.85
    lunula_frac_range: tuple[float, float] = (0.14, 0.28)         # of the nail length
    melanin_range: tuple[float, float] = (0.0, 0.8)               # skin tone, 0 light .. 1 dark
    blood_range: tuple[float, float] = (0.8, 1.2)                 # nail-bed redness
    n_wrinkles_range: tuple[int, int] = (3, 8)                    # knuckle creases
    hangnail_prob: float = 0.35
    n_marks_mean: float = 1.2                                     # freckles, small scars
    tau_s_range: tuple[float, float] = (0.1, 0.4)                 # hemodynamic lag, §2.4.1: 0.1–0.4 s
    nail_f50_N: float = 2.6      # |Fz| of half response of nail-bed regions (≈96 % at 6 N)
    nail_width_N: float = 0.95
    skin_f50_N: float = 5.0      # skin regions: ≈94 % at 10 N
    skin_width_N: float = 1.8
    shear_width_N: float = 2.2   # odd shear response 2 sigma(F/w) - 1 (0.6 at 3 N)
    response_gain_sd: float = 0.2        # log-normal spread of every region's amplitude
    cross_weight_sd_per_N: float = 0.06  # pixels respond to all three directions (fig 4.5)
    shift_x_px_per_N_mean_sd: tuple[float, float] = (0.9, 0.2)   # paper scale, fig 3.11
    shift_y_px_per_N_mean_sd: tuple[float, float] = (0.7, 0.15)
    widen_px_at_6N_mean_sd: tuple[float, float] = (2.5, 0.5)     # each side, distal finger
    placement_offset_px: float = 25.0    # paper-scale spread of the reference nail centre
    placement_angle_deg: float = 4.0     # spread of the finger axis about up/left
    # --- physiological nuisance (perfusion.Physiology; drawn per person, own seed stream) ---
    # cardiac pulsation (photoplethysmography) of nail-bed and skin blood volume
    cardiac_pulse: bool = True
    heart_rate_bpm_range: tuple[float, float] = (55.0, 85.0)   # resting adult heart rate
    rsa_frac_range: tuple[float, float] = (0.02, 0.06)   # resp. sinus arrhythmia: HR swings ±1.5–5 bpm at rest
    respiration_hz_range: tuple[float, float] = (0.2, 0.3)  # 12–18 breaths/min at rest
    mayer_frac_range: tuple[float, float] = (0.005, 0.02)   # 0.1 Hz (Mayer-wave) HR modulation, weaker than RSA
    pulse_ptp_range: tuple[float, float] = (0.005, 0.015)  # green PPG AC/DC of perfused tissue ≈1 % (reflectance PPG)
    pulse_rgb: tuple[float, float, float] = (0.35, 1.0, 0.55)  # HbO2 absorbs green most; red PPG weakest (Verkruysse 2008)
    skin_perfusion_frac: float = 0.5     # dorsal skin pulses/pools about half as much as the dense nail-bed capillaries
    lunula_perfusion_frac: float = 0.3   # the opaque matrix (lunula) hides most of the blood beneath it
    blanch_green_full: float = 0.16      # green rise of a fully blanched bed (0.63 -> ≈0.79, lunula-white): b = 1 - Δg/this
    # vasomotion / thermoregulatory baseline drift of blood volume
    vasomotion: bool = True
    vasomotion_band_hz: tuple[float, float] = (0.01, 0.1)    # endothelial..myogenic bands (Stefanovska 1999, laser Doppler)
    vasomotion_rms_range: tuple[float, float] = (0.005, 0.015)  # rel. green refl.: LF PPG baseline wander, p-p (≈3 rms) a few × the pulse
    vasomotion_skin_ratio: float = 1.0   # skin / nail-bed RMS (both rich in arteriovenous anastomoses)
    # hysteresis: a slow pooling component of the force response (perfusion.Perfusion)
    slow_pooling: bool = True
    slow_tau_s_range: tuple[float, float] = (5.0, 30.0)    # fingertip pulp creep / interstitial fluid shift under held load
    slow_weight_range: tuple[float, float] = (0.08, 0.2)   # slow share of the blood displacement ("slightly" different colour)
    # session-long drift: in a 22–24 °C lab the resting fingertip cools over
    # the first tens of minutes and its arteriovenous anastomoses constrict (cold-induced
    # vasoconstriction): a few to ~10 % less blood, i.e. 1–4 % more green reflectance (a few ×
    # the vasomotion RMS), approached with a 15–45 min time constant
    session_drift: bool = True
    session_drift_range: tuple[float, float] = (0.01, 0.04)
    session_drift_tau_s_range: tuple[float, float] = (900.0, 2700.0)
    # specular highlights (camera.glare): the nail plate as a smooth, doubly curved keratin
    # mirror (n = 1.55) under the LED box; the box's geometry is the rig's (§3.3: above and behind)
    nail_transverse_radius_frac_range: tuple[float, float] = (0.5, 0.75)   # × nail width (≈5–8 mm, index)
    nail_longitudinal_radius_mm_range: tuple[float, float] = (15.0, 30.0)  # the plate is flatter along the finger
    plate_roughness_deg: float = 3.0      # microfacet slope spread of a healthy plate: softens the highlight's edge
    led_elevation_deg: float = 30.0       # the LED box's direction from the camera axis, towards proximal
    led_half_angle_deg: float = 11.0      # half the angle the box subtends at the nail (≈60 mm at 150 mm)
    # --- blanching: the pad's contact mechanics (mechanics.py) or drawn maps -------------
    # the contact makes where the nail whitens follow where and how hard the pad presses,
    # shear included; the drawn maps only reproduce the published result figures
    blanching: str = "contact"           # the blood follows the pad's pressure on the plate; "drawn": maps after the result figures
    # (with "contact" the drawn maps' response settings and cross-axis weights above do not apply)
    contact: ContactParams = field(default_factory=ContactParams)          # the nominal pad
    contact_spread: ContactSpread = field(default_factory=ContactSpread)   # how people's pads differ
    # --- colour: tissue optics (optics.py) or the fixed RGB palette -------------------
    # the optics give each LED's colours, and the colour of a blood change, from one set of
    # tissue spectra; the fixed palette is one set of RGB colours the camera only tints per LED
    spectral_colour: bool = True         # True: tissue optics per LED (optics.py); False: the fixed RGB palette
    optics: TissueOptics = field(default_factory=TissueOptics)


@dataclass
class ColourMap:
    """One force-responsive region: ``M`` is added inside ``rows × cols`` of the patch."""

    name: str
    group: int                # 0 nail, 1 skin (index into Perfusion.force_eff_N)
    weights_per_N: np.ndarray  # (3,)
    bias: float
    odd: bool                  # shear response 2 sigma - 1 instead of sigma - sigma(b)
    rows: slice
    cols: slice
    rgb: np.ndarray            # (h, w, 3) float32 reflectance per unit response (white LED if spectral)
    blood: np.ndarray | None = None   # (h, w) fraction of the resting blood removed per unit response
    rgb_led: dict | None = None       # LED -> (h, w, 3) camera RGB per unit response (spectral colour)
    basis: ContactBasis | None = None  # contact blanching: the response is this component's weight
    component: int = 0

    def response(self, f_eff: np.ndarray) -> float:
        """Response of this region to the lagged forces ``(2, 3)``."""
        if self.basis is not None:
            return float(self.basis.weights(f_eff[self.group])[self.component])   # see responses()
        z = float(self.weights_per_N @ f_eff[self.group]) + self.bias
        if self.odd:
            return 2.0 / (1.0 + np.exp(-z)) - 1.0
        return 1.0 / (1.0 + np.exp(-z)) - 1.0 / (1.0 + np.exp(-self.bias))


def responses(maps: list[ColourMap], f_eff: np.ndarray) -> list[float]:
    """Every map's :meth:`ColourMap.response`; the contact basis's weights are interpolated
    once per basis and tissue group, not once per component map."""
    weights: dict[tuple[int, int], np.ndarray] = {}
    out = []
    for cm in maps:
        if cm.basis is None:
            out.append(cm.response(f_eff))
            continue
        key = (id(cm.basis), cm.group)
        if key not in weights:
            weights[key] = cm.basis.weights(f_eff[cm.group])
        out.append(float(weights[key][cm.component]))
    return out


@dataclass
class Subject:
    """One subject's finger (see the module docstring for frames and conventions).

    Patch arrays are indexed ``[row, col]``; patch pixel ``(col, row)`` has canonical
    coordinates ``(col + origin[0], row + origin[1])``.
    """

    seed_entropy: int
    seed_key: tuple
    finger: str
    params: SubjectParams
    frame_size: tuple[int, int]      # (width, height) the maps were built for
    finger_scale: float
    px_per_mm: float
    origin: np.ndarray               # canonical coords of patch pixel (0, 0)
    alpha: np.ndarray                # (H, W) finger coverage
    base: np.ndarray                 # (H, W, 3) reflectance at rest (camera RGB under the white LED if spectral)
    glare: np.ndarray                # (H, W) specular highlight, × white reflectance (used if camera.glare)
    colour_maps: list[ColourMap]
    disp: np.ndarray                 # (3, H, W, 2) displacement per unit of cx, cy, cz (px)
    shift_px_per_N: np.ndarray       # (2,) lateral, longitudinal nail shift
    widen_px_at_6N: float
    finger_contour: np.ndarray       # (m, 2) patch px, open U from one proximal end round the tip
    nail_contour: np.ndarray         # (k, 2) patch px, closed
    ref_centre_xy: np.ndarray        # frame px of the nail centre at FingerPose()
    ref_angle_rad: float             # canonical -> frame rotation (clockwise positive)
    tau_s: np.ndarray                # (2,) nail, skin
    restraint: dict                  # geometry of the visible restraint (frame px)
    info: dict = field(default_factory=dict)   # drawn anatomy, for reports
    physio: Physiology = field(default_factory=Physiology)   # cardiac pulse and vasomotion (off by default)
    perfused: np.ndarray | None = None  # (H, W, 2) perfused fraction of nail bed / skin (pulse, vasomotion)
    slow_tau_s: np.ndarray = field(default_factory=lambda: np.full(2, 10.0))  # (2,) slow pooling lag, s
    slow_weight: np.ndarray = field(default_factory=lambda: np.zeros(2))      # (2,) slow share κ
    base_led: dict | None = None     # spectral colour: LED -> (H, W, 3) camera RGB at rest (LED included)
    pulse_rgb_led: dict | None = None  # spectral colour: LED -> (3,) pulse weights per channel (green 1)
    cache: dict = field(default_factory=dict, repr=False)

    def __getstate__(self) -> dict:
        # the render cache (lit maps, background per AOI) is rebuilt on demand: don't ship it
        state = self.__dict__.copy()
        state["cache"] = {}
        return state

    @property
    def patch_shape(self) -> tuple[int, int]:
        return self.alpha.shape

    def canonical_to_frame(self) -> np.ndarray:
        """2×3 affine: patch px -> frame px at the reference placement."""
        c, s = np.cos(self.ref_angle_rad), np.sin(self.ref_angle_rad)
        r = np.array([[c, -s], [s, c]])
        t = self.ref_centre_xy + r @ self.origin
        return np.hstack([r, t[:, None]])

    def displacement_coefficients(self, force_N: np.ndarray) -> np.ndarray:
        """Coefficients ``(cx, cy, cz)`` of the three displacement fields for ``force_N``."""
        f = np.asarray(force_N, float)
        cx = self.shift_px_per_N[0] * f[0]
        cy = self.shift_px_per_N[1] * f[1]
        # tissue stiffens: widening saturates (tanh); a plate cannot pull the pad wider
        cz = self.widen_px_at_6N * np.tanh(max(-f[2], 0.0) / 6.0) / np.tanh(1.0)
        return np.array([cx, cy, cz])


# ----------------------------------------------------------------------------- helpers

def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _gauss(x: np.ndarray, mu: float, sd: float) -> np.ndarray:
    return np.exp(-0.5 * ((x - mu) / sd) ** 2)


def _resample_closed(pts: np.ndarray, n: int, start: float = 0.0) -> np.ndarray:
    """``n`` points equally spaced in arc length along the closed polygon ``pts``."""
    p = np.vstack([pts, pts[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    t = (start + np.arange(n) / n) % 1.0 * s[-1]
    return np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])


def _resample_open(pts: np.ndarray, n: int) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])])


def _coverage(polys: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Anti-aliased coverage (0..1) of polygons given in patch px (pixel centres at integers)."""
    k = SUPERSAMPLE
    big = np.zeros((shape[0] * k, shape[1] * k), np.uint8)
    shift = 4
    fine = [np.round(((p + 0.5) * k - 0.5) * (1 << shift)).astype(np.int32) for p in polys]
    cv2.fillPoly(big, fine, 255, lineType=cv2.LINE_8, shift=shift)
    small = cv2.resize(big, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)
    return small.astype(np.float32) / 255.0


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], sigma: float | tuple[float, float]) -> np.ndarray:
    """Unit-variance Gaussian-filtered white noise (texture)."""
    sx, sy = (sigma, sigma) if np.isscalar(sigma) else sigma
    n = rng.standard_normal(shape).astype(np.float32)
    n = cv2.GaussianBlur(n, (0, 0), sigmaX=sx, sigmaY=sy, borderType=cv2.BORDER_REFLECT)
    return n / max(float(n.std()), 1e-6)


def _superellipse(a: float, b_top: float, b_bottom: float, p_top: float, p_bottom: float,
                  n: int = 2000) -> np.ndarray:
    """Closed outline centred at 0: half-width ``a``, extends ``b_top`` up (−y) and ``b_bottom`` down."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    up = s > 0
    p = np.where(up, p_top, p_bottom)
    x = a * np.sign(c) * np.abs(c) ** (2.0 / p)
    y = np.where(up, -b_top, b_bottom) * np.abs(s) ** (2.0 / p)
    return np.column_stack([x, y])


def _seed_sequences(seed: int | np.random.SeedSequence, finger: str) -> tuple[np.random.SeedSequence, np.random.SeedSequence, int, tuple]:
    """Person-level and finger-level seed sequences (same person for index and thumb)."""
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    key = tuple(ss.spawn_key)
    person = np.random.SeedSequence(ss.entropy, spawn_key=key + (0,))
    fing = np.random.SeedSequence(ss.entropy, spawn_key=key + (1 + FINGERS.index(finger),))
    return person, fing, ss.entropy, key


def _person_stream(person_ss: np.random.SeedSequence, k: int) -> np.random.Generator:
    """Stream ``k`` of the person's seed: draws of its own, leaving the person's other draws as they are."""
    return np.random.default_rng(np.random.SeedSequence(person_ss.entropy, spawn_key=tuple(person_ss.spawn_key) + (k,)))


# ----------------------------------------------------------------------------- specular

def specular_highlight(x_mm: np.ndarray, y_mm: np.ndarray, r_trans_mm: float, r_long_mm: float,
                       P: SubjectParams) -> np.ndarray:
    """Radiance of the LED box mirrored in the nail plate, relative to a perfect white diffuser
    under the same box (the units of the rest reflectance).

    The plate ``h = −x²/(2 R_x) − y²/(2 R_y)`` (canonical mm from the nail centre, +y proximal)
    has the normal ``n ∝ (x/R_x, y/R_y, 1)``; the camera looks down ``z``, the box lies at
    ``led_elevation_deg`` from it towards proximal. The box shows where ``n`` is within half
    the box's half-angle of the half vector (reflection doubles angles), the edge softened by
    the plate's microfacets. There the radiance is the Fresnel reflectance ``F0 = ((n−1)/(n+1))²``
    of the box's radiance ``L``, while a white diffuser returns ``L Ω cos θ / π``: the ratio is
    ``F0 π / (Ω cos θ)`` (> 1: a highlight saturates the 8-bit image, as on real nails).
    """
    from scipy.special import erf

    nx, ny = np.asarray(x_mm) / r_trans_mm, np.asarray(y_mm) / r_long_mm
    norm = np.sqrt(nx * nx + ny * ny + 1.0)
    half = np.deg2rad(P.led_elevation_deg) / 2
    cos_dev = (ny * np.sin(half) + np.cos(half)) / norm          # n · h
    dev = np.arccos(np.clip(cos_dev, -1.0, 1.0))
    beta = np.deg2rad(P.led_half_angle_deg)
    edge = 0.5 * (1.0 + erf((beta / 2 - dev) / (np.sqrt(2.0) * np.deg2rad(P.plate_roughness_deg) / 2)))
    f0 = ((1.55 - 1.0) / (1.55 + 1.0)) ** 2
    omega = np.pi * beta ** 2
    return f0 * np.pi / (omega * np.cos(np.deg2rad(P.led_elevation_deg))) * edge


# ----------------------------------------------------------------------------- palettes

def _fixed_palette(melanin: float, blood: float, hue: np.ndarray, fm_gain: float) -> dict:
    """The earlier RGB palette (linear reflectance; the camera multiplies by its LED vector)."""
    light_skin = np.array([0.88, 0.67, 0.57])
    dark_skin = np.array([0.46, 0.29, 0.20])
    skin_rgb = (light_skin * (1 - melanin) + dark_skin * melanin) * (1 + 0.025 * hue)
    return dict(
        skin=skin_rgb,
        bed=np.array([0.87, 0.63 - 0.08 * (blood - 1), 0.60 - 0.06 * (blood - 1)]) * (1 - 0.25 * melanin)
        + 0.04 * (hue * np.array([1, 0.5, 0.5])),
        lunula=np.array([0.90, 0.79, 0.76]) * (1 - 0.12 * melanin),
        margin=np.array([0.88, 0.85, 0.77]) * fm_gain,
        tip=skin_rgb * np.array([1.03, 0.94, 0.96]),   # hyponychium / fold skin, pinker
        blotch=np.array([0.6, 1.0, 0.8]), knuckle=np.array([0.02, 0.07, 0.06]),
        rim=np.array([0.0, 0.22, 0.25]), ody=np.array([0.55, 1.0, 1.1]),
        freckle=np.array([0.55, 0.40, 0.32]) / np.array([0.8, 0.6, 0.5]) * 0.8,
        red_mark=np.array([0.95, 0.55, 0.55]) / np.array([0.8, 0.6, 0.5]) * 0.8,
        pale=np.array([1.12, 1.15, 1.15]), neutral=np.ones(3))


def _darkening(rest_rgb: np.ndarray, more_rgb: np.ndarray) -> np.ndarray:
    """Relative darkening per channel from ``rest_rgb`` to ``more_rgb`` (more blood), green = 1."""
    d = 1.0 - more_rgb / rest_rgb
    return d / d[1]


def _blood_tint(t: TissueOptics, led: str, tone: float) -> np.ndarray:
    """Relative darkening of skin per channel when its blood doubles (green = 1)."""
    sp = optics.load_spectra()
    return _darkening(optics.camera_rgb(optics.skin_reflectance(sp, t, tone), led),
                      optics.camera_rgb(optics.skin_reflectance(sp, t, tone, blood_change=-1.0), led))


def _spectral_palette(t: TissueOptics, led: str, melanin: float, blood: float, hue: np.ndarray,
                      fm_gain: float) -> dict:
    """Camera RGB under ``led`` of every tissue of the finger, from :mod:`.optics`: skin of
    tone ``melanin``, the nail bed with ``blood`` × its blood, lunula, free margin; the
    blood-related shadings (blotches, knuckle, rim, onychodermal band) darken along the optics'
    own blood tint, freckles are skin with more melanin, red marks skin with more blood."""
    sp = optics.load_spectra()
    rgb = lambda refl: optics.camera_rgb(refl, led)  # noqa: E731
    skin = rgb(optics.skin_reflectance(sp, t, melanin))
    cast = 1 + 0.025 * hue                   # a small individual colour cast
    tint = _blood_tint(t, led, melanin)
    return dict(
        skin=skin * cast,
        bed=rgb(optics.nail_reflectance(sp, t, blood)) * (1 + 0.03 * hue * np.array([1, 0.5, 0.5])),
        lunula=rgb(optics.lunula_reflectance(sp, t)),
        margin=rgb(optics.margin_reflectance(sp, t)) * fm_gain,
        tip=rgb(optics.skin_reflectance(sp, t, melanin, blood_change=-0.3)) * cast,   # fold skin: more blood
        blotch=tint, knuckle=0.07 * tint, rim=0.22 * tint, ody=tint,
        freckle=rgb(optics.skin_reflectance(sp, t, min(melanin + 0.35, 1.0))) / skin,
        red_mark=rgb(optics.skin_reflectance(sp, t, melanin, blood_change=-1.5)) / skin,
        pale=rgb(optics.skin_reflectance(sp, t, melanin, blood_change=0.5)) / skin,   # dry skin, less blood
        neutral=optics.led_rgb(led))          # a specular sheen has the LED's colour


def _blood_secants(t: TissueOptics, led: str, tone: float, blood: float, beta: float,
                   odd: bool) -> tuple[np.ndarray, np.ndarray]:
    """Camera RGB change (nail bed, skin) of a region that removes the fraction ``beta`` of the
    resting blood at full response: the secant from rest (even responses, exact at 0 and full
    response) or the chord from ``-beta`` to ``+beta`` (odd shear responses, either sign)."""
    sp = optics.load_spectra()
    beta = float(np.clip(beta, -2.0, 0.95))
    nail = lambda c: optics.camera_rgb(optics.nail_reflectance(sp, t, blood, c), led)  # noqa: E731
    skin = lambda c: optics.camera_rgb(optics.skin_reflectance(sp, t, tone, c), led)  # noqa: E731
    if odd:
        return (nail(beta) - nail(-beta)) / 2, (skin(beta) - skin(-beta)) / 2
    return nail(beta) - nail(0.0), skin(beta) - skin(0.0)


def _pulse_weights(t: TissueOptics, led: str, blood: float) -> np.ndarray:
    """Relative change per channel of the nail bed for 5 % more blood (green = 1): the
    photoplethysmogram's colour under ``led``."""
    sp = optics.load_spectra()
    return _darkening(optics.camera_rgb(optics.nail_reflectance(sp, t, blood), led),
                      optics.camera_rgb(optics.nail_reflectance(sp, t, blood, -0.05), led))


# ----------------------------------------------------------------------------- contact maps

def _contact_maps(P: SubjectParams, contact: ContactParams, X: np.ndarray, Y: np.ndarray, ppm: float,
                  y_tip: float, y_end: float, hw: float, a_nail: np.ndarray, tissue_blood: np.ndarray,
                  melanin: float, blood: float) -> list[ColourMap]:
    """Colour maps of the contact blanching: the principal components of its field over the
    distal finger, one map per component and tissue (nail bed: the nail's lag; skin: the
    skin's), each weighted by the field's interpolated weight at the tissue's lagged force."""
    rows = np.flatnonzero((Y[:, 0] >= y_tip - 2.0) & (Y[:, 0] <= min(y_end, -y_tip)))
    cols = np.flatnonzero(np.abs(X[0]) <= hw + 2.0)
    rs, cs = slice(int(rows[0]), int(rows[-1]) + 1), slice(int(cols[0]), int(cols[-1]) + 1)
    # the field varies over millimetres (3-mm spreads): computed every 0.25 mm, then resampled
    step = max(1, int(round(0.25 * ppm)))
    x_mm, y_mm = X[rs, cs][::step, ::step] / ppm, Y[rs, cs][::step, ::step] / ppm
    centre = np.array([0.0, y_tip / ppm + contact.contact_from_tip_mm])
    coarse = contact_basis(x_mm, y_mm, ppm / step, centre, tissue_blood[rs, cs][::step, ::step], contact,
                           y_tip / ppm)
    shape = (rs.stop - rs.start, cs.stop - cs.start)
    # resample each map onto the patch pixels (coarse sample k sits on patch pixel k · step)
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]].astype(np.float32) / np.float32(step)
    full = np.stack([cv2.remap(m, xx, yy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) for m in coarse.maps])
    full *= (tissue_blood[rs, cs] > 1e-3)        # no blood, no change (the resampling blurs the edge)
    basis = replace(coarse, maps=full)
    on_nail = a_nail[rs, cs, None]
    if P.spectral_colour:
        per_unit = {led: _blood_secants(P.optics, led, melanin, blood, 0.95, False) for led in LEDS}
        per_unit = {led: (dn / 0.95, ds / 0.95) for led, (dn, ds) in per_unit.items()}
    else:   # the drawn nail-distal and skin-distal maps' colour of a full blanching
        fade = 1 - 0.3 * melanin
        per_unit = {"white": (NAIL_DISTAL_RGB / (NAIL_DISTAL_RGB[1] / P.blanch_green_full) * fade,
                              SKIN_DISTAL_RGB / (SKIN_DISTAL_RGB[1] / P.blanch_green_full) * fade)}
    maps = []
    for j, field_j in enumerate(basis.maps):
        for group, tissue in ((0, on_nail[..., 0]), (1, 1.0 - on_nail[..., 0])):
            part = (field_j * tissue).astype(np.float32)
            if not np.any(np.abs(part) > 1e-6):
                continue
            rgb_led = {led: (part[..., None] * (on_nail * dn + (1 - on_nail) * ds)).astype(np.float32)
                       for led, (dn, ds) in per_unit.items()}
            maps.append(ColourMap(f"contact_{'nail' if group == 0 else 'skin'}_{j}", group, np.zeros(3), 0.0,
                                  False, rs, cs, rgb_led["white"], blood=np.clip(part, -1.0, 1.0),
                                  rgb_led=rgb_led if P.spectral_colour else None, basis=basis, component=j))
    return maps


# ----------------------------------------------------------------------------- builder parts
# Each part below draws from the finger's generator ``rf`` (or the person's ``rp``) in the
# order make_subject calls them; the subject is seeded, so reordering any draw changes
# every image.

@dataclass(frozen=True)
class _Person:
    """Person-level draws, shared by the index finger and thumb of one seed."""

    width_index_mm: float   # index finger width across the nail
    thumb_ratio: float      # thumb width / index width
    melanin: float          # skin tone, 0 light .. 1 dark
    blood: float            # nail-bed redness
    nail_frac: float        # nail width / finger width, before the finger's own spread
    tau_nail: float         # hemodynamic lag of the nail bed, s
    tau_skin: float         # and of the skin
    hue: np.ndarray         # (3,) small individual colour cast
    gain: float             # response gain shared by every region of this person


@dataclass(frozen=True)
class _Nuisance:
    """Physiological nuisance of the person, from its own stream of the person's seed."""

    physio: Physiology
    slow_tau_s: np.ndarray    # (2,) slow pooling lag, nail and skin
    slow_weight: np.ndarray   # (2,) slow share of the response (0 without slow pooling)


@dataclass(frozen=True)
class _Anatomy:
    """Finger-level anatomy, canonical px (lengths at this finger scale)."""

    width_mm: float    # finger width across the nail
    hw: float          # finger half-width
    taper: float       # widening per finger width proximally
    a_n: float         # nail half-width
    L_n: float         # nail-bed length, cuticle -> onychodermal band
    p_side: float      # superellipse exponent of the proximal nail (squareness)
    p_dist: float      # and of the flatter distal arc
    b_d: float         # nail extent distal of its centre
    b_p: float         # and proximal
    gap: float         # onychodermal band -> fingertip outline
    fm: float          # free-margin length
    r_tip: float       # fingertip cap depth
    p_tip: float       # fingertip cap exponent
    lunula: bool
    lunula_h: float    # lunula height
    n_wrinkles: int    # knuckle creases
    hangnail: bool
    n_marks: int       # freckles and small scars
    y_tip: float       # canonical y of the fingertip on the axis
    y_cap: float       # where the straight sides begin
    y_end: float       # proximal end of the truth finger contour


@dataclass(frozen=True)
class _Frame:
    """Reference placement in the frame and the canonical patch's pixel grid."""

    size: tuple[int, int]     # (W, H) frame px
    centre: np.ndarray        # (2,) frame px of the nail centre at the reference placement
    angle: float              # canonical -> frame rotation
    y_max: float              # proximal extent of the patch, canonical px
    margin: float             # patch margin around the finger
    origin: np.ndarray        # (2,) canonical coords of patch pixel (0, 0)
    shape: tuple[int, int]    # (Hp, Wp)
    X: np.ndarray             # (Hp, Wp) canonical x of every patch pixel, float32
    Y: np.ndarray             # (Hp, Wp) canonical y


@dataclass(frozen=True)
class _Masks:
    """The outlines (canonical px) and their anti-aliased coverages on the patch."""

    finger_open: np.ndarray   # (m, 2) open U from the −x proximal end round the tip
    nail_poly: np.ndarray     # (k, 2) closed nail-bed outline
    a_f: np.ndarray           # finger
    a_nail: np.ndarray        # nail bed
    a_plate: np.ndarray       # nail plate (bed and free margin)
    a_fm: np.ndarray          # visible free margin
    a_lun: np.ndarray         # lunula (0 without)


@dataclass(frozen=True)
class _Shading:
    """Shading of the finger as a cylinder/dome lit from above-behind."""

    nz: np.ndarray            # surface normal's z component
    shade: np.ndarray         # diffuse shading
    groove: np.ndarray        # shadow in the nail folds
    plate_dist: np.ndarray    # distance to the nail plate, px
    rim: np.ndarray           # (Hp, Wp, 1) how far light travels through tissue towards the silhouette


@dataclass(frozen=True)
class _Skin:
    """Skin textures (drawn once; the colours are per LED) and the free margin's brightness."""

    fm_gain: float            # free-margin brightness
    tex_fine: np.ndarray      # unit-variance textures at three scales
    tex_mid: np.ndarray
    tex_low: np.ndarray
    lum: np.ndarray           # skin luminance variation (textures and pores)
    blotchiness: np.ndarray   # (Hp, Wp, 1) patches with more blood
    near_nail: np.ndarray     # (Hp, Wp, 1) closeness to the nail plate
    pinkness: np.ndarray      # (Hp, Wp, 1) periungual skin and tip
    sheen: np.ndarray         # soft sheen of the LED box on the dorsal skin ridge


@dataclass(frozen=True)
class _Creases:
    """Wrinkles over the distal joint and fine skin lines."""

    crease: np.ndarray        # crease depth 0..1
    knuckle: np.ndarray       # (Hp, Wp, 1) knuckle darkening profile
    ridge: np.ndarray         # the lit ridge on each crease's distal side


@dataclass(frozen=True)
class _NailLook:
    """The nail's appearance: ridges, onychodermal band, free margin, gloss."""

    bed_var: np.ndarray       # nail-bed brightness variation (ridges, texture)
    ln: np.ndarray            # normalised position along the nail, −1 cuticle .. +1 onychodermal band
    ody: np.ndarray           # onychodermal band
    fmv: np.ndarray           # free-margin brightness variation
    shade: np.ndarray         # the plate's shading
    sheen: np.ndarray         # the LED box's soft sheen along the plate's lateral thirds


@dataclass(frozen=True)
class _Hangnail:
    """A torn skin sliver beside the nail and its shadow."""

    flap: np.ndarray
    shadow: np.ndarray


@dataclass(frozen=True)
class _Layers:
    """Everything :func:`_compose` combines with one LED's palette."""

    masks: _Masks
    shading: _Shading
    skin: _Skin
    creases: _Creases
    marks: list[tuple[np.ndarray, str]]   # (Hp, Wp, 1) profile and palette key of each mark
    nail: _NailLook
    hangnail: _Hangnail | None


@dataclass(frozen=True)
class _Colours:
    """Rest colour of the finger and the pulse's colour."""

    base: np.ndarray              # (Hp, Wp, 3) rest reflectance (white LED if spectral)
    base_led: dict | None         # spectral: LED -> (Hp, Wp, 3)
    pulse_led: dict | None        # spectral: LED -> (3,) pulse weights
    physio: Physiology            # with the optics' pulse colour if spectral


@dataclass(frozen=True)
class _Perfused:
    """Perfused fraction of nail bed and skin (pulse, vasomotion, contact blanching)."""

    nail: np.ndarray
    skin: np.ndarray


@dataclass(frozen=True)
class _MapSpec:
    """A drawn colour-response region before it is cropped and coloured."""

    name: str
    group: int               # 0 nail, 1 skin
    weights: np.ndarray      # (3,) per N
    bias: float
    odd: bool                # shear response
    shape: np.ndarray        # (Hp, Wp) spatial profile
    rgb: np.ndarray          # (3,) reflectance change at full response (fixed palette)


def _draw_person(rp: np.random.Generator, P: SubjectParams) -> _Person:
    """Person-level draws (shared by index finger and thumb).

    Parameters
    ----------
    rp
        The person's generator.
    P
        Subject distribution.

    Returns
    -------
    _Person
    """
    width_index_mm = rp.normal(*P.finger_width_mm_mean_sd)
    thumb_ratio = rp.normal(*P.thumb_width_ratio_mean_sd)
    melanin = rp.uniform(*P.melanin_range)
    blood = rp.uniform(*P.blood_range)
    nail_frac_person = rp.normal(*P.nail_width_frac_mean_sd)
    tau_nail = rp.uniform(*P.tau_s_range)
    tau_skin = float(np.clip(tau_nail * rp.uniform(1.0, 1.4), *P.tau_s_range))
    hue = rp.normal(0.0, 1.0, 3)
    gain_person = np.exp(rp.normal(0.0, P.response_gain_sd * 0.6))
    return _Person(width_index_mm, thumb_ratio, melanin, blood, nail_frac_person, tau_nail, tau_skin, hue,
                   gain_person)


def _draw_nuisance(person_ss: np.random.SeedSequence, P: SubjectParams) -> _Nuisance:
    """Physiology and slow pooling from stream 7 of the person's seed.

    Parameters
    ----------
    person_ss
        The person's seed sequence.
    P
        Subject distribution.

    Returns
    -------
    _Nuisance
        A stream of its own, so switching the nuisance on or off leaves the anatomy unchanged.
    """
    rph = _person_stream(person_ss, 7)
    physio = draw_physiology(rph, P)
    slow_tau = rph.uniform(*P.slow_tau_s_range)
    slow_tau = np.array([slow_tau, slow_tau * rph.uniform(0.8, 1.25)])
    slow_w = rph.uniform(*P.slow_weight_range, 2) * float(P.slow_pooling)
    return _Nuisance(physio, slow_tau, slow_w)


def _draw_anatomy(rf: np.random.Generator, P: SubjectParams, person: _Person, thumb: bool,
                  ppm: float) -> _Anatomy:
    """Finger-level anatomy: finger and nail proportions, lunula, wrinkle/hangnail/mark counts.

    Parameters
    ----------
    rf
        The finger's generator.
    P
        Subject distribution.
    person
        The person's draws (width, thumb ratio, nail proportion).
    thumb
        Whether the finger is the thumb.
    ppm
        Patch px per mm.

    Returns
    -------
    _Anatomy
    """
    width_mm = person.width_index_mm * (person.thumb_ratio if thumb else 1.0) * np.exp(rf.normal(0, 0.02))
    hw = 0.5 * width_mm * ppm
    taper = rf.uniform(*P.finger_taper_range)
    nail_frac = float(np.clip(person.nail_frac + rf.normal(0, 0.015), 0.52, 0.78))
    a_n = nail_frac * hw
    aspect = rf.normal(*(P.nail_aspect_thumb_mean_sd if thumb else P.nail_aspect_index_mean_sd))
    L_n = float(np.clip(aspect, 0.65, 1.45)) * 2 * a_n
    p_side = rf.uniform(*P.nail_squareness_range)
    p_dist = rf.uniform(1.8, 2.6)                 # onychodermal band is a flatter arc
    b_d = 0.5 * L_n * rf.uniform(0.85, 1.0)
    b_p = L_n - b_d
    gap = rf.uniform(*P.tip_gap_mm_range) * ppm
    fm = min(rf.uniform(*P.free_margin_mm_range) * ppm, gap - 0.8 * ppm)
    r_tip = hw * rf.uniform(0.85, 1.15)
    p_tip = rf.uniform(2.0, 2.7)
    lunula = rf.random() < (P.lunula_prob_thumb if thumb else P.lunula_prob_index)
    lunula_h = rf.uniform(*P.lunula_frac_range) * L_n
    n_wr = int(rf.integers(P.n_wrinkles_range[0], P.n_wrinkles_range[1] + 1))
    hangnail = rf.random() < P.hangnail_prob
    n_marks = int(rf.poisson(P.n_marks_mean))
    y_tip = -(b_d + gap)
    y_cap = y_tip + r_tip
    y_end = b_p + rf.uniform(0.9, 1.3) * hw
    return _Anatomy(width_mm, hw, taper, a_n, L_n, p_side, p_dist, b_d, b_p, gap, fm, r_tip, p_tip, lunula,
                    lunula_h, n_wr, hangnail, n_marks, y_tip, y_cap, y_end)


def _reference_frame(rf: np.random.Generator, P: SubjectParams, anat: _Anatomy, cam: "CameraParams",
                     thumb: bool) -> _Frame:
    """Where the finger sits in the frame at the reference placement, and the patch grid
    that covers it out beyond the frame edge.

    Parameters
    ----------
    rf
        The finger's generator.
    P
        Subject distribution (placement spread).
    anat
        The finger's anatomy.
    cam
        Frame size and finger scale.
    thumb
        Whether the finger is the thumb (it points left, the index finger up).

    Returns
    -------
    _Frame
    """
    hw, taper, y_tip, y_cap = anat.hw, anat.taper, anat.y_tip, anat.y_cap
    sc = cam.finger_scale
    W, H = cam.frame_width, cam.frame_height
    off = rf.normal(0.0, 1.0, 2) * P.placement_offset_px * sc
    # the nail sits slightly distal of the frame centre so the finger enters from the edge
    centre = np.array([W / 2.0, H / 2.0]) + off + (np.array([-0.25 * hw, 0.0]) if thumb else np.array([0.0, -0.25 * hw]))
    angle = (-np.pi / 2 if thumb else 0.0) + np.deg2rad(rf.normal(0.0, P.placement_angle_deg / 2))
    # proximal extent: beyond the frame edge plus pose margin
    far = (W - centre[0]) if thumb else (H - centre[1])
    y_max = far / max(np.cos(angle if not thumb else angle + np.pi / 2), 0.5) + 40 * sc + hw * 0.3
    margin = 14 * sc + 6
    x_lim = hw * (1 + taper * (y_max - y_cap) / (2 * hw)) + margin
    origin = np.array([np.floor(-x_lim), np.floor(y_tip - margin)])
    Hp = int(np.ceil(y_max - origin[1])) + 1
    Wp = int(np.ceil(x_lim - origin[0])) + 1
    ys = np.arange(Hp, dtype=np.float32) + np.float32(origin[1])
    xs = np.arange(Wp, dtype=np.float32) + np.float32(origin[0])
    X, Y = np.meshgrid(xs, ys)
    return _Frame((W, H), centre, angle, y_max, margin, origin, (Hp, Wp), X, Y)


def _outlines(rf: np.random.Generator, anat: _Anatomy, frame: _Frame, sc: float) -> _Masks:
    """Finger and nail outlines (canonical coords) and their coverages on the patch.

    Parameters
    ----------
    rf
        The finger's generator (outline wobble, trimmed-edge irregularity, lunula width).
    anat
        The finger's anatomy.
    frame
        The patch grid.
    sc
        Finger scale.

    Returns
    -------
    _Masks
    """
    hw, taper, y_cap, y_end, r_tip, p_tip = anat.hw, anat.taper, anat.y_cap, anat.y_end, anat.r_tip, anat.p_tip
    a_n, b_d, b_p, fm = anat.a_n, anat.b_d, anat.b_p, anat.fm
    origin, shape, X = frame.origin, frame.shape, frame.X
    wob_f = rf.normal(0, 1, 4)

    def half_width(y):
        yy = np.maximum(y - y_cap, 0.0)
        w = hw * (1.0 + taper * yy / (2 * hw))
        w = w + 0.012 * hw * (wob_f[0] * np.sin(yy / (1.7 * hw) + wob_f[1]) + wob_f[2] * np.sin(yy / (0.7 * hw) + wob_f[3]))
        return w
    phi = np.linspace(0.0, np.pi, 600)
    cap = np.column_stack([
        half_width(y_cap) * np.sign(np.cos(phi)) * np.abs(np.cos(phi)) ** (2 / p_tip),
        y_cap - r_tip * np.abs(np.sin(phi)) ** (2 / p_tip)])  # from +x side round the tip to -x
    ys_side = np.linspace(y_cap, y_end, 400)[1:]
    left = np.column_stack([-half_width(ys_side), ys_side])[::-1]      # proximal -> cap
    right = np.column_stack([half_width(ys_side), ys_side])            # cap -> proximal
    finger_open = np.vstack([left, cap[::-1], right])                  # -x proximal, tip, +x proximal
    ys_long = np.linspace(y_end, frame.y_max + frame.margin, 50)[1:]
    mask_poly = np.vstack([np.column_stack([-half_width(ys_long[::-1]), ys_long[::-1]]), finger_open,
                           np.column_stack([half_width(ys_long), ys_long])])
    nail_poly = _superellipse(a_n, b_d, b_p, anat.p_dist, anat.p_side)
    # nail sides of real nails are flatter than the ends: blend towards squareness
    wob_n = rf.normal(0, 0.006, 3)
    tt = np.arctan2(nail_poly[:, 1], nail_poly[:, 0])
    nail_poly = nail_poly * (1.0 + wob_n[0] * np.sin(2 * tt) + wob_n[1] * np.sin(3 * tt + wob_n[2] * 100))[:, None]
    # nail plate = bed + free margin: the white crescent beyond the onychodermal band is
    # thickest on the axis and thins out towards the lateral folds; trimmed edge slightly irregular
    plate_poly = nail_poly.copy()
    irr = 1.0 + 0.05 * _smooth_noise(rf, (1, len(plate_poly)), (60, 0.1))[0]
    e_thick = rf.uniform(0.35, 0.6)
    thick = fm * np.clip(1.0 - (plate_poly[:, 0] / a_n) ** 4, 0, 1) ** e_thick * irr
    plate_poly[:, 1] -= np.where(plate_poly[:, 1] < 0, thick, 0.0)
    to_px = lambda p: p - origin  # noqa: E731  canonical -> patch px
    a_f = _coverage([to_px(mask_poly)], shape)
    # the lateral folds overlap the plate a little: soft but symmetric edge (the 50 % level stays on the contour)
    a_nail = cv2.GaussianBlur(_coverage([to_px(nail_poly)], shape), (0, 0), 0.45 * sc + 0.25)
    a_plate = np.maximum(_coverage([to_px(plate_poly)], shape), a_nail)
    # where the crescent is thin it is translucent: the skin beneath shows through
    thin = np.clip(fm * np.clip(1.0 - (X / a_n) ** 4, 0, 1) ** e_thick / (5.0 * sc + 1.0), 0, 1)
    a_fm = np.clip(a_plate - a_nail, 0, 1) * a_f * thin
    if anat.lunula:
        lun = _superellipse(a_n * rf.uniform(0.6, 0.8), anat.lunula_h, anat.lunula_h, 2.0, 2.0)
        lun[:, 1] += b_p
        a_lun = 0.85 * cv2.GaussianBlur(_coverage([to_px(lun)], shape), (0, 0), 3.0 * sc + 0.5) * a_nail
    else:
        a_lun = np.zeros(shape, np.float32)
    return _Masks(finger_open, nail_poly, a_f, a_nail, a_plate, a_fm, a_lun)


def _shading(anat: _Anatomy, frame: _Frame, masks: _Masks, sc: float) -> _Shading:
    """Shading of a cylinder/dome lit from above-behind, and the fold shadow of the plate.

    Parameters
    ----------
    anat
        The finger's anatomy (half-width = the dome's radius).
    frame
        The patch grid.
    masks
        Finger and plate coverage.
    sc
        Finger scale.

    Returns
    -------
    _Shading
    """
    hw, Y = anat.hw, frame.Y
    inside = (masks.a_f > 0.5).astype(np.uint8)
    d_in = cv2.distanceTransform(inside, cv2.DIST_L2, 5).astype(np.float32)
    R = hw
    nz = np.sqrt(np.clip(d_in * (2 * R - d_in), 0, None)) / R
    nz = np.clip(nz, 0, 1)
    shade = 0.42 + 0.58 * nz ** 0.7
    shade *= (1.0 + 0.05 * np.clip(Y / (3 * hw), -1, 1)).astype(np.float32)  # LED behind: brighter proximally
    nail_plate_d = cv2.distanceTransform((masks.a_plate < 0.5).astype(np.uint8), cv2.DIST_L2, 5).astype(np.float32)
    groove = 1.0 - 0.30 * np.exp(-nail_plate_d / (2.2 * sc + 0.8))    # shadow in the nail folds
    # subsurface scattering: towards the silhouette the light has travelled through more
    # blood-filled tissue, so the rim is redder as well as darker
    rim = (1.0 - nz)[..., None]
    return _Shading(nz, shade, groove, nail_plate_d, rim)


def _skin_textures(rf: np.random.Generator, anat: _Anatomy, frame: _Frame, shading: _Shading,
                   sc: float) -> _Skin:
    """Skin textures and pores, blotches, pink periungual skin and tip, the skin's sheen.

    Parameters
    ----------
    rf
        The finger's generator (free-margin brightness first, then the textures and pores).
    anat
        The finger's anatomy.
    frame
        The patch grid.
    shading
        Distance to the nail plate.
    sc
        Finger scale.

    Returns
    -------
    _Skin
    """
    hw, shape, X, Y = anat.hw, frame.shape, frame.X, frame.Y
    fm_gain = rf.uniform(0.88, 1.0)
    tex_fine = _smooth_noise(rf, shape, 0.8 * sc + 0.3)
    tex_mid = _smooth_noise(rf, shape, 3.0 * sc + 0.5)
    tex_low = _smooth_noise(rf, shape, 14.0 * sc + 1.0)
    pores = (rf.random(shape) < 0.004).astype(np.float32)
    pores = cv2.GaussianBlur(pores, (0, 0), 0.9 * sc + 0.4) * 6.0
    lum_skin = 1.0 + 0.025 * tex_fine + 0.03 * tex_mid + 0.04 * tex_low - 0.15 * np.clip(pores, 0, 1)
    blotchiness = 0.07 * np.clip(tex_low, 0, None)[..., None]       # patches with more blood
    near_nail = np.exp(-shading.plate_dist / (0.15 * hw))[..., None]
    tipness = _smoothstep(-anat.b_d + 0.02 * hw, anat.y_tip, Y)[..., None]
    pinkness = 0.6 * near_nail + 0.5 * tipness * (1 - near_nail)     # periungual skin and tip
    # soft sheen of the LED box on the dorsal skin ridge (mildly oily skin), patchy
    skin_sheen = (0.035 * np.exp(-0.5 * ((X - 0.1 * hw) / (0.3 * hw)) ** 2)
                  * np.clip(0.6 + 0.5 * tex_low, 0, 1.2) * (1 - near_nail[..., 0]))
    return _Skin(fm_gain, tex_fine, tex_mid, tex_low, lum_skin, blotchiness, near_nail, pinkness, skin_sheen)


def _creases(rf: np.random.Generator, anat: _Anatomy, frame: _Frame, masks: _Masks, sc: float) -> _Creases:
    """Creases over the distal joint and fine cross-hatching, drawn 2× finer and blurred.

    Parameters
    ----------
    rf
        The finger's generator.
    anat
        The finger's anatomy (crease count, joint position).
    frame
        The patch grid.
    masks
        Plate coverage (no creases on the nail).
    sc
        Finger scale.

    Returns
    -------
    _Creases
    """
    hw, b_p, n_wr, y_tip = anat.hw, anat.b_p, anat.n_wrinkles, anat.y_tip
    origin, shape, Y = frame.origin, frame.shape, frame.Y
    Hp, Wp = shape
    k2 = LINE_SUPERSAMPLE
    crease = np.zeros((Hp * k2, Wp * k2), np.uint8)
    y_joint = b_p + rf.uniform(0.35, 0.75) * hw
    for i in range(2 * n_wr):   # knuckle creases: wavy, of varying length, clustered at the joint
        y0 = y_joint + rf.normal(0.0, 0.2 * hw)
        bend = rf.uniform(-0.06, 0.14) * hw
        half = hw * rf.uniform(0.25, 0.9)
        xs_c = np.linspace(-half, half, 40) + rf.normal(0, 0.25 * hw)
        yc = (y0 + bend * (xs_c / hw) ** 2 + 1.2 * sc * np.sin(xs_c / (rf.uniform(6, 16) * sc) + rf.uniform(0, 6))
              + 0.6 * sc * np.sin(xs_c / (rf.uniform(2.5, 5) * sc) + rf.uniform(0, 6)))
        pts = np.round((np.column_stack([xs_c, yc]) - origin + 0.5) * k2 * 16 - 8).astype(np.int32)
        major = i < n_wr
        cv2.polylines(crease, [pts], False, int(rf.uniform(140, 255) if major else rf.uniform(60, 140)),
                      max(1, int(round(rf.uniform(1.5, 3.5 if major else 2.0) * sc))), cv2.LINE_AA, shift=4)
    n_hatch = int(260 * (hw / 100.0) ** 2)
    for _ in range(n_hatch):  # fine skin lines, mostly away from the nail
        c0 = np.array([rf.uniform(-hw, hw), rf.uniform(y_tip + 0.2 * hw, frame.y_max)])
        ang = rf.choice([0.6, -0.6, 0.05]) + rf.normal(0, 0.25)
        ln = rf.uniform(6, 22) * sc
        d = np.array([np.cos(ang), np.sin(ang)]) * ln / 2
        pts = np.round((np.stack([c0 - d, c0 + d]) - origin + 0.5) * k2 * 16 - 8).astype(np.int32)
        cv2.polylines(crease, [pts], False, int(rf.uniform(30, 90)), 1, cv2.LINE_AA, shift=4)
    crease_f = cv2.resize(crease, (Wp, Hp), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    crease_f = cv2.GaussianBlur(crease_f, (0, 0), 0.6 * sc + 0.3) * (1 - masks.a_plate)
    crease_f *= np.clip(0.65 + 0.35 * _smooth_noise(rf, shape, 6.0 * sc + 1.0), 0.2, 1.2)  # depth varies along a line
    knuckle = _gauss(Y, y_joint, 0.35 * hw)[..., None]
    # a crease is a dark fold with a lit ridge on its distal side (light from above-behind)
    ridge = np.roll(crease_f, -max(1, int(round(1.5 * sc))), axis=0) * (1 - crease_f)
    return _Creases(crease_f, knuckle, ridge)


def _marks(rf: np.random.Generator, anat: _Anatomy, frame: _Frame, sc: float) -> list[tuple[np.ndarray, str]]:
    """Freckles (melanin) and small red scars (blood) on the skin.

    Parameters
    ----------
    rf
        The finger's generator.
    anat
        The finger's anatomy (mark count, extent).
    frame
        The patch grid.
    sc
        Finger scale.

    Returns
    -------
    list of (profile, kind)
        ``(Hp, Wp, 1)`` Gaussian profile and ``"freckle"`` or ``"red_mark"`` (a palette key).
    """
    hw, X, Y = anat.hw, frame.X, frame.Y
    marks = []
    for _ in range(anat.n_marks):
        c0 = np.array([rf.uniform(-0.9 * hw, 0.9 * hw), rf.uniform(anat.y_tip + 0.3 * hw, anat.y_end + 0.5 * hw)])
        r0 = rf.uniform(1.5, 4.0) * sc + 0.6
        g = np.exp(-0.5 * ((X - c0[0]) ** 2 + (Y - c0[1]) ** 2) / r0 ** 2)[..., None]
        marks.append((g, "freckle" if rf.random() < 0.6 else "red_mark"))
    return marks


def _nail_look(rf: np.random.Generator, anat: _Anatomy, frame: _Frame, masks: _Masks, shading: _Shading,
               skin: _Skin, sc: float) -> _NailLook:
    """The nail's longitudinal ridges, onychodermal band, free-margin texture, gloss and sheen.

    Parameters
    ----------
    rf
        The finger's generator (the ridges).
    anat
        The finger's anatomy.
    frame
        The patch grid.
    masks
        Nail-bed coverage.
    shading
        The dome's normal.
    skin
        The textures the nail bed shares with the skin.
    sc
        Finger scale.

    Returns
    -------
    _NailLook
    """
    a_n, b_d, b_p, L_n = anat.a_n, anat.b_d, anat.b_p, anat.L_n
    X, Y = frame.X, frame.Y
    ridges = _smooth_noise(rf, frame.shape, (0.7 * sc + 0.3, 25 * sc + 2))
    bed_var = 1.0 + 0.018 * ridges + 0.015 * skin.tex_mid + 0.015 * skin.tex_low
    ln_ = np.where(Y < 0, -Y / b_d, -Y / b_p)    # -1 cuticle .. +1 onychodermal band
    # onychodermal band: a narrow amber-grey line where the bed ends under the free margin;
    # it marks the distal nail contour even when pressing whitens the bed next to it
    d_nail_in = cv2.distanceTransform((masks.a_nail > 0.5).astype(np.uint8), cv2.DIST_L2, 5).astype(np.float32)
    ody = np.exp(-np.maximum(d_nail_in - 0.5, 0) / (1.8 * sc + 0.6)) * _smoothstep(-0.2 * b_d, -0.6 * b_d, Y)
    fmv = 1.0 + 0.015 * skin.tex_fine + 0.012 * ridges
    gloss = 1.0 + 0.05 * np.exp(-0.5 * ((X / (0.5 * a_n)) ** 2 + ((Y + 0.1 * L_n) / (0.6 * L_n)) ** 2))
    nail_shade = (0.55 + 0.45 * shading.nz ** 0.5) * gloss * (1.0 - 0.12 * np.clip(np.abs(X) / a_n, 0, 1) ** 4)  # plate curves into the folds
    # the curved plate reflects the LED box as a soft sheen (the LED's colour) along its lateral thirds
    sheen = (0.035 * np.exp(-0.5 * ((np.abs(X) - 0.62 * a_n) / (0.16 * a_n)) ** 2)
             * _smoothstep(-b_d * 1.05, -0.3 * b_d, Y) * (1 - _smoothstep(0.3 * b_p, b_p, Y)))
    return _NailLook(bed_var, ln_, ody, fmv, nail_shade, sheen)


def _hangnail(rf: np.random.Generator, anat: _Anatomy, frame: _Frame, masks: _Masks,
              sc: float) -> _Hangnail | None:
    """A hangnail beside the nail if the anatomy has one (no draws otherwise).

    Parameters
    ----------
    rf
        The finger's generator.
    anat
        The finger's anatomy.
    frame
        The patch grid.
    masks
        Nail-bed coverage (the flap never lies on the nail).
    sc
        Finger scale.

    Returns
    -------
    _Hangnail or None
    """
    if not anat.hangnail:
        return None
    Hp, Wp = frame.shape
    origin, k2 = frame.origin, LINE_SUPERSAMPLE
    side = rf.choice([-1.0, 1.0])
    yh = rf.uniform(-0.1, 0.8) * anat.b_p
    xh = side * (anat.a_n + rf.uniform(1.5, 3.5) * sc)
    ang = side * rf.uniform(0.3, 0.8) + np.pi / 2
    ln = rf.uniform(8, 16) * sc
    d = np.array([np.cos(ang), np.sin(ang)]) * ln
    flap = np.zeros((Hp * k2, Wp * k2), np.uint8)
    pts = np.round((np.stack([[xh, yh], [xh + d[0], yh + d[1]]]) - origin + 0.5) * k2 * 16 - 8).astype(np.int32)
    cv2.polylines(flap, [pts], False, 255, max(1, int(round(2.2 * sc))), cv2.LINE_AA, shift=4)
    flap_f = cv2.resize(flap, (Wp, Hp), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    flap_f *= 1 - masks.a_nail                      # a torn skin sliver beside the nail, never on it
    shadow = np.roll(flap_f, int(round(1.5 * sc)) + 1, axis=0) * (1 - flap_f)
    return _Hangnail(flap_f, shadow)


def _compose(pal: dict, layers: _Layers) -> np.ndarray:
    """The rest reflectance (camera RGB) of the finger with the palette ``pal`` of one LED.

    Parameters
    ----------
    pal
        One LED's palette (:func:`_spectral_palette` or :func:`_fixed_palette`).
    layers
        The finger's drawn layers.

    Returns
    -------
    numpy.ndarray
        ``(Hp, Wp, 3)`` float32 in 0..1.
    """
    m, sh, sk, cr, nl, hn = layers.masks, layers.shading, layers.skin, layers.creases, layers.nail, layers.hangnail
    a_plate, a_nail, a_fm = m.a_plate, m.a_nail, m.a_fm
    f32 = lambda v: np.asarray(v, np.float32)  # noqa: E731
    skin = (f32(pal["skin"]) * sk.lum[..., None]) * (1 - sk.blotchiness * f32(pal["blotch"]))
    skin = skin * (1 - sk.pinkness) + f32(pal["tip"]) * sk.pinkness
    skin = skin * (1 - cr.knuckle * f32(pal["knuckle"]))
    skin = skin * (1 - 0.28 * cr.crease[..., None] * np.array([0.8, 1.0, 1.0], np.float32) + 0.07 * cr.ridge[..., None])
    for g, kind in layers.marks:
        skin = skin * (1 - 0.5 * g) + f32(pal["skin"] * pal[kind]) * 0.5 * g
    bed = f32(pal["bed"]) * nl.bed_var[..., None]
    bed = bed * (1 - 0.3 * nl.ody[..., None] * f32(pal["ody"]))
    bed = bed * (1 - m.a_lun[..., None]) + f32(pal["lunula"]) * m.a_lun[..., None]
    fm_col = f32(pal["margin"]) * nl.fmv[..., None]
    neutral = f32(pal["neutral"])
    skin_sh = skin * (sh.shade * sh.groove)[..., None] * (1 - sh.rim * f32(pal["rim"])) + sk.sheen[..., None] * neutral
    nail_col = bed * nl.shade[..., None] + nl.sheen[..., None] * neutral
    fm_c = fm_col * nl.shade[..., None] + nl.sheen[..., None] * neutral
    out = skin_sh * (1 - a_plate)[..., None] + nail_col * a_nail[..., None] + fm_c * a_fm[..., None]
    out = out + skin_sh * np.clip(a_plate - a_nail - a_fm, 0, 1)[..., None]  # plate beyond the finger
    if hn is not None:
        out = out * (1 - 0.25 * hn.shadow[..., None])
        out = out * (1 - hn.flap[..., None]) + np.clip(f32(pal["skin"] * pal["pale"]), 0, 1) * hn.flap[..., None]
    return np.clip(out, 0, 1).astype(np.float32)


def _rest_colours(P: SubjectParams, person: _Person, layers: _Layers, physio: Physiology) -> _Colours:
    """The rest colour from tissue optics per LED (or the fixed RGB palette), and the
    pulse's colour from the optics of a little more blood.

    Parameters
    ----------
    P
        Subject distribution (``spectral_colour``, the optics).
    person
        Skin tone, blood, colour cast.
    layers
        The finger's drawn layers (free-margin brightness in ``layers.skin``).
    physio
        The person's physiology (its pulse colour replaced if spectral).

    Returns
    -------
    _Colours
    """
    melanin, blood, hue, fm_gain = person.melanin, person.blood, person.hue, layers.skin.fm_gain
    if P.spectral_colour:
        palettes = {led: _spectral_palette(P.optics, led, melanin, blood, hue, fm_gain) for led in LEDS}
        base_led = {led: _compose(pal, layers) for led, pal in palettes.items()}
        base = base_led["white"]
    else:
        palettes = {"white": _fixed_palette(melanin, blood, hue, fm_gain)}
        base, base_led = _compose(palettes["white"], layers), None
    pulse_led = None
    if P.spectral_colour:
        pulse_led = {led: _pulse_weights(P.optics, led, blood) for led in LEDS}
        physio = replace(physio, pulse_rgb=pulse_led["white"])
    return _Colours(base, base_led, pulse_led, physio)


def _perfused(P: SubjectParams, masks: _Masks) -> _Perfused:
    """Where blood is, for pulse, vasomotion and the contact's blanching.

    Parameters
    ----------
    P
        Subject distribution (the lunula's and the skin's perfusion fractions).
    masks
        Coverages.

    Returns
    -------
    _Perfused
        The nail bed (less under the lunula) and the skin; the free margin and anything
        beyond the finger carry no blood.
    """
    perf_nail = masks.a_nail * (1 - (1 - P.lunula_perfusion_frac) * masks.a_lun / 0.85)
    perf_skin = P.skin_perfusion_frac * masks.a_f * np.clip(1 - masks.a_plate, 0, 1)
    return _Perfused(perf_nail, perf_skin)


def _glare(rf: np.random.Generator, P: SubjectParams, anat: _Anatomy, frame: _Frame, masks: _Masks,
           ppm: float) -> np.ndarray:
    """The LED box mirrored in the curved nail plate (used if the camera adds glare).

    Parameters
    ----------
    rf
        The finger's generator (the plate's two radii of curvature; drawn whether or not
        glare is rendered, so switching it leaves the other draws alone).
    P
        Subject distribution.
    anat
        The finger's anatomy.
    frame
        The patch grid.
    masks
        Plate coverage.
    ppm
        Patch px per mm.

    Returns
    -------
    numpy.ndarray
        ``(Hp, Wp)`` float32, relative to a white diffuser.
    """
    r_trans = rf.uniform(*P.nail_transverse_radius_frac_range) * 2 * anat.a_n / ppm     # mm
    r_long = rf.uniform(*P.nail_longitudinal_radius_mm_range)
    return (specular_highlight(frame.X / ppm, frame.Y / ppm, r_trans, r_long, P) * masks.a_plate).astype(np.float32)


def _drawn_map_specs(rf: np.random.Generator, P: SubjectParams, anat: _Anatomy, frame: _Frame, masks: _Masks,
                     nail: _NailLook) -> list[_MapSpec]:
    """The drawn colour-response regions after the result figures (figs 2.23, 2.24, 3.13, 4.4).

    Parameters
    ----------
    rf
        The finger's generator (cross-axis weights, the distal band's position), drawn in
        the order of the regions.
    P
        Subject distribution (response settings).
    anat
        The finger's anatomy.
    frame
        The patch grid.
    masks
        Coverages.
    nail
        Position along the nail and the onychodermal band.

    Returns
    -------
    list of _MapSpec
    """
    a_n, b_d, b_p, fm, gap, hw = anat.a_n, anat.b_d, anat.b_p, anat.fm, anat.gap, anat.hw
    X, Y, ln_, ody, a_lun = frame.X, frame.Y, nail.ln, nail.ody, masks.a_lun
    an = X / a_n
    nail_in = masks.a_nail
    skin_out = masks.a_f * (1 - masks.a_plate)
    bandwin = _smoothstep(-1.15, -0.9, ln_) * (1 - _smoothstep(1.0, 1.3, ln_))
    green_heavy = lambda r, g, b: np.array([r, g, b], np.float32)  # noqa: E731

    def cross(primary: int, w: float) -> np.ndarray:
        v = rf.normal(0.0, P.cross_weight_sd_per_N, 3)
        v[primary] = w
        return v
    nz_w, nz_b = -1.0 / P.nail_width_N, -P.nail_f50_N / P.nail_width_N
    sk_w, sk_b = -1.0 / P.skin_width_N, -P.skin_f50_N / P.skin_width_N
    shear = 1.0 / P.shear_width_N
    side_skin = skin_out * np.exp(-0.5 * ((np.abs(X) - a_n) / (0.12 * hw)) ** 2) * bandwin
    maps_spec = [
        # name, group, weights, bias, odd, shape, rgb
        ("z_nail_distal", 0, cross(2, nz_w), nz_b, False,
         nail_in * _gauss(ln_, 0.6 + rf.normal(0, 0.05), 0.2) * (1 - 0.35 * an ** 2) * (1 - ody), NAIL_DISTAL_RGB),
        ("z_nail_proximal", 0, cross(2, nz_w), nz_b, False,
         nail_in * _gauss(ln_, -0.55, 0.35) * (1 - a_lun), green_heavy(0.005, -0.07, -0.035)),
        ("z_skin_sides", 1, cross(2, sk_w), sk_b, False, side_skin, green_heavy(0.0, -0.07, -0.045)),
        ("z_skin_distal", 1, cross(2, sk_w), sk_b, False,
         skin_out * _smoothstep(-b_d - 0.3 * fm, -b_d - fm - 0.15 * gap, Y) * np.exp(-0.5 * (X / (0.75 * hw)) ** 2),
         SKIN_DISTAL_RGB),
        ("z_skin_proximal", 1, cross(2, sk_w), sk_b, False,
         skin_out * _gauss(Y, b_p + 0.3 * hw, 0.3 * hw) * np.exp(-0.5 * (X / (0.8 * hw)) ** 2),
         green_heavy(0.01, -0.05, -0.03)),
        ("x_asymmetric", 0, cross(0, shear), 0.0, True,
         nail_in * np.tanh(2.2 * an) * (0.6 + 0.4 * _gauss(ln_, 0.2, 0.7)) + 0.6 * side_skin * np.sign(X),
         green_heavy(0.02, 0.08, 0.05)),
        ("y_bands", 0, cross(1, shear), 0.0, True,
         nail_in * (_gauss(ln_, 0.72, 0.14) - 0.8 * _gauss(ln_, 0.05, 0.22)) * (1 - ody), green_heavy(0.02, 0.08, 0.05)),
    ]
    return [_MapSpec(*spec) for spec in maps_spec]


def _drawn_maps(rf: np.random.Generator, P: SubjectParams, person: _Person, masks: _Masks,
                specs: list[_MapSpec]) -> list[ColourMap]:
    """Each drawn region cropped to where it is non-zero and coloured, with its own gain.

    Parameters
    ----------
    rf
        The finger's generator (one gain per non-empty region, in order).
    P
        Subject distribution.
    person
        Skin tone, blood, the person's gain.
    masks
        Nail-bed coverage (which tissue's optics a region's blood change is seen through).
    specs
        :func:`_drawn_map_specs`.

    Returns
    -------
    list of ColourMap
    """
    melanin, blood = person.melanin, person.blood
    colour_maps = []
    for spec in specs:
        rgb, odd = spec.rgb, spec.odd
        shp = spec.shape.astype(np.float32)
        nzr = np.abs(shp) > 1e-3
        rr, cc = np.any(nzr, axis=1), np.any(nzr, axis=0)
        if not rr.any():
            continue
        r0, r1 = np.argmax(rr), len(rr) - np.argmax(rr[::-1])
        c0, c1 = np.argmax(cc), len(cc) - np.argmax(cc[::-1])
        sub, k_gain = shp[r0:r1, c0:c1], float(person.gain * np.exp(rf.normal(0.0, P.response_gain_sd)))
        if P.spectral_colour:
            # the region moves blood: β = its green amplitude / a full blanching's, the fraction
            # of the resting blood removed at full response (negative: pooled in); the camera
            # sees each tissue's optics of that change, nail bed under the plate, skin beside it
            beta = float(rgb[1]) / P.blanch_green_full * k_gain
            on_nail = masks.a_nail[r0:r1, c0:c1, None]
            rgb_led = {}
            for led in LEDS:
                d_nail, d_skin = _blood_secants(P.optics, led, melanin, blood, beta, odd)
                rgb_led[led] = (sub[..., None] * (on_nail * d_nail + (1 - on_nail) * d_skin)).astype(np.float32)
            m = rgb_led["white"]
            blood_map = np.clip(sub * beta, -1.0, 1.0)
        else:
            m = (sub[..., None] * (rgb * k_gain * (1 - 0.3 * melanin))[None, None, :]).astype(np.float32)
            rgb_led = None
            blood_map = np.clip(m[..., 1] / P.blanch_green_full, -1.0, 1.0)
        colour_maps.append(ColourMap(spec.name, spec.group, np.asarray(spec.weights, float), float(spec.bias), odd,
                                     slice(int(r0), int(r1)), slice(int(c0), int(c1)), m,
                                     blood=blood_map.astype(np.float32), rgb_led=rgb_led))
    return colour_maps


def _contact_blanching(P: SubjectParams, person_ss: np.random.SeedSequence, person: _Person, anat: _Anatomy,
                       frame: _Frame, masks: _Masks, perfused: _Perfused,
                       ppm: float) -> tuple[ContactParams, list[ColourMap]]:
    """This person's pad (stream 8 of the person's seed) and the colour maps of its contact.

    Parameters
    ----------
    P
        Subject distribution (nominal pad, spread between people).
    person_ss
        The person's seed sequence.
    person
        Skin tone and blood.
    anat
        The finger's anatomy.
    frame
        The patch grid.
    masks
        Nail-bed coverage.
    perfused
        Where blood is.
    ppm
        Patch px per mm.

    Returns
    -------
    contact, maps
        The drawn pad and the maps that take the drawn maps' place.
    """
    tissue_blood = perfused.nail + perfused.skin / max(P.skin_perfusion_frac, 1e-6)
    # a stream of its own, so the pad leaves the person's other draws unchanged
    rc = _person_stream(person_ss, 8)
    contact = draw_contact(rc, P.contact, P.contact_spread, anat.width_mm)
    maps = _contact_maps(P, contact, frame.X, frame.Y, ppm, anat.y_tip, anat.y_end, anat.hw, masks.a_nail,
                         tissue_blood, person.melanin, person.blood)
    return contact, maps


def _displacement_fields(anat: _Anatomy, frame: _Frame) -> np.ndarray:
    """The three displacement fields per unit of ``cx, cy, cz`` (fig 3.11; distal flattening under Fz).

    Parameters
    ----------
    anat
        The finger's anatomy.
    frame
        The patch grid.

    Returns
    -------
    numpy.ndarray
        ``(3, Hp, Wp, 2)`` float32: the nail and bone moving sideways and distally relative to
        the finger edges, and the distal finger widening and lengthening.
    """
    a_n, b_d, b_p, fm, gap, hw, y_tip = anat.a_n, anat.b_d, anat.b_p, anat.fm, anat.gap, anat.hw, anat.y_tip
    X, Y = frame.X, frame.Y
    Hp, Wp = frame.shape
    Sx = 1.0 - _smoothstep(a_n * 1.05, hw * 0.97, np.abs(X))
    Sy = _smoothstep(y_tip, -b_d - fm - 0.1 * (gap - fm), Y) * (1.0 - _smoothstep(b_p + 0.1 * hw, b_p + 1.0 * hw, Y))
    Wn = (Sx * Sy).astype(np.float32)
    Tz = 1.0 - _smoothstep(-0.3 * b_d, b_p + 0.6 * hw, Y)
    disp = np.zeros((3, Hp, Wp, 2), np.float32)
    disp[0, ..., 0] = Wn                         # +x per unit cx
    disp[1, ..., 1] = -Wn                        # distal (−y) per unit cy
    disp[2, ..., 0] = np.sign(X) * _smoothstep(a_n * 0.9, hw, np.abs(X)) * Tz
    disp[2, ..., 1] = -0.6 * (1.0 - _smoothstep(y_tip, -b_d - fm, Y)) * np.exp(-0.5 * (X / hw) ** 2)
    return disp


def _draw_nail_motion(rf: np.random.Generator, P: SubjectParams, sc: float) -> tuple[np.ndarray, float]:
    """How far the nail moves per N and the distal finger widens at 6 N (fig 3.11).

    Parameters
    ----------
    rf
        The finger's generator.
    P
        Subject distribution.
    sc
        Finger scale.

    Returns
    -------
    shift, widen
        ``(2,)`` lateral and longitudinal nail shift, px per N, and the widening of each
        side, px; floored, as a normal draw could otherwise give a nail that stays put or
        moves against the load.
    """
    shift = np.array([max(0.2, rf.normal(*P.shift_x_px_per_N_mean_sd)),
                      max(0.2, rf.normal(*P.shift_y_px_per_N_mean_sd))]) * sc
    widen = max(0.5, rf.normal(*P.widen_px_at_6N_mean_sd)) * sc
    return shift, widen


def _draw_restraint(rf: np.random.Generator, anat: _Anatomy, sc: float) -> dict:
    """The visible restraint: cradle walls beside the proximal finger and a strap across it.

    Parameters
    ----------
    rf
        The finger's generator.
    anat
        The finger's anatomy.
    sc
        Finger scale.

    Returns
    -------
    dict
        Geometry (canonical px, aligned with the reference finger) and grey level, and the
        seed of the static textures of restraint and background (``camera._restraint_layer``).
    """
    hw, b_p, y_end = anat.hw, anat.b_p, anat.y_end
    return {
        "wall_gap_px": float(rf.uniform(18, 40) * sc),
        "wall_width_px": float(rf.uniform(60, 90) * sc),
        "wall_start_y": float(b_p + rf.uniform(0.2, 0.6) * hw),
        "strap_y": float(y_end + rf.uniform(0.35, 0.6) * hw),
        "strap_h": float(rf.uniform(45, 70) * sc),
        "grey": float(rf.uniform(0.10, 0.16)),
        "half_width_px": float(hw),
        "texture_seed": int(rf.integers(2 ** 31)),   # static textures of restraint/background
    }


def _anatomy_info(anat: _Anatomy, person: _Person, contact: ContactParams | None) -> dict:
    """The drawn anatomy for reports (``Subject.info``).

    Parameters
    ----------
    anat
        The finger's anatomy.
    person
        Skin tone.
    contact
        The pad, with contact blanching (None otherwise).

    Returns
    -------
    dict
    """
    info = dict(finger_width_mm=float(anat.width_mm), nail_width_px=float(2 * anat.a_n),
                nail_length_px=float(anat.L_n), free_margin_px=float(anat.fm), lunula=bool(anat.lunula),
                melanin=float(person.melanin), hangnail=bool(anat.hangnail), n_wrinkles=anat.n_wrinkles,
                n_marks=anat.n_marks, squareness=float(anat.p_side), tip_y=float(anat.y_tip),
                nail_half_lengths=(float(anat.b_d), float(anat.b_p)), finger_half_width_px=float(anat.hw))
    if contact is not None:
        info["contact"] = asdict(contact)
    return info


# ----------------------------------------------------------------------------- builder

def make_subject(seed: int | np.random.SeedSequence, finger: str,
                 params: SubjectParams | None = None,
                 camera: "CameraParams | None" = None) -> Subject:
    """Draw one subject's finger model.

    Parameters
    ----------
    seed :
        Integer or ``SeedSequence``; the same seed with ``finger`` index or thumb is the
        same person (shared skin tone, nail colour, proportions).
    finger :
        ``"index"`` or ``"thumb"``.
    params :
        Distribution of subjects; :class:`SubjectParams` defaults if ``None``.
    camera :
        Frame size and finger scale the maps are built for (``CameraParams()`` if None).
        Render with a camera of the same frame size and finger scale; AOI, noise, blur,
        bit depth and glare may differ.
    """
    from fingernail.acquisition.sim.camera import CameraParams

    if finger not in FINGERS:
        raise ValueError(f"finger must be one of {FINGERS}, got {finger!r}")
    P = params or SubjectParams()
    if P.blanching not in ("drawn", "contact"):
        raise ValueError(f"blanching must be 'drawn' or 'contact', got {P.blanching!r}")
    cam = camera or CameraParams()
    person_ss, finger_ss, entropy, key = _seed_sequences(seed, finger)
    rp = np.random.default_rng(person_ss)   # person-level draws
    rf = np.random.default_rng(finger_ss)   # finger-level draws: the calls below keep their order
    ppm = PX_PER_MM_PAPER * cam.finger_scale
    sc = cam.finger_scale

    person = _draw_person(rp, P)
    nuisance = _draw_nuisance(person_ss, P)
    anat = _draw_anatomy(rf, P, person, finger == "thumb", ppm)
    frame = _reference_frame(rf, P, anat, cam, finger == "thumb")
    masks = _outlines(rf, anat, frame, sc)
    shading = _shading(anat, frame, masks, sc)
    # textures and marks (drawn once; the colours are per LED)
    skin = _skin_textures(rf, anat, frame, shading, sc)
    creases = _creases(rf, anat, frame, masks, sc)
    marks = _marks(rf, anat, frame, sc)
    nail = _nail_look(rf, anat, frame, masks, shading, skin, sc)
    hangnail = _hangnail(rf, anat, frame, masks, sc)
    colours = _rest_colours(P, person, _Layers(masks, shading, skin, creases, marks, nail, hangnail), nuisance.physio)
    perfused = _perfused(P, masks)
    glare = _glare(rf, P, anat, frame, masks, ppm)
    # the drawn maps are drawn even for contact blanching, which keeps every later draw the same
    colour_maps = _drawn_maps(rf, P, person, masks, _drawn_map_specs(rf, P, anat, frame, masks, nail))
    contact = None
    if P.blanching == "contact":
        contact, colour_maps = _contact_blanching(P, person_ss, person, anat, frame, masks, perfused, ppm)
    disp = _displacement_fields(anat, frame)
    shift, widen = _draw_nail_motion(rf, P, sc)
    restraint = _draw_restraint(rf, anat, sc)

    return Subject(
        seed_entropy=int(entropy), seed_key=key, finger=finger, params=P,
        frame_size=frame.size, finger_scale=float(cam.finger_scale), px_per_mm=float(ppm), origin=frame.origin,
        alpha=masks.a_f.astype(np.float32), base=colours.base, glare=glare, colour_maps=colour_maps, disp=disp,
        shift_px_per_N=shift, widen_px_at_6N=float(widen),
        finger_contour=_resample_open(masks.finger_open, N_FINGER_POINTS) - frame.origin,
        nail_contour=_resample_closed(masks.nail_poly, N_NAIL_POINTS) - frame.origin,
        ref_centre_xy=frame.centre, ref_angle_rad=float(frame.angle),
        tau_s=np.array([person.tau_nail, person.tau_skin]), restraint=restraint,
        info=_anatomy_info(anat, person, contact), physio=colours.physio,
        perfused=np.dstack([perfused.nail, perfused.skin]).astype(np.float32),
        slow_tau_s=nuisance.slow_tau_s, slow_weight=nuisance.slow_weight, base_led=colours.base_led,
        pulse_rgb_led=colours.pulse_led)
