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
    # session-long drift (issue 15): in a 22–24 °C lab the resting fingertip cools over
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
    # --- blanching (issue 15): drawn maps, or the pad's contact mechanics (mechanics.py) ---
    blanching: str = "contact"           # the blood follows the pad's pressure on the plate; "drawn": maps after the result figures
    # (with "contact" the drawn maps' response settings and cross-axis weights above do not apply)
    contact: ContactParams = field(default_factory=ContactParams)          # the nominal pad
    contact_spread: ContactSpread = field(default_factory=ContactSpread)   # how people's pads differ
    # --- colour (issue 15): tissue optics (optics.py) or the fixed RGB palette -------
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
    ref_centre_xy: np.ndarray        # frame px of the nail centre at Pose()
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
    rp = np.random.default_rng(person_ss)   # person-level draws (fixed order!)
    rf = np.random.default_rng(finger_ss)   # finger-level draws
    ppm = PX_PER_MM_PAPER * cam.finger_scale
    sc = cam.finger_scale
    thumb = finger == "thumb"

    # --- person-level draws ---------------------------------------------------------
    width_index_mm = rp.normal(*P.finger_width_mm_mean_sd)
    thumb_ratio = rp.normal(*P.thumb_width_ratio_mean_sd)
    melanin = rp.uniform(*P.melanin_range)
    blood = rp.uniform(*P.blood_range)
    nail_frac_person = rp.normal(*P.nail_width_frac_mean_sd)
    tau_nail = rp.uniform(*P.tau_s_range)
    tau_skin = float(np.clip(tau_nail * rp.uniform(1.0, 1.4), *P.tau_s_range))
    hue = rp.normal(0.0, 1.0, 3)                  # small individual colour cast
    gain_person = np.exp(rp.normal(0.0, P.response_gain_sd * 0.6))

    # physiology from its own stream of the person's seed: anatomy draws are unchanged
    rph = _person_stream(person_ss, 7)
    physio = draw_physiology(rph, P)
    slow_tau = rph.uniform(*P.slow_tau_s_range)
    slow_tau = np.array([slow_tau, slow_tau * rph.uniform(0.8, 1.25)])
    slow_w = rph.uniform(*P.slow_weight_range, 2) * float(P.slow_pooling)

    # --- finger-level anatomy -------------------------------------------------------
    width_mm = width_index_mm * (thumb_ratio if thumb else 1.0) * np.exp(rf.normal(0, 0.02))
    hw = 0.5 * width_mm * ppm                    # finger half-width, px
    taper = rf.uniform(*P.finger_taper_range)
    nail_frac = float(np.clip(nail_frac_person + rf.normal(0, 0.015), 0.52, 0.78))
    a_n = nail_frac * hw                          # nail half-width
    aspect = rf.normal(*(P.nail_aspect_thumb_mean_sd if thumb else P.nail_aspect_index_mean_sd))
    L_n = float(np.clip(aspect, 0.65, 1.45)) * 2 * a_n   # nail-bed length (cuticle -> band)
    p_side = rf.uniform(*P.nail_squareness_range)
    p_dist = rf.uniform(1.8, 2.6)                 # onychodermal band is a flatter arc
    b_d = 0.5 * L_n * rf.uniform(0.85, 1.0)
    b_p = L_n - b_d
    gap = rf.uniform(*P.tip_gap_mm_range) * ppm   # band -> fingertip outline
    fm = min(rf.uniform(*P.free_margin_mm_range) * ppm, gap - 0.8 * ppm)
    r_tip = hw * rf.uniform(0.85, 1.15)
    p_tip = rf.uniform(2.0, 2.7)
    lunula = rf.random() < (P.lunula_prob_thumb if thumb else P.lunula_prob_index)
    lunula_h = rf.uniform(*P.lunula_frac_range) * L_n
    n_wr = int(rf.integers(P.n_wrinkles_range[0], P.n_wrinkles_range[1] + 1))
    hangnail = rf.random() < P.hangnail_prob
    n_marks = int(rf.poisson(P.n_marks_mean))
    y_tip = -(b_d + gap)                          # canonical y of the fingertip on the axis
    y_cap = y_tip + r_tip                         # where the straight sides begin
    y_end = b_p + rf.uniform(0.9, 1.3) * hw       # proximal end of the truth finger contour

    # --- reference placement (frame px) ---------------------------------------------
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
    shape = (Hp, Wp)
    ys = np.arange(Hp, dtype=np.float32) + np.float32(origin[1])
    xs = np.arange(Wp, dtype=np.float32) + np.float32(origin[0])
    X, Y = np.meshgrid(xs, ys)

    # --- outlines (canonical coords) ------------------------------------------------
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
    ys_long = np.linspace(y_end, y_max + margin, 50)[1:]
    mask_poly = np.vstack([np.column_stack([-half_width(ys_long[::-1]), ys_long[::-1]]), finger_open,
                           np.column_stack([half_width(ys_long), ys_long])])
    nail_poly = _superellipse(a_n, b_d, b_p, p_dist, p_side)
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
    to_px = lambda p: p - origin  # canonical -> patch px
    a_f = _coverage([to_px(mask_poly)], shape)
    # the lateral folds overlap the plate a little: soft but symmetric edge (the 50 % level stays on the contour)
    a_nail = cv2.GaussianBlur(_coverage([to_px(nail_poly)], shape), (0, 0), 0.45 * sc + 0.25)
    a_plate = np.maximum(_coverage([to_px(plate_poly)], shape), a_nail)
    # where the crescent is thin it is translucent: the skin beneath shows through
    thin = np.clip(fm * np.clip(1.0 - (X / a_n) ** 4, 0, 1) ** e_thick / (5.0 * sc + 1.0), 0, 1)
    a_fm = np.clip(a_plate - a_nail, 0, 1) * a_f * thin
    if lunula:
        lun = _superellipse(a_n * rf.uniform(0.6, 0.8), lunula_h, lunula_h, 2.0, 2.0)
        lun[:, 1] += b_p
        a_lun = 0.85 * cv2.GaussianBlur(_coverage([to_px(lun)], shape), (0, 0), 3.0 * sc + 0.5) * a_nail
    else:
        a_lun = np.zeros(shape, np.float32)

    # --- shading: a cylinder/dome lit from above-behind -----------------------------
    inside = (a_f > 0.5).astype(np.uint8)
    d_in = cv2.distanceTransform(inside, cv2.DIST_L2, 5).astype(np.float32)
    R = hw
    nz = np.sqrt(np.clip(d_in * (2 * R - d_in), 0, None)) / R
    nz = np.clip(nz, 0, 1)
    shade = 0.42 + 0.58 * nz ** 0.7
    shade *= (1.0 + 0.05 * np.clip(Y / (3 * hw), -1, 1)).astype(np.float32)  # LED behind: brighter proximally
    nail_plate_d = cv2.distanceTransform((a_plate < 0.5).astype(np.uint8), cv2.DIST_L2, 5).astype(np.float32)
    groove = 1.0 - 0.30 * np.exp(-nail_plate_d / (2.2 * sc + 0.8))    # shadow in the nail folds

    # --- textures and marks (drawn once; the colours below are per LED) -------------
    fm_gain = rf.uniform(0.88, 1.0)
    tex_fine = _smooth_noise(rf, shape, 0.8 * sc + 0.3)
    tex_mid = _smooth_noise(rf, shape, 3.0 * sc + 0.5)
    tex_low = _smooth_noise(rf, shape, 14.0 * sc + 1.0)
    pores = (rf.random(shape) < 0.004).astype(np.float32)
    pores = cv2.GaussianBlur(pores, (0, 0), 0.9 * sc + 0.4) * 6.0
    lum_skin = 1.0 + 0.025 * tex_fine + 0.03 * tex_mid + 0.04 * tex_low - 0.15 * np.clip(pores, 0, 1)
    blotchiness = 0.07 * np.clip(tex_low, 0, None)[..., None]       # patches with more blood
    near_nail = np.exp(-nail_plate_d / (0.15 * hw))[..., None]
    tipness = _smoothstep(-b_d + 0.02 * hw, y_tip, Y)[..., None]
    pinkness = 0.6 * near_nail + 0.5 * tipness * (1 - near_nail)     # periungual skin and tip

    # wrinkles: creases over the distal joint and fine cross-hatching (drawn 2× and blurred)
    k2 = 2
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
    for i in range(n_hatch):  # fine skin lines, mostly away from the nail
        c0 = np.array([rf.uniform(-hw, hw), rf.uniform(y_tip + 0.2 * hw, y_max)])
        ang = rf.choice([0.6, -0.6, 0.05]) + rf.normal(0, 0.25)
        ln = rf.uniform(6, 22) * sc
        d = np.array([np.cos(ang), np.sin(ang)]) * ln / 2
        pts = np.round((np.stack([c0 - d, c0 + d]) - origin + 0.5) * k2 * 16 - 8).astype(np.int32)
        cv2.polylines(crease, [pts], False, int(rf.uniform(30, 90)), 1, cv2.LINE_AA, shift=4)
    crease_f = cv2.resize(crease, (Wp, Hp), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    crease_f = cv2.GaussianBlur(crease_f, (0, 0), 0.6 * sc + 0.3) * (1 - a_plate)
    crease_f *= np.clip(0.65 + 0.35 * _smooth_noise(rf, shape, 6.0 * sc + 1.0), 0.2, 1.2)  # depth varies along a line
    knuckle = _gauss(Y, y_joint, 0.35 * hw)[..., None]
    # a crease is a dark fold with a lit ridge on its distal side (light from above-behind)
    ridge = np.roll(crease_f, -max(1, int(round(1.5 * sc))), axis=0) * (1 - crease_f)

    # marks: freckles (melanin) / small red scars (blood)
    marks = []
    for i in range(n_marks):
        c0 = np.array([rf.uniform(-0.9 * hw, 0.9 * hw), rf.uniform(y_tip + 0.3 * hw, y_end + 0.5 * hw)])
        r0 = rf.uniform(1.5, 4.0) * sc + 0.6
        g = np.exp(-0.5 * ((X - c0[0]) ** 2 + (Y - c0[1]) ** 2) / r0 ** 2)[..., None]
        marks.append((g, "freckle" if rf.random() < 0.6 else "red_mark"))

    # nail: longitudinal ridges, onychodermal band, free margin, gloss
    ridges = _smooth_noise(rf, shape, (0.7 * sc + 0.3, 25 * sc + 2))
    bed_var = 1.0 + 0.018 * ridges + 0.015 * tex_mid + 0.015 * tex_low
    ln_ = np.where(Y < 0, -Y / b_d, -Y / b_p)    # -1 cuticle .. +1 onychodermal band
    # onychodermal band: a narrow amber-grey line where the bed ends under the free margin;
    # it marks the distal nail contour even when pressing whitens the bed next to it
    d_nail_in = cv2.distanceTransform((a_nail > 0.5).astype(np.uint8), cv2.DIST_L2, 5).astype(np.float32)
    ody = np.exp(-np.maximum(d_nail_in - 0.5, 0) / (1.8 * sc + 0.6)) * _smoothstep(-0.2 * b_d, -0.6 * b_d, Y)
    fmv = 1.0 + 0.015 * tex_fine + 0.012 * ridges
    gloss = 1.0 + 0.05 * np.exp(-0.5 * ((X / (0.5 * a_n)) ** 2 + ((Y + 0.1 * L_n) / (0.6 * L_n)) ** 2))
    nail_shade = (0.55 + 0.45 * nz ** 0.5) * gloss * (1.0 - 0.12 * np.clip(np.abs(X) / a_n, 0, 1) ** 4)  # plate curves into the folds
    # the curved plate reflects the LED box as a soft sheen (the LED's colour) along its lateral thirds
    sheen = (0.035 * np.exp(-0.5 * ((np.abs(X) - 0.62 * a_n) / (0.16 * a_n)) ** 2)
             * _smoothstep(-b_d * 1.05, -0.3 * b_d, Y) * (1 - _smoothstep(0.3 * b_p, b_p, Y)))
    # subsurface scattering: towards the silhouette the light has travelled through more
    # blood-filled tissue, so the rim is redder as well as darker
    rim = (1.0 - nz)[..., None]
    # soft sheen of the LED box on the dorsal skin ridge (mildly oily skin), patchy
    skin_sheen = (0.035 * np.exp(-0.5 * ((X - 0.1 * hw) / (0.3 * hw)) ** 2)
                  * np.clip(0.6 + 0.5 * tex_low, 0, 1.2) * (1 - near_nail[..., 0]))

    flap_f = shadow = None
    if hangnail:
        side = rf.choice([-1.0, 1.0])
        yh = rf.uniform(-0.1, 0.8) * b_p
        xh = side * (a_n + rf.uniform(1.5, 3.5) * sc)
        ang = side * rf.uniform(0.3, 0.8) + np.pi / 2
        ln = rf.uniform(8, 16) * sc
        d = np.array([np.cos(ang), np.sin(ang)]) * ln
        flap = np.zeros((Hp * k2, Wp * k2), np.uint8)
        pts = np.round((np.stack([[xh, yh], [xh + d[0], yh + d[1]]]) - origin + 0.5) * k2 * 16 - 8).astype(np.int32)
        cv2.polylines(flap, [pts], False, 255, max(1, int(round(2.2 * sc))), cv2.LINE_AA, shift=4)
        flap_f = cv2.resize(flap, (Wp, Hp), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
        flap_f *= 1 - a_nail                      # a torn skin sliver beside the nail, never on it
        shadow = np.roll(flap_f, int(round(1.5 * sc)) + 1, axis=0) * (1 - flap_f)

    def compose(pal: dict) -> np.ndarray:
        """The rest reflectance (camera RGB) of the finger with the palette ``pal`` of one LED."""
        f32 = lambda v: np.asarray(v, np.float32)  # noqa: E731
        skin = (f32(pal["skin"]) * lum_skin[..., None]) * (1 - blotchiness * f32(pal["blotch"]))
        skin = skin * (1 - pinkness) + f32(pal["tip"]) * pinkness
        skin = skin * (1 - knuckle * f32(pal["knuckle"]))
        skin = skin * (1 - 0.28 * crease_f[..., None] * np.array([0.8, 1.0, 1.0], np.float32) + 0.07 * ridge[..., None])
        for g, kind in marks:
            skin = skin * (1 - 0.5 * g) + f32(pal["skin"] * pal[kind]) * 0.5 * g
        bed = f32(pal["bed"]) * bed_var[..., None]
        bed = bed * (1 - 0.3 * ody[..., None] * f32(pal["ody"]))
        bed = bed * (1 - a_lun[..., None]) + f32(pal["lunula"]) * a_lun[..., None]
        fm_col = f32(pal["margin"]) * fmv[..., None]
        neutral = f32(pal["neutral"])
        skin_sh = skin * (shade * groove)[..., None] * (1 - rim * f32(pal["rim"])) + skin_sheen[..., None] * neutral
        nail_col = bed * nail_shade[..., None] + sheen[..., None] * neutral
        fm_c = fm_col * nail_shade[..., None] + sheen[..., None] * neutral
        out = skin_sh * (1 - a_plate)[..., None] + nail_col * a_nail[..., None] + fm_c * a_fm[..., None]
        out = out + skin_sh * np.clip(a_plate - a_nail - a_fm, 0, 1)[..., None]  # plate beyond the finger
        if flap_f is not None:
            out = out * (1 - 0.25 * shadow[..., None])
            out = out * (1 - flap_f[..., None]) + np.clip(f32(pal["skin"] * pal["pale"]), 0, 1) * flap_f[..., None]
        return np.clip(out, 0, 1).astype(np.float32)

    # --- colours: from tissue optics per LED, or the fixed RGB palette ---------------
    if P.spectral_colour:
        palettes = {led: _spectral_palette(P.optics, led, melanin, blood, hue, fm_gain) for led in LEDS}
        base_led = {led: compose(pal) for led, pal in palettes.items()}
        base = base_led["white"]
    else:
        palettes = {"white": _fixed_palette(melanin, blood, hue, fm_gain)}
        base, base_led = compose(palettes["white"]), None
    # perfused fraction for pulse and vasomotion: nail bed (less under the lunula), skin; the
    # free margin and anything beyond the finger carry no blood
    perf_nail = a_nail * (1 - (1 - P.lunula_perfusion_frac) * a_lun / 0.85)
    perf_skin = P.skin_perfusion_frac * a_f * np.clip(1 - a_plate, 0, 1)
    perfused = np.dstack([perf_nail, perf_skin]).astype(np.float32)
    pulse_led = None
    if P.spectral_colour:   # the pulse's colour follows from the optics of a little more blood
        pulse_led = {led: _pulse_weights(P.optics, led, blood) for led in LEDS}
        physio = replace(physio, pulse_rgb=pulse_led["white"])

    # --- glare (optional): the LED box mirrored in the curved nail plate ---------------
    r_trans = rf.uniform(*P.nail_transverse_radius_frac_range) * 2 * a_n / ppm     # mm
    r_long = rf.uniform(*P.nail_longitudinal_radius_mm_range)
    glare = (specular_highlight(X / ppm, Y / ppm, r_trans, r_long, P) * a_plate).astype(np.float32)

    # --- colour response maps (figs 2.23, 2.24, 3.13, 4.4) ---------------------------
    an = X / a_n
    nail_in = a_nail
    skin_out = a_f * (1 - a_plate)
    bandwin = _smoothstep(-1.15, -0.9, ln_) * (1 - _smoothstep(1.0, 1.3, ln_))
    green_heavy = lambda r, g, b: np.array([r, g, b], np.float32)
    def gain():
        return float(gain_person * np.exp(rf.normal(0.0, P.response_gain_sd)))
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
    colour_maps = []
    for name, grp, w, b, odd, shp, rgb in maps_spec:
        shp = shp.astype(np.float32)
        nzr = np.abs(shp) > 1e-3
        rr, cc = np.any(nzr, axis=1), np.any(nzr, axis=0)
        if not rr.any():
            continue
        r0, r1 = np.argmax(rr), len(rr) - np.argmax(rr[::-1])
        c0, c1 = np.argmax(cc), len(cc) - np.argmax(cc[::-1])
        sub, k_gain = shp[r0:r1, c0:c1], gain()
        if P.spectral_colour:
            # the region moves blood: β = its green amplitude / a full blanching's, the fraction
            # of the resting blood removed at full response (negative: pooled in); the camera
            # sees each tissue's optics of that change, nail bed under the plate, skin beside it
            beta = float(rgb[1]) / P.blanch_green_full * k_gain
            on_nail = a_nail[r0:r1, c0:c1, None]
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
        colour_maps.append(ColourMap(name, grp, np.asarray(w, float), float(b), odd,
                                     slice(int(r0), int(r1)), slice(int(c0), int(c1)), m,
                                     blood=blood_map.astype(np.float32), rgb_led=rgb_led))
    if P.blanching == "contact":
        # the drawn maps' draws above keep every later draw the same; their maps give way to
        # the field of the pad's contact (mechanics.py)
        tissue_blood = perf_nail + perf_skin / max(P.skin_perfusion_frac, 1e-6)
        # this person's pad, from a stream of the person's seed of its own (other draws unchanged)
        rc = _person_stream(person_ss, 8)
        contact = draw_contact(rc, P.contact, P.contact_spread, width_mm)
        colour_maps = _contact_maps(P, contact, X, Y, ppm, y_tip, y_end, hw, a_nail, tissue_blood, melanin, blood)

    # --- displacement fields (fig 3.11; distal flattening under Fz) -----------------
    Sx = 1.0 - _smoothstep(a_n * 1.05, hw * 0.97, np.abs(X))
    Sy = _smoothstep(y_tip, -b_d - fm - 0.1 * (gap - fm), Y) * (1.0 - _smoothstep(b_p + 0.1 * hw, b_p + 1.0 * hw, Y))
    Wn = (Sx * Sy).astype(np.float32)
    Tz = 1.0 - _smoothstep(-0.3 * b_d, b_p + 0.6 * hw, Y)
    disp = np.zeros((3, Hp, Wp, 2), np.float32)
    disp[0, ..., 0] = Wn                         # +x per unit cx
    disp[1, ..., 1] = -Wn                        # distal (−y) per unit cy
    disp[2, ..., 0] = np.sign(X) * _smoothstep(a_n * 0.9, hw, np.abs(X)) * Tz
    disp[2, ..., 1] = -0.6 * (1.0 - _smoothstep(y_tip, -b_d - fm, Y)) * np.exp(-0.5 * (X / hw) ** 2)

    shift = np.array([max(0.2, rf.normal(*P.shift_x_px_per_N_mean_sd)),
                      max(0.2, rf.normal(*P.shift_y_px_per_N_mean_sd))]) * sc
    widen = max(0.5, rf.normal(*P.widen_px_at_6N_mean_sd)) * sc

    # --- restraint: cradle walls beside the proximal finger and a strap across it ----
    restraint = {
        "wall_gap_px": float(rf.uniform(18, 40) * sc),
        "wall_width_px": float(rf.uniform(60, 90) * sc),
        "wall_start_y": float(b_p + rf.uniform(0.2, 0.6) * hw),
        "strap_y": float(y_end + rf.uniform(0.35, 0.6) * hw),
        "strap_h": float(rf.uniform(45, 70) * sc),
        "grey": float(rf.uniform(0.10, 0.16)),
        "half_width_px": float(hw),
        "texture_seed": int(rf.integers(2 ** 31)),   # static textures of restraint/background
    }

    finger_c = _resample_open(finger_open, N_FINGER_POINTS) - origin
    nail_c = _resample_closed(nail_poly, N_NAIL_POINTS) - origin
    info = dict(finger_width_mm=float(width_mm), nail_width_px=float(2 * a_n), nail_length_px=float(L_n),
                free_margin_px=float(fm), lunula=bool(lunula), melanin=float(melanin), hangnail=bool(hangnail),
                n_wrinkles=n_wr, n_marks=n_marks, squareness=float(p_side), tip_y=float(y_tip),
                nail_half_lengths=(float(b_d), float(b_p)), finger_half_width_px=float(hw))
    if P.blanching == "contact":
        info["contact"] = asdict(contact)
    return Subject(
        seed_entropy=int(entropy), seed_key=key, finger=finger, params=P,
        frame_size=(W, H), finger_scale=float(cam.finger_scale), px_per_mm=float(ppm), origin=origin,
        alpha=a_f.astype(np.float32), base=base, glare=glare, colour_maps=colour_maps, disp=disp,
        shift_px_per_N=shift, widen_px_at_6N=float(widen), finger_contour=finger_c, nail_contour=nail_c,
        ref_centre_xy=centre, ref_angle_rad=float(angle), tau_s=np.array([tau_nail, tau_skin]),
        restraint=restraint, info=info, physio=physio, perfused=perfused,
        slow_tau_s=slow_tau, slow_weight=slow_w, base_led=base_led, pulse_rgb_led=pulse_led)
