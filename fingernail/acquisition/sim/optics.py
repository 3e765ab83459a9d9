"""Tissue optics of the simulated finger: spectral reflectance from blood and melanin, and
the camera RGB it gives under each LED (``simulation.colour: spectral``, the default).

The force changes blood volume and oxygenation under the nail and in the skin; this module
turns that state into what the camera records. Everything is a pure function of tabulated or
parametric spectra on one 5-nm grid, 400–700 nm (``spectra/*.csv``, each with its source):

- **Absorbers.** Whole blood, 150 g Hb/L, molar mass 64 500 g/mol, with Prahl's HbO₂ / Hb
  extinction: ``μa = 2.303 ε c`` (cm⁻¹). Melanin in the epidermis,
  ``μa,mel = 6.6·10¹¹ λ⁻³·³³`` cm⁻¹ (λ in nm; Jacques 2013, "Optical properties of biological
  tissues: a review", eq. for the melanosome interior), times its volume fraction (light skin
  1.3–6.3 %, darkly pigmented 18–43 %, same source). The bloodless dermis,
  ``μa,0 = 0.244 + 85.3 exp(−(λ − 154)/66.2)`` cm⁻¹ (Jacques 1998, skin baseline).
- **Scattering.** Reduced scattering of dermis and nail bed, ``μs' = 46 (λ/500)⁻¹·⁴²¹`` cm⁻¹
  (Jacques 2013, Table 2, the average for skin).
- **Dermis / nail bed.** A semi-infinite Kubelka–Munk layer,
  ``R∞ = 1 + K/S − sqrt((K/S)² + 2 K/S)`` with ``K = 2 μa`` and ``S = ¾ μs'`` (a
  diffusion-theory correspondence; ``km_scatter_factor`` = 1 is the other common choice).
- **Epidermis.** A thin absorbing layer passed twice: ``R = T² R_dermis``,
  ``T = exp(−μa,epi d)``.
- **Nail plate.** A weakly absorbing diffuser over the bed, combined by Kubelka's layer formula
  ``R = r + t² R_bed / (1 − r R_bed)``: a thin clear plate over the nail bed, a scattering one
  over the matrix (the lunula), keratin over air at the free margin.
- **Camera.** ``c_k = g_k ∫ P E(λ) S_k(λ) R(λ) dλ``: the white-LED spectrum ``E``, the R, G, B
  sensitivities ``S_k`` and gains ``g_k`` that white-balance a perfect white reflector under
  the white LED to (1, 1, 1). Under the green LED the power ``P`` gives that reflector the same
  green value (the experimenter sets one exposure); its red and blue follow from the
  sensitivities' overlap with the LED's band.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fingernail.vocab import LEDS

SPECTRA_DIR = Path(__file__).with_name("spectra")
WAVELENGTHS_NM = np.arange(400.0, 701.0, 5.0)
HB_G_PER_L = 150.0          # haemoglobin in whole blood
HB_G_PER_MOL = 64_500.0     # Prahl's molar mass of haemoglobin
SCATTER_500NM_PER_CM = 46.0  # Jacques 2013, Table 2, skin: μs'(500 nm)
SCATTER_POWER = 1.421


@dataclass(frozen=True)
class Spectra:
    """Every spectrum on :data:`WAVELENGTHS_NM`.

    Attributes
    ----------
    wavelength_nm : (n,)
    blood_oxy_per_cm, blood_deoxy_per_cm : (n,)
        Absorption coefficient of fully oxygenated / deoxygenated whole blood, cm⁻¹.
    melanin_per_cm : (n,)
        Absorption coefficient of the melanosome interior, cm⁻¹ (× volume fraction).
    baseline_per_cm : (n,)
        Absorption of bloodless dermis, cm⁻¹.
    scatter_per_cm : (n,)
        Reduced scattering coefficient of dermis, cm⁻¹.
    led : dict
        LED name -> (n,) relative spectral power.
    sensor : (3, n)
        R, G, B relative sensitivities.
    """

    wavelength_nm: np.ndarray
    blood_oxy_per_cm: np.ndarray
    blood_deoxy_per_cm: np.ndarray
    melanin_per_cm: np.ndarray
    baseline_per_cm: np.ndarray
    scatter_per_cm: np.ndarray
    led: dict
    sensor: np.ndarray


def _read_csv(name: str) -> tuple[list[str], np.ndarray]:
    path = SPECTRA_DIR / name
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    if data.shape[1] != len(header) or not np.all(np.diff(data[:, 0]) > 0):
        raise ValueError(f"{path}: expected columns {header} with increasing wavelengths")
    return header, data


def _on_grid(data: np.ndarray, column: int) -> np.ndarray:
    lam = data[:, 0]
    if lam[0] > WAVELENGTHS_NM[0] or lam[-1] < WAVELENGTHS_NM[-1]:
        raise ValueError(f"spectrum covers {lam[0]:.0f}-{lam[-1]:.0f} nm, need 400-700 nm")
    return np.interp(WAVELENGTHS_NM, lam, data[:, column])


@functools.lru_cache(maxsize=1)
def load_spectra() -> Spectra:
    """The shipped spectra (``spectra/*.csv``) on the 5-nm grid, read once."""
    _, hb = _read_csv("haemoglobin_prahl.csv")
    to_mu_a = 2.303 * HB_G_PER_L / HB_G_PER_MOL
    lam = WAVELENGTHS_NM
    led_cols, led = _read_csv("leds.csv")
    _, sensor = _read_csv("sensor_rgb.csv")
    return Spectra(
        wavelength_nm=lam,
        blood_oxy_per_cm=to_mu_a * _on_grid(hb, 1),
        blood_deoxy_per_cm=to_mu_a * _on_grid(hb, 2),
        melanin_per_cm=6.6e11 * lam ** -3.33,
        baseline_per_cm=0.244 + 85.3 * np.exp(-(lam - 154.0) / 66.2),
        scatter_per_cm=SCATTER_500NM_PER_CM * (lam / 500.0) ** -SCATTER_POWER,
        led={name: _on_grid(led, i) for i, name in enumerate(led_cols) if i > 0},
        sensor=np.stack([_on_grid(sensor, i) for i in (1, 2, 3)]),
    )


def kubelka_munk(mu_a: np.ndarray, mu_s_reduced: np.ndarray, scatter_factor: float = 0.75) -> np.ndarray:
    """Diffuse reflectance of a semi-infinite layer: ``R∞ = 1 + K/S − sqrt((K/S)² + 2K/S)``,
    ``K = 2 μa``, ``S = scatter_factor · μs'``; in [0, 1], falling as ``μa`` rises."""
    q = 2.0 * np.asarray(mu_a, float) / (scatter_factor * np.asarray(mu_s_reduced, float))
    return 1.0 + q - np.sqrt(q * q + 2.0 * q)


def layer_over(r: np.ndarray | float, t: np.ndarray | float, below: np.ndarray) -> np.ndarray:
    """Kubelka's combination: a layer of diffuse reflectance ``r`` and transmittance ``t``
    over a substrate of reflectance ``below`` (multiple reflections between them summed)."""
    return r + t * t * below / (1.0 - r * below)


def blood_mu_a(sp: Spectra, saturation: float) -> np.ndarray:
    """Absorption of whole blood at oxygen saturation ``saturation`` (0–1), cm⁻¹."""
    return saturation * sp.blood_oxy_per_cm + (1.0 - saturation) * sp.blood_deoxy_per_cm


@dataclass(frozen=True)
class TissueOptics:
    """Composition of the finger's tissues (defaults and their sources).

    Attributes
    ----------
    skin_blood_fraction :
        Blood volume fraction of the dermis around the nail (dermis 0.2–7 %, Jacques 1996 "Skin
        optics", OMLC news; the fingertip, rich in arteriovenous anastomoses, near the top: 5 %).
    bed_blood_fraction :
        Blood volume fraction of the nail bed seen through the plate. No direct measurement
        is published; its dense capillary loops put it between average dermis and the
        superficial plexus (4–30 %, Meglinski & Matcher 2002): 15 %.
    saturation :
        Oxygen saturation of the resting tissue blood (capillary/venous mix, skin StO₂ 60–80 %).
    pooled_saturation :
        Saturation of blood that pools where the force squeezes it in (venous, 60 %).
    epidermis_cm :
        Dorsal epidermis thickness (50–100 µm): 60 µm.
    melanin_light, melanin_dark :
        Epidermal melanosome volume fraction at skin tone 0 and 1 (Jacques 2013: light skin
        1.3–6.3 %, darkly pigmented 18–43 %; the ends of that span). In between it rises with
        the square of the tone: reflectance falls exponentially with melanin, so a linear
        mapping would make most of a uniform range of tones look dark.
    plate_r, plate_t :
        Diffuse reflectance and transmittance of the clear nail plate over the bed (keratin,
        0.3–0.6 mm, weakly scattering: the bed's colour shows through).
    lunula_r, lunula_t, lunula_blood_fraction :
        The plate over the matrix: its thick, nucleated epithelium scatters (the white
        half-moon) and hides most blood beneath.
    margin_r, margin_t :
        Keratin with air beneath (the free margin): a white diffuser; below it the dark gap.
    keratin_blue_loss :
        Relative loss of the plate's transmittance at 400 nm (keratin's yellowish cast),
        decaying with a 50 nm scale.
    scatter_factor :
        ``S = scatter_factor · μs'`` of the Kubelka–Munk layer.
    """

    skin_blood_fraction: float = 0.05
    bed_blood_fraction: float = 0.15
    saturation: float = 0.75
    pooled_saturation: float = 0.60
    epidermis_cm: float = 0.006
    melanin_light: float = 0.013
    melanin_dark: float = 0.43
    plate_r: float = 0.10
    plate_t: float = 0.90
    lunula_r: float = 0.45
    lunula_t: float = 0.50
    lunula_blood_fraction: float = 0.03
    margin_r: float = 0.62
    margin_t: float = 0.30
    keratin_blue_loss: float = 0.12
    scatter_factor: float = 0.75

    def melanin_fraction(self, tone: float) -> float:
        """Melanosome volume fraction of skin tone ``tone`` (0 light … 1 dark)."""
        return self.melanin_light + float(np.clip(tone, 0.0, 1.0)) ** 2 * (self.melanin_dark - self.melanin_light)


def dermis_reflectance(sp: Spectra, blood_fraction: float, saturation: float,
                       scatter_factor: float = 0.75) -> np.ndarray:
    """Reflectance spectrum of blood-perfused dermis (or nail bed), semi-infinite."""
    mu_a = blood_fraction * blood_mu_a(sp, saturation) + (1.0 - blood_fraction) * sp.baseline_per_cm
    return kubelka_munk(mu_a, sp.scatter_per_cm, scatter_factor)


def mixed_blood(blood_fraction: float, saturation: float, change: float,
                pooled_saturation: float) -> tuple[float, float]:
    """Blood fraction and saturation after removing ``change`` (fraction of the resting blood;
    negative adds blood pooled at ``pooled_saturation``)."""
    if change >= 0:
        return blood_fraction * (1.0 - min(change, 1.0)), saturation
    added = -change * blood_fraction
    if added <= 0.0:                       # no blood to pool more of
        return blood_fraction, saturation
    return blood_fraction + added, (blood_fraction * saturation + added * pooled_saturation) / (blood_fraction + added)


def skin_reflectance(sp: Spectra, t: TissueOptics, tone: float, blood_change: float = 0.0) -> np.ndarray:
    """Dorsal skin: epidermis with melanin over perfused dermis; ``blood_change`` as in
    :func:`mixed_blood`."""
    b, s = mixed_blood(t.skin_blood_fraction, t.saturation, blood_change, t.pooled_saturation)
    trans = np.exp(-t.melanin_fraction(tone) * sp.melanin_per_cm * t.epidermis_cm)
    return trans * trans * dermis_reflectance(sp, b, s, t.scatter_factor)


def _keratin(sp: Spectra, t: TissueOptics) -> np.ndarray:
    return 1.0 - t.keratin_blue_loss * np.exp(-(sp.wavelength_nm - 400.0) / 50.0)


def nail_reflectance(sp: Spectra, t: TissueOptics, blood_scale: float = 1.0, blood_change: float = 0.0) -> np.ndarray:
    """The clear plate over the nail bed (``blood_scale`` × the bed's blood: the person's
    nail-bed redness)."""
    b, s = mixed_blood(t.bed_blood_fraction * blood_scale, t.saturation, blood_change, t.pooled_saturation)
    return layer_over(t.plate_r, t.plate_t * _keratin(sp, t), dermis_reflectance(sp, b, s, t.scatter_factor))


def lunula_reflectance(sp: Spectra, t: TissueOptics) -> np.ndarray:
    """The plate over the matrix (the lunula)."""
    return layer_over(t.lunula_r, t.lunula_t * _keratin(sp, t),
                      dermis_reflectance(sp, t.lunula_blood_fraction, t.saturation, t.scatter_factor))


def margin_reflectance(sp: Spectra, t: TissueOptics, below: float = 0.05) -> np.ndarray:
    """The free margin: keratin over the dark gap beneath the tip (reflectance ``below``)."""
    return layer_over(t.margin_r * _keratin(sp, t), t.margin_t * _keratin(sp, t), np.full_like(sp.wavelength_nm, below))


@functools.lru_cache(maxsize=None)
def _channel_weights(led: str) -> np.ndarray:
    """(3, n) weights ``g_k P E S_k`` (see the module docstring): ``weights @ R`` is the RGB."""
    if led not in LEDS:
        raise ValueError(f"led must be one of {LEDS}, got {led!r}")
    sp = load_spectra()
    white = sp.led["white"] * sp.sensor                        # (3, n)
    gains = 1.0 / white.sum(axis=1)                            # white-balance for the white LED
    w = sp.led[led] * sp.sensor * gains[:, None]
    return w / w[1].sum()                                      # same green for a perfect white


def camera_rgb(reflectance: np.ndarray, led: str) -> np.ndarray:
    """Camera RGB (white-balanced reflectance, a perfect white = 1 in green) of reflectance
    spectra ``(..., n)`` on :data:`WAVELENGTHS_NM` under ``led``; returns ``(..., 3)``."""
    return np.asarray(reflectance, float) @ _channel_weights(led).T


def led_rgb(led: str) -> np.ndarray:
    """RGB of a perfect white reflector under ``led``: (1, 1, 1) for the white LED."""
    return _channel_weights(led).sum(axis=1)
