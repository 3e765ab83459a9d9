"""The synthetic finger camera: render one frame of a subject under force.

Per render the camera (i) adds the subject's colour-response maps weighted by their
sigmoid responses to the lagged force (:mod:`.perfusion`, fast lag plus slow pooling) and
the physiological blood-volume signal at ``t_s`` (cardiac pulse and vasomotion,
:class:`.perfusion.Physiology`, reduced where the force has blanched the tissue), (ii) resamples the canonical
patch once with ``cv2.remap`` through the pose (similarity) composed with the force
deformation field, (iii) composites it over the static dark background and restraint,
(iv) applies LED colour, vignetting and slow lighting drift, and (v) adds shot + read
noise and quantises. Steps (iii) and (v) and the truth contours' bilinear sampling are small
numba kernels (one pass over the pixels instead of a dozen full-frame NumPy temporaries).

Image model (§3.3): Point Grey FLEA, 1024×768 RGB, fixed gain/exposure; LED box above and
behind the finger with a shield against ambient light. Under the green LED the red and
blue channels only see the LED's small out-of-band emission and the filters' cross-talk,
so the image is essentially the green channel (``green_led_rgb``).

Noise (documented shortcut): generating 2.4 M normals per frame costs ~25 ms, so the
standard normals come from a flat bank of iid N(0, 1) values (fixed seed, built once per
AOI size, ``NOISE_BANK_PAD`` = 131 072 values longer than one image). Each render draws,
from its own ``rng``, a random offset into the bank and a random sign, and reads one
contiguous window as its (h, w, 3) field: 2^18 ≈ 262 000 distinct fields. Within one image
the noise is exactly iid N(0, 1) scaled by ``sqrt(read² + K·signal)`` (signal-dependent
shot noise); two renders share values only through a shifted copy (different offsets),
which pairs every pixel with a *different* pixel/channel of the other frame, so per-pixel
statistics across frames (differences, temporal variance) are those of independent noise
except with probability 4e-6 (same offset and sign). Outside the finger's bounding box
the static background's noise level is precomputed without the slow lighting drift (a
≤ 2 % signal change, i.e. ≤ 0.03 % in sigma at the dark background).

Frames and sign conventions of force effects: see :mod:`.subject` (index up, thumb left;
+Fx moves the nail and whitens its half towards canonical +x, +Fy moves it distally).
FingerPose translations are image px: set ``PoseParams.px_scale = finger_scale``.

Gallery: ``python -m fingernail.acquisition.sim.gallery --out results/figures/``.

Exactness of truth: the image samples the patch at ``A⁻¹q − D(A⁻¹q)`` (``A`` patch → AOI
similarity, ``D`` the bilinearly interpolated displacement field); truth contour points
``c`` are mapped by solving ``p − D(p) = c`` by fixed-point iteration with the same
bilinear ``D`` and taking ``A p``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
from numba import njit

from fingernail.acquisition.sim import optics
from fingernail.acquisition.sim.perfusion import Perfusion
from fingernail.acquisition.sim.framing import Framing, frame_aoi
from fingernail.acquisition.sim.placement import Placement
from fingernail.acquisition.sim.pose import FingerMotionParams, FingerPose, PoseParams, pose_matrix
from fingernail.acquisition.sim.subject import Subject, responses
from fingernail.vocab import LEDS

NOISE_BANK_PAD = 1 << 17
NOISE_BANK_SEED = 0x5EED_F1E4
_NOISE_BANKS: dict[tuple[int, int], np.ndarray] = {}


@dataclass(frozen=True)
class CameraParams:
    """Camera, optics and lighting.

    Attributes
    ----------
    frame_width, frame_height :
        Sensor size, px (FLEA: 1024×768, §3.3).
    aoi :
        ``(x0, y0, w, h)`` window actually read out (recorded in session.json); ``None``
        means the full frame.
    finger_scale :
        1.0 = paper scale (finger region ≈300×300 px); CI uses small frames and scales.
    bits :
        8 or 16 (16-bit output = the 8-bit scale × 257, same physical noise).
    exposure_dn :
        Grey level (8-bit DN) of a perfect white reflector at the frame centre.
    read_noise_dn :
        Read-noise standard deviation, 8-bit DN.
    shot_dn_per_e :
        Conversion gain K, DN per electron: shot-noise variance = K · signal (DN²).
    blur_sigma_px :
        Optional Gaussian lens blur (0 = off).
    vignetting :
        Relative fall-off at the frame corners, ``1 / (1 + v r²)²`` with r = 1 at a corner.
    illum_gradient :
        Relative brightness gradient along the finger axis (LED above and behind).
    drift_amplitude, drift_period_s, drift_phase_rad :
        Slow global lighting drift ``1 + a1 sin(2πt/T1 + φ1) + a2 sin(2πt/T2 + φ2)``
        (LED temperature).
    white_led_rgb, green_led_rgb :
        Per-channel illumination × channel sensitivity of the two LED boxes.
    background_reflectance :
        The dark cloth behind the finger.
    glare, glare_gain :
        Add the specular highlights of the LED box in the curved nail plate (on by default;
        ``Subject.glare``), ``glare_gain`` × their physical strength.
    framing :
        If set, the AOI is not ``aoi`` but the window the experimenter frames around the
        finger's reachable motion (:func:`.framing.frame_aoi`), chosen per session by
        :meth:`framed_for`.
    """

    frame_width: int = 1024
    frame_height: int = 768
    aoi: tuple[int, int, int, int] | None = None
    finger_scale: float = 1.0
    bits: int = 8
    exposure_dn: float = 235.0
    read_noise_dn: float = 1.2
    shot_dn_per_e: float = 0.02
    blur_sigma_px: float = 0.0
    vignetting: float = 0.12
    illum_gradient: float = 0.06
    drift_amplitude: tuple[float, float] = (0.008, 0.005)
    drift_period_s: tuple[float, float] = (700.0, 2300.0)
    drift_phase_rad: tuple[float, float] = (0.0, 1.3)
    white_led_rgb: tuple[float, float, float] = (1.0, 1.0, 1.0)
    green_led_rgb: tuple[float, float, float] = (0.05, 1.0, 0.14)
    background_reflectance: float = 0.025
    glare: bool = True
    glare_gain: float = 1.0
    framing: Framing | None = None

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> "CameraParams":
        """From the configuration's ``simulation.camera`` mapping (``frame_width``,
        ``frame_height``, ``aoi`` as ``[x0, y0, w, h]``, ``"auto"`` (framed around the
        finger's reach, ``framing_reach_mm``) or absent for the full frame, ``finger_scale``,
        ``bits``, ``glare``); everything else keeps its default."""
        convert = {"frame_width": int, "frame_height": int, "finger_scale": float, "bits": int, "glare": bool}
        known = [*convert, "aoi", "framing_reach_mm"]
        unknown = sorted(set(cfg) - set(known))
        if unknown:
            raise ValueError(f"unknown camera setting(s) {unknown}; known: {sorted(known)}")
        kw: dict[str, Any] = {k: f(cfg[k]) for k, f in convert.items() if k in cfg}
        aoi = cfg.get("aoi")
        if isinstance(aoi, str):
            if aoi != "auto":
                raise ValueError(f"camera aoi must be [x0, y0, width, height] or 'auto', got {aoi!r}")
            kw["framing"] = Framing(reach_mm=float(cfg.get("framing_reach_mm", Framing.reach_mm)))
        elif aoi is not None:
            kw["aoi"] = tuple(int(v) for v in aoi)
        return cls(**kw)

    def framed_for(self, subject: Subject, motion: FingerMotionParams | None = None,
                   restraint: PoseParams | None = None) -> "CameraParams":
        """These settings with the AOI the experimenter frames for ``subject`` (unchanged
        without ``framing``)."""
        if self.framing is None:
            return self
        framed = frame_aoi(subject, (self.frame_width, self.frame_height), self.framing, motion, restraint)
        return replace(self, aoi=framed.window)

    @property
    def window(self) -> tuple[int, int, int, int]:
        """The AOI as ``(x0, y0, w, h)`` (full frame if ``aoi`` is None), validated."""
        x0, y0, w, h = self.aoi if self.aoi is not None else (0, 0, self.frame_width, self.frame_height)
        if w < 1 or h < 1 or x0 < 0 or y0 < 0 or x0 + w > self.frame_width or y0 + h > self.frame_height:
            raise ValueError(f"AOI {self.aoi} does not fit in the {self.frame_width}×{self.frame_height} frame")
        return int(x0), int(y0), int(w), int(h)

    def led_rgb(self, led: str) -> np.ndarray:
        if led not in LEDS:
            raise ValueError(f"led must be one of {LEDS}, got {led!r}")
        return np.asarray(self.white_led_rgb if led == "white" else self.green_led_rgb, np.float32)

    def lighting_gain(self, t_s: float) -> float:
        """Global lighting factor at time ``t_s``."""
        a, T, ph = self.drift_amplitude, self.drift_period_s, self.drift_phase_rad
        return float(1.0 + sum(ai * np.sin(2 * np.pi * t_s / Ti + pi) for ai, Ti, pi in zip(a, T, ph)))


@dataclass
class RenderTruth:
    """What was rendered: exact force, pose and dense contours in AOI image coordinates.

    ``flags`` holds the LED, lighting gain, glare, whether the nail is inside the AOI and the
    physiological blood signal ``blood_nail`` / ``blood_skin`` (relative green reflectance,
    cardiac pulse + vasomotion) at the render's ``t_s``.
    """

    force_N: np.ndarray
    pose: FingerPose
    finger: np.ndarray       # (m, 2) open contour
    nail: np.ndarray         # (k, 2) closed contour, first point not repeated
    flags: dict = field(default_factory=dict)
    marks: np.ndarray | None = None   # (n, 2) centres of the fiducial ink marks, if asked for


# ----------------------------------------------------------------------------- static parts

def _noise_bank(n: int) -> np.ndarray:
    """Flat bank of ``n + NOISE_BANK_PAD`` iid N(0, 1) float32 values (fixed seed)."""
    if n not in _NOISE_BANKS:
        g = np.random.default_rng(NOISE_BANK_SEED)
        _NOISE_BANKS[n] = g.standard_normal(n + NOISE_BANK_PAD, dtype=np.float32)
    return _NOISE_BANKS[n]


def _illumination(subject: Subject, cam: CameraParams) -> np.ndarray:
    """(H, W) frame illumination: vignetting × gradient along the finger axis."""
    W, H = cam.frame_width, cam.frame_height
    x = (np.arange(W, dtype=np.float32) - (W - 1) / 2) / ((W - 1) / 2)
    y = (np.arange(H, dtype=np.float32) - (H - 1) / 2) / ((H - 1) / 2)
    X, Y = np.meshgrid(x, y)
    r2 = (X ** 2 * W ** 2 + Y ** 2 * H ** 2) / (W ** 2 + H ** 2)
    v = 1.0 / (1.0 + cam.vignetting * r2) ** 2
    a = subject.ref_angle_rad
    prox = -np.sin(a) * X + np.cos(a) * Y  # canonical +y (proximal) direction in the frame
    return (v * (1.0 + cam.illum_gradient * prox)).astype(np.float32)


def _restraint_layer(subject: Subject, cam: CameraParams) -> tuple[np.ndarray, np.ndarray]:
    """Static restraint in frame px: colour (H, W, 3) reflectance and coverage (H, W)."""
    W, H = cam.frame_width, cam.frame_height
    r = subject.restraint
    sc = cam.finger_scale
    M = subject.canonical_to_frame()
    # canonical coords of every frame pixel (the restraint is aligned with the reference finger)
    Minv = cv2.invertAffineTransform(M)
    xs, ys = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    u = Minv[0, 0] * xs + Minv[0, 1] * ys + Minv[0, 2] + subject.origin[0]
    v = Minv[1, 0] * xs + Minv[1, 1] * ys + Minv[1, 2] + subject.origin[1]
    hw = r["half_width_px"]
    inner = hw + r["wall_gap_px"]
    outer = inner + r["wall_width_px"]
    soft = 0.7
    def box(lo, hi, t):
        return np.clip((t - lo) / soft + 0.5, 0, 1) * np.clip((hi - t) / soft + 0.5, 0, 1)
    au = np.abs(u)
    walls = box(inner, outer, au) * np.clip((v - r["wall_start_y"]) / soft + 0.5, 0, 1)
    strap = box(r["strap_y"], r["strap_y"] + r["strap_h"], v) * box(-outer, outer, u)
    g = r["grey"]
    tex = np.random.default_rng(r["texture_seed"]).standard_normal((H, W)).astype(np.float32)
    tex = cv2.GaussianBlur(tex, (0, 0), 1.2 * sc + 0.3)
    wall_col = g * (1.0 + 0.06 * tex) * (1.0 + 1.6 * np.exp(-(au - inner) / (2.5 * sc + 0.5)) * (au >= inner))  # bevel highlight
    # screw heads on the walls
    for sgn in (-1.0, 1.0):
        for k in range(2):
            cu, cv_ = sgn * (inner + 0.5 * r["wall_width_px"]), r["wall_start_y"] + (60 + 110 * k) * sc
            rr = np.hypot(u - cu, v - cv_)
            head = np.clip((7.0 * sc - rr) / soft + 0.5, 0, 1)
            wall_col = wall_col * (1 - head) + head * g * (2.2 - 0.15 * rr / (sc + 1e-6)) * (1 - 0.7 * (rr < 2.5 * sc))
    strap_col = 0.045 * (1.0 + 0.35 * cv2.GaussianBlur(np.random.default_rng(r["texture_seed"] + 1)
                                                       .standard_normal((H, W)).astype(np.float32), (0, 0), 0.8))
    strap_col = strap_col * (1.0 + 0.8 * box(r["strap_y"], r["strap_y"] + 3 * sc, v))  # lit edge
    cover = np.clip(walls + strap, 0, 1)
    col = np.where(strap > 0, strap_col, wall_col)
    rgb = (col[..., None] * np.array([1.0, 1.0, 1.05], np.float32)).astype(np.float32)
    return rgb, cover.astype(np.float32)


def _static(subject: Subject, cam: CameraParams, led: str) -> dict:
    """Per (subject, camera, LED) cache of the AOI background, restraint and lit patch."""
    key = (cam.frame_width, cam.frame_height, cam.window, led, cam.exposure_dn, cam.vignetting,
           cam.illum_gradient, cam.white_led_rgb, cam.green_led_rgb, cam.background_reflectance,
           cam.blur_sigma_px, cam.glare, cam.glare_gain, cam.read_noise_dn, cam.shot_dn_per_e)
    st = subject.cache.get(key)
    if st is not None:
        return st
    x0, y0, w, h = cam.window
    spectral = subject.base_led is not None
    # a grey reflector's RGB under the LED: from the spectra (spectral colour) or the fixed vectors
    flat = (optics.led_rgb(led) if spectral else cam.led_rgb(led)).astype(np.float32)
    led_rgb = flat * np.float32(cam.exposure_dn)
    illum = _illumination(subject, cam)
    rgb, cover = _restraint_layer(subject, cam)
    tex = np.random.default_rng(subject.restraint["texture_seed"] + 2).standard_normal(illum.shape).astype(np.float32)
    bg_ref = cam.background_reflectance * (1.0 + 0.15 * cv2.GaussianBlur(tex, (0, 0), 6.0))
    bg = (bg_ref[..., None] * (1 - cover[..., None]) + rgb * cover[..., None]) * illum[..., None] * led_rgb
    if cam.blur_sigma_px > 0:
        bg = cv2.GaussianBlur(bg, (0, 0), cam.blur_sigma_px)
    sl = (slice(y0, y0 + h), slice(x0, x0 + w))
    exposure = np.float32(cam.exposure_dn)
    lit = subject.base_led[led] * exposure if spectral else subject.base * led_rgb
    if cam.glare:
        lit = lit + subject.glare[..., None] * (exposure * np.float32(cam.glare_gain)) * flat
    patch = np.dstack([lit, subject.alpha]).astype(np.float32)
    # 4-channel (alpha change 0) so each map is one in-place cv2.scaleAdd on a patch view
    maps = [np.ascontiguousarray(np.dstack([cm.rgb_led[led] * exposure if spectral else cm.rgb * led_rgb,
                                            np.zeros(cm.rgb.shape[:2], np.float32)]))
            for cm in subject.colour_maps]
    # physiology (pulse, vasomotion): lit rest reflectance × perfused fraction × channel weight
    # per tissue group, and each colour map's blanching (fraction of blood it removes, −1..1)
    pulse_maps, blanch = [], []
    if subject.perfused is not None:
        w_rgb = np.asarray(subject.pulse_rgb_led[led] if spectral else subject.physio.pulse_rgb, np.float32)
        for g in range(2):
            pm = lit * (subject.perfused[..., g:g + 1] * w_rgb)
            pulse_maps.append(np.ascontiguousarray(np.dstack([pm, np.zeros(pm.shape[:2], np.float32)])))
        for cm in subject.colour_maps:
            blanch.append(np.ascontiguousarray(cm.blood, np.float32))
    bg_aoi = np.ascontiguousarray(bg[sl], dtype=np.float32)
    # noise level of the static background (see the module docstring on lighting drift)
    bg_sigma = np.sqrt(np.float32(cam.read_noise_dn ** 2) + np.float32(cam.shot_dn_per_e) * bg_aoi)
    st = dict(bg=bg_aoi, bg_sigma=bg_sigma, illum=np.ascontiguousarray(illum[sl]),
              restraint_rgb=np.ascontiguousarray((rgb * illum[..., None] * led_rgb)[sl]),
              restraint_cover=np.ascontiguousarray(cover[sl]), patch=patch, maps=maps,
              pulse_maps=pulse_maps, blanch=blanch)
    subject.cache[key] = st
    return st


# ----------------------------------------------------------------------------- geometry

def patch_to_aoi(subject: Subject, pose: FingerPose, cam: CameraParams) -> np.ndarray:
    """2×3 affine from patch px to AOI px for ``pose``."""
    M0 = np.vstack([subject.canonical_to_frame(), [0, 0, 1]])
    Mp = np.vstack([pose_matrix(pose, tuple(subject.ref_centre_xy)), [0, 0, 1]])
    x0, y0, _, _ = cam.window
    T = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], float)
    return (T @ Mp @ M0)[:2]


def _bilinear(field2: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear samples of a (H, W, 2) field at (n, 2) patch points (zero outside the patch).

    A corner outside the patch contributes zero; the corners are summed in the order
    (0,0) (0,1) (1,0) (1,1) (compiled, :func:`_bilinear_kernel`).
    """
    out = np.zeros((len(pts), 2))
    _bilinear_kernel(np.ascontiguousarray(field2), np.ascontiguousarray(pts, float), out)
    return out


@njit(cache=True)
def _bilinear_kernel(field2, pts, out):
    H, W = field2.shape[0], field2.shape[1]
    for i in range(pts.shape[0]):
        x, y = pts[i, 0], pts[i, 1]
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = x - x0, y - y0
        gx, gy = 1 - fx, 1 - fy
        xi0, yi0 = int(x0), int(y0)
        for c in range(4):
            dx, dy = c & 1, c >> 1
            xi, yi = xi0 + dx, yi0 + dy
            if xi >= 0 and xi < W and yi >= 0 and yi < H:
                wgt = (fx if dx else gx) * (fy if dy else gy)
                out[i, 0] += wgt * field2[yi, xi, 0]
                out[i, 1] += wgt * field2[yi, xi, 1]


def deform_points(pts: np.ndarray, dfield: np.ndarray, iterations: int = 6) -> np.ndarray:
    """Forward-map patch points through the deformation: solve ``p − D(p) = c``."""
    p = pts.copy()
    for _ in range(iterations):
        p = pts + _bilinear(dfield, p)
    return p


def _apply_affine(M: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ M[:, :2].T + M[:, 2]


# ----------------------------------------------------------------------------- render

@njit(cache=True)
def _add_pulse(out, patch, pm0, pm1, a0, a1, remain):
    """``out = patch + (a0·pm0 + a1·pm1) · remain``: the pulse where blood remains
    ((Hp, Wp, 4); remain (Hp, Wp)). One pass: these arrays do not fit in the cache."""
    for y in range(patch.shape[0]):
        for x in range(patch.shape[1]):
            r = remain[y, x]
            for c in range(4):
                out[y, x, c] = patch[y, x, c] + (pm0[y, x, c] * a0 + pm1[y, x, c] * a1) * r


@njit(cache=True)
def _composite(region, fg, bg, illum, cover, rgb, ry0, rx0):
    """Finger ``fg`` (RGBA, the box) over the background, then the restraint on top (float32)."""
    for y in range(region.shape[0]):
        for x in range(region.shape[1]):
            Y, X = ry0 + y, rx0 + x
            a, il, cv = fg[y, x, 3], illum[Y, X], cover[Y, X]
            for c in range(3):
                b = bg[Y, X, c]
                r = b + a * (fg[y, x, c] * il - b)
                region[y, x, c] = r + cv * (rgb[Y, X, c] - r)


@njit(cache=True)
def _expose(img, bg, bg_sigma, noise, region, ry0, rx0, gs, ss, kg, read2, top):
    """Gain, noise, rounding (half to even) and saturation of the AOI into ``img`` (all (h, w·3)).

    Outside the finger's box (``region``, (rh, rw·3) at ``ry0, rx0``) the signal is the static
    background with its precomputed noise level; inside, the exact ``sqrt(read² + K·gain·signal)``.
    ``ss`` = ±scale (0: no noise).
    """
    H, W3 = img.shape
    rh, rw3 = region.shape
    zero = np.float32(0.0)
    for y in range(H):
        inside = ry0 <= y < ry0 + rh
        a0 = 3 * rx0 if inside else W3
        a1 = a0 + rw3 if inside else W3
        for i in range(a0):
            img[y, i] = min(max(np.rint(bg[y, i] * gs + bg_sigma[y, i] * noise[y, i] * ss), zero), top)
        for i in range(a0, a1):
            r = region[y - ry0, i - a0]
            sig = np.sqrt(max(r * kg + read2, zero))       # r ≥ 0 up to map overshoot ≪ read²/K
            img[y, i] = min(max(np.rint(r * gs + sig * noise[y, i] * ss), zero), top)
        for i in range(a1, W3):
            img[y, i] = min(max(np.rint(bg[y, i] * gs + bg_sigma[y, i] * noise[y, i] * ss), zero), top)


def _placed(cm, dx: int, dy: int, shape: tuple[int, int],
            arr: np.ndarray) -> tuple[slice, slice, np.ndarray] | None:
    """The slices of colour map ``cm`` moved by ``(dx, dy)`` patch px, and ``arr`` (the map's
    array) cropped to what stays inside the patch; None if nothing does."""
    r0, r1, c0, c1 = cm.rows.start + dy, cm.rows.stop + dy, cm.cols.start + dx, cm.cols.stop + dx
    R0, R1, C0, C1 = max(r0, 0), min(r1, shape[0]), max(c0, 0), min(c1, shape[1])
    if (R0, R1, C0, C1) == (r0, r1, c0, c1):
        return slice(r0, r1), slice(c0, c1), arr
    if R1 <= R0 or C1 <= C0:
        return None
    return slice(R0, R1), slice(C0, C1), np.ascontiguousarray(arr[R0 - r0:R1 - r0, C0 - c0:C1 - c0])


@dataclass(frozen=True)
class _FingerBox:
    """Where the patch lands in the AOI for one pose: the affine and the box it covers."""

    A: np.ndarray   # 2×3 patch px -> AOI px
    x0: int         # the box [x0, x1) × [y0, y1), AOI px, clipped to the AOI (may be empty)
    y0: int
    x1: int
    y1: int

    @property
    def empty(self) -> bool:
        """Whether the patch misses the AOI altogether (nothing of the finger to draw)."""
        return not (self.x1 > self.x0 and self.y1 > self.y0)


def _checked_force(subject: Subject, force_N: np.ndarray, camera: CameraParams) -> np.ndarray:
    """``force_N`` as a ``(3,)`` float array, after checking it and that ``camera`` suits ``subject``.

    Parameters
    ----------
    subject, force_N, camera
        As :func:`render`.

    Returns
    -------
    numpy.ndarray
        ``(3,)`` float64.

    Raises
    ------
    ValueError
        Not 3 finite numbers; a camera of another frame size or finger scale than the
        subject's maps were built for; a bit depth other than 8 or 16.
    """
    f = np.asarray(force_N, float).reshape(-1)
    if f.shape != (3,) or not np.all(np.isfinite(f)):
        raise ValueError(f"force_N must be 3 finite numbers, got {force_N!r}")
    if (camera.frame_width, camera.frame_height) != subject.frame_size or camera.finger_scale != subject.finger_scale:
        raise ValueError("camera frame size / finger_scale differ from those the subject was built for; "
                         "pass the same CameraParams to make_subject")
    if camera.bits not in (8, 16):
        raise ValueError(f"camera.bits must be 8 or 16, got {camera.bits}")
    return f


def _pulsed_patch(subject: Subject, st: dict, resp: list[float], blood: np.ndarray,
                  shift: tuple[int, int]) -> np.ndarray:
    """The lit patch with the physiological blood signal added where blood remains.

    Parameters
    ----------
    subject
        The subject.
    st
        Its :func:`_static` cache entry.
    resp
        Each colour map's response.
    blood
        ``(2,)`` blood signal of nail bed and skin at the render's time.
    shift
        ``(dx, dy)`` patch px the colour maps move with the contact point.

    Returns
    -------
    numpy.ndarray
        A fresh ``(Hp, Wp, 4)`` patch (the cached one is left alone).
    """
    if not np.any(blood != 0.0):
        return st["patch"].copy()
    dx, dy = shift
    shape = subject.patch_shape
    # pulsatile volume is taken proportional to the local blood volume, so blanched tissue
    # pulses less and pooled tissue up to 2× more: remaining blood 1 − Σ s_k blanch_k
    remain = np.ones(subject.patch_shape, np.float32)
    for cm, fr, s in zip(subject.colour_maps, st["blanch"], resp):
        placed = _placed(cm, dx, dy, shape, fr) if s != 0.0 else None
        if placed is not None:
            rows, cols, fr = placed
            view = remain[rows, cols]
            cv2.scaleAdd(fr, -float(s), view, dst=view)
    patch = np.empty_like(st["patch"])
    # more blood darkens the perfused tissue: the signal enters with a minus sign
    _add_pulse(patch, st["patch"], st["pulse_maps"][0], st["pulse_maps"][1], np.float32(-blood[0]),
               np.float32(-blood[1]), remain)
    return patch


def _add_colour_maps(patch: np.ndarray, subject: Subject, st: dict, resp: list[float],
                     shift: tuple[int, int]) -> None:
    """Add each colour map × its response to ``patch`` in place (the maps moved by ``shift``).

    Parameters
    ----------
    patch
        ``(Hp, Wp, 4)`` patch, changed in place.
    subject
        The subject.
    st
        Its :func:`_static` cache entry.
    resp
        Each colour map's response (maps of response 0 are skipped).
    shift
        ``(dx, dy)`` patch px the colour maps move with the contact point.
    """
    dx, dy = shift
    shape = subject.patch_shape
    for cm, m, s in zip(subject.colour_maps, st["maps"], resp):
        placed = _placed(cm, dx, dy, shape, m) if s != 0.0 else None
        if placed is not None:
            rows, cols, m = placed
            view = patch[rows, cols]
            cv2.scaleAdd(m, float(s), view, dst=view)


def _displacement(subject: Subject, force_N: np.ndarray, placement: Placement | None) -> np.ndarray:
    """The force's deformation field of the patch, ``(Hp, Wp, 2)`` px.

    Parameters
    ----------
    subject
        The subject.
    force_N
        ``(3,)`` instantaneous force.
    placement
        The trajectory's placement; its roll moves the nail sideways.

    Returns
    -------
    numpy.ndarray
        ``(Hp, Wp, 2)`` float32 displacement ``D`` (the image samples the patch at ``p − D(p)``).
    """
    c = subject.displacement_coefficients(force_N).astype(np.float32)
    if placement is not None:
        c[0] += np.float32(placement.nail_shift_px)    # disp[0] moves the nail sideways, 1 px per unit
    dfield = c[0] * subject.disp[0]
    dfield += c[1] * subject.disp[1]
    if c[2] != 0.0:   # no normal force, no flattening: skip a full-patch pass
        dfield += c[2] * subject.disp[2]
    return dfield


def _finger_box(subject: Subject, pose: FingerPose, camera: CameraParams) -> _FingerBox:
    """The patch → AOI affine for ``pose`` and the AOI box the patch can reach.

    Parameters
    ----------
    subject, pose, camera
        As :func:`render`.

    Returns
    -------
    _FingerBox
        The box holds the patch's corners (one pixel beyond it, so bilinear edges are kept).
    """
    _, _, w, h = camera.window
    A = patch_to_aoi(subject, pose, camera)
    Hp, Wp = subject.patch_shape
    corners = _apply_affine(A, np.array([[-1, -1], [Wp, -1], [-1, Hp], [Wp, Hp]], float))
    return _FingerBox(A, int(max(0, np.floor(corners[:, 0].min()))), int(max(0, np.floor(corners[:, 1].min()))),
                      int(min(w, np.ceil(corners[:, 0].max()) + 1)), int(min(h, np.ceil(corners[:, 1].max()) + 1)))


def _finger_region(patch: np.ndarray, dfield: np.ndarray, box: _FingerBox, st: dict,
                   camera: CameraParams) -> np.ndarray:
    """Steps (ii)–(iii) inside the finger's box: the patch resampled through the deformation
    and the pose, composited over the background with the restraint on top.

    Parameters
    ----------
    patch
        ``(Hp, Wp, 4)`` coloured patch (RGB and coverage).
    dfield
        ``(Hp, Wp, 2)`` deformation (:func:`_displacement`).
    box
        Non-empty :class:`_FingerBox`.
    st
        The :func:`_static` cache entry.
    camera
        The camera (lens blur).

    Returns
    -------
    numpy.ndarray
        ``(y1 − y0, x1 − x0, 3)`` float32 signal (DN before gain and noise).
    """
    Ainv = cv2.invertAffineTransform(box.A)
    rx0, ry0, rx1, ry1 = box.x0, box.y0, box.x1, box.y1
    Mroi = Ainv.copy()
    Mroi[:, 2] = Ainv[:, :2] @ np.array([rx0, ry0], float) + Ainv[:, 2]
    # the displacement is looked up at the undeformed position A⁻¹q (one remap instead of
    # inverting the deformation); the truth solves the same equation forwards (deform_points)
    dw = cv2.warpAffine(dfield, Mroi, (rx1 - rx0, ry1 - ry0), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    gx = np.arange(rx1 - rx0, dtype=np.float32)[None, :]
    gy = np.arange(ry1 - ry0, dtype=np.float32)[:, None]
    mx = (np.float32(Mroi[0, 0]) * gx + np.float32(Mroi[0, 1]) * gy + np.float32(Mroi[0, 2])) - dw[..., 0]
    my = (np.float32(Mroi[1, 0]) * gx + np.float32(Mroi[1, 1]) * gy + np.float32(Mroi[1, 2])) - dw[..., 1]
    fg = cv2.remap(patch, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    region = np.empty((ry1 - ry0, rx1 - rx0, 3), np.float32)
    _composite(region, fg, st["bg"], st["illum"], st["restraint_cover"], st["restraint_rgb"], ry0, rx0)
    if camera.blur_sigma_px > 0:
        region = cv2.GaussianBlur(region, (0, 0), camera.blur_sigma_px, borderType=cv2.BORDER_REPLICATE)
    return region


def _exposed(st: dict, region: np.ndarray | None, box: _FingerBox, gain: np.float32, rng: np.random.Generator,
             camera: CameraParams) -> np.ndarray:
    """Step (v): gain, signal-dependent noise from the bank, rounding and saturation of the AOI.

    Parameters
    ----------
    st
        The :func:`_static` cache entry (background and its noise level).
    region
        The finger box's signal (:func:`_finger_region`), or None if the box is empty.
    box
        Where ``region`` lies in the AOI.
    gain
        Lighting gain at the render's time.
    rng
        Draws the bank offset, then the sign (in this order: the simulator is seeded).
    camera
        Bits, read noise and conversion gain.

    Returns
    -------
    numpy.ndarray
        ``(h, w, 3)`` uint8 or uint16 image.
    """
    _, _, w, h = camera.window
    n = h * w * 3
    bank = _noise_bank(n)
    off = int(rng.integers(0, NOISE_BANK_PAD))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    scale = 257.0 if camera.bits == 16 else 1.0
    noise = bank[off:off + n].reshape(h, w, 3)
    noisy = camera.read_noise_dn > 0 or camera.shot_dn_per_e > 0
    img = np.empty((h, w, 3), np.uint16 if camera.bits == 16 else np.uint8)
    ry0, rx0 = box.y0, box.x0
    if region is None:
        region, ry0, rx0 = np.zeros((0, 0, 3), np.float32), 0, 0
    flat = lambda x: x.reshape(x.shape[0], -1)  # noqa: E731  (rows of interleaved RGB)
    # the static background uses its precomputed noise level; the finger's box is exact
    _expose(flat(img), flat(st["bg"]), flat(st["bg_sigma"]), flat(noise), flat(region), ry0, rx0,
            np.float32(float(gain) * scale), np.float32(sign * scale if noisy else 0.0),
            np.float32(camera.shot_dn_per_e * gain), np.float32(camera.read_noise_dn ** 2),
            np.float32(np.iinfo(img.dtype).max))
    return img


def _render_truth(subject: Subject, f: np.ndarray, pose: FingerPose, dfield: np.ndarray, box: _FingerBox,
                  flags: dict, camera: CameraParams, mark_points: np.ndarray | None = None,
                  view: Any = None) -> RenderTruth:
    """The truth of a render: the dense contours through the same deformation and pose.

    Parameters
    ----------
    subject
        The subject.
    f
        ``(3,)`` force rendered (copied into the truth).
    pose
        The pose rendered.
    dfield
        The deformation used for the image (:func:`_displacement`).
    box
        Its affine.
    flags
        LED, lighting gain, glare and blood signal; ``nail_in_aoi`` is added here.
    camera
        The camera (AOI size).
    mark_points
        ``(n, 2)`` patch px of the ink marks' centres, carried like the contours (None: none).
    view
        The stereo view (:class:`.ink.StereoView`) whose forward map follows the force's
        deformation, or None; ``dfield`` is then the force's alone.

    Returns
    -------
    RenderTruth
    """
    _, _, w, h = camera.window
    m, k = len(subject.finger_contour), len(subject.nail_contour)
    extra = [] if mark_points is None else [np.asarray(mark_points, float)]
    deformed = deform_points(np.vstack([subject.finger_contour, subject.nail_contour, *extra]), dfield)
    both = _apply_affine(box.A, deformed if view is None else view.forward(deformed))
    fc, nc = both[:m], both[m:m + k]
    flags = {**flags, "nail_in_aoi": bool(np.all((nc >= 0) & (nc <= [w - 1, h - 1])))}
    return RenderTruth(force_N=f.copy(), pose=pose, finger=fc, nail=nc, flags=flags,
                       marks=both[m + k:] if extra else None)


def render(subject: Subject, force_N: np.ndarray, perfusion: Perfusion, pose: FingerPose, led: str,
           rng: np.random.Generator, camera: CameraParams, t_s: float = 0.0,
           placement: Placement | None = None, ink: np.ndarray | None = None,
           mark_points: np.ndarray | None = None, view: Any = None) -> tuple[np.ndarray, RenderTruth]:
    """Render one frame.

    Parameters
    ----------
    subject :
        From :func:`make_subject` with a camera of the same frame size and finger scale.
    force_N :
        ``(3,)`` instantaneous force (drives the deformation; colour follows ``perfusion``).
    perfusion :
        Lagged hemodynamic state (:class:`Perfusion`).
    pose :
        FingerPose relative to the reference placement.
    led :
        ``"white"`` or ``"green"``.
    rng :
        Source of the noise (the only randomness of a render).
    camera :
        :class:`CameraParams`.
    t_s :
        Session time, s: drives the slow lighting drift and the subject's cardiac pulse and
        vasomotion (deterministic in ``t_s``; see :class:`.perfusion.Physiology`).
    placement :
        How the finger was placed for this trajectory (:mod:`.placement`): the colour maps
        move with the contact point, the nail sideways with the roll (through the deformation
        field, so the truth follows). The seat's pose change is the caller's, in ``pose``.
    ink :
        ``(Hp, Wp)`` factor of fiducial ink marks on the patch's reflectance
        (:func:`.ink.ink_factor`); None: no marks.
    mark_points :
        ``(n, 2)`` patch px of the marks' centres, returned in the truth (``marks``).
    view :
        The stereo camera's view (:class:`.ink.StereoView`): its displacement is added to the
        force's (capture it under no force, where that sum is the composition); the truth
        follows its exact forward map.

    Returns
    -------
    image, truth :
        ``(h, w, 3)`` RGB of the AOI (uint8, or uint16 if ``camera.bits == 16``) and its
        :class:`RenderTruth`.
    """
    f = _checked_force(subject, force_N, camera)
    st = _static(subject, camera, led)

    # (i) colour: the maps weighted by their responses to the lagged force, and the cardiac
    # pulse + vasomotion, weaker where the force has blanched the tissue
    feff = perfusion.colour_force_N if hasattr(perfusion, "colour_force_N") else perfusion.force_eff_N
    resp = responses(subject.colour_maps, feff)
    shift = placement.pattern_shift_px if placement is not None else (0, 0)
    blood = subject.physio.blood_signal(t_s) if st["pulse_maps"] else np.zeros(2)
    patch = _pulsed_patch(subject, st, resp, blood, shift)
    _add_colour_maps(patch, subject, st, resp, shift)
    if ink is not None:   # the dye film over the skin: its reflectance × the film's transmittance
        patch[..., :3] *= ink[..., None]

    # (ii) geometry: deformation field and pose, one remap; (iii) composite, restraint on top
    dfield = _displacement(subject, f, placement)
    shown = dfield if view is None else dfield + view.displacement
    box = _finger_box(subject, pose, camera)
    gain = np.float32(camera.lighting_gain(t_s))
    region = None if box.empty else _finger_region(patch, shown, box, st, camera)

    # (v) noise, gain, rounding and saturation in one pass
    img = _exposed(st, region, box, gain, rng, camera)

    # truth: contours through the same deformation and pose
    flags = {"led": led, "lighting_gain": float(gain), "glare": bool(camera.glare),
             "blood_nail": float(blood[0]), "blood_skin": float(blood[1])}
    return img, _render_truth(subject, f, pose, dfield, box, flags, camera, mark_points, view)
