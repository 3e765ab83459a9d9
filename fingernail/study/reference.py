"""The dissertation's reported headline figures, for display beside the study's own.

**For reference only.** These are the numbers the dissertation *prints* (chapters 2–5,
appendices A–C). They are shown next to this project's results so that a reader can see
where a reproduction lands; nothing in the pipeline may read them to choose a parameter,
a threshold, a seed or a model (tuning to them would make the comparison meaningless).

How the values were read
------------------------
Every number was copied by hand from the text of the dissertation (T. R. Grieve, University
of Utah, 2014: its body, figure captions and appendix text; no value was read off a plotted
bar). Each row names where it is printed in ``source`` (section, figure,
table). Conventions:

- ``value`` is the printed mean (or the printed bound, see below) and ``ci`` the printed
  ``±`` half-width, ``None`` when the text gives none. The dissertation's figures show
  95 % confidence intervals across subjects (figs 3.18, B.12), so ``ci`` is most likely
  that half-width, but the text rarely says so at the number itself.
- A value the text gives only as a bound ("less than 7 %", "never more than 0.4 N",
  "0.56 ± 0.03 N or less") is stored as the bound, and ``note`` starts with ``upper bound``.
- Where the text contradicts itself (a caption against its paragraph, an abstract against
  its results section, or chapter 2 against chapter 4), every printed version is a row of
  its own and ``note`` names the conflict; where a printed unit or label is evidently wrong
  (a force RMS printed in °, identifiability indices labelled by LED colour) the value is
  kept as printed, the unit as meant, and ``note`` says so.
- Values the dissertation only *draws* (figs 4.6–4.9, 4.12, 4.13's O1–O4, 2.19, 2.21) are
  absent: their text states no significant difference but no number.

``comparison`` keys follow the study's comparisons (``prediction_density``,
``regerror_channel``, …; see :data:`COMPARISONS`) and ``group`` uses the project's
vocabulary (:mod:`fingernail.vocab`): directions ``fx``/``fy``/``fz``/``overall`` (angles
``thx``/``thy``/``thz``), fingers, LEDs, grids, registration variants ``{points}_{channel}``
and ``convert_sides``, and the model registry names; a reported cross is written
``"thumb/fx"``; a data-set size is the number of images (``"cartesian/485"``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import pandas as pd


@dataclass(frozen=True)
class Reported:
    """One figure the dissertation reports.

    Attributes
    ----------
    comparison
        Which comparison it belongs to, e.g. ``"prediction_density"`` (:data:`COMPARISONS`).
    group
        The level within the comparison in the project's vocabulary, e.g. ``"25_rgb"``,
        ``"thumb/fx"``, ``"cylindrical/625"``.
    measure
        What is measured, with its unit in the name where it has one, e.g.
        ``"force_rms_N"``, ``"regerror_rms"``, ``"settling_s"``.
    value
        The printed value (or printed bound; see ``note``).
    ci
        The printed ``±`` half-width, or ``None`` when none is printed.
    unit
        Unit of ``value`` and ``ci`` (``""`` for a pure number).
    source
        Where the dissertation prints it (section, figure, table).
    note
        Anything a reader must know to compare with it: bounds, conflicts, misprints.
    """

    comparison: str
    group: str
    measure: str
    value: float
    ci: float | None
    unit: str
    source: str
    note: str = ""


_UB = "upper bound (text: "
_INTENSITY = "intensity (0-255)"
_CH2_DEG = ("printed as '°' in the text and caption (a misprint: this is a force RMS, in N; "
            "§2.1 and §2.6 give the same figure in N)")
_REG_STANDARD = ("the Standard model's own error ('approximately 1.5 ± 0.3', §3.1/§3.8), from the "
                 "kernel method of §3.5, taken as the figure's 75-point RGB bar (§3.6.1/§3.6.2 do "
                 "not print it); the reduced models' errors are computed differently (Standard "
                 "contours converted to the variant), so the text warns it is no benchmark for them")

REPORTED: tuple[Reported, ...] = (
    # ------------------------------------------------------------------ controller (§2.4–2.6, A.3)
    Reported("controller", "requirement", "settling_s", 0.1, None, "s", "§2.4.1",
             "design goal (2 % settling time of no more than 0.1 s), not a result"),
    Reported("controller", "requirement", "steady_state_error_N", 0.05, None, "N", "§2.4.1",
             "design goal (steady-state error below 0.05 N in any direction), not a result"),
    Reported("controller", "simulation", "settling_s", 0.05, None, "s", "§2.4.4, fig. 2.8",
             _UB + "'settles within 0.05 s'); simulated controller with the linear finger model, "
             "every force direction"),
    Reported("controller", "simulation", "overshoot_pct", 35.0, None, "%", "§2.4.4, fig. 2.8",
             _UB + "'less than 35% overshoot'); simulated controller, every force direction"),
    Reported("controller", "step_fx", "settling_s", 0.2, None, "s", "§2.5.1, fig. 2.9",
             "2 % settling time of Fx after an Fx step"),
    Reported("controller", "step_fx", "overshoot_pct", 7.0, None, "%", "§2.5.1, fig. 2.9",
             _UB + "'less than 7%')"),
    Reported("controller", "step_fx/others", "max_deviation_N", 0.4, None, "N", "§2.5.1, fig. 2.9",
             _UB + "'never deviating by more than 0.4 N'); Fy and Fz together"),
    Reported("controller", "step_fy", "settling_s", 0.25, None, "s", "§2.5.1, fig. 2.10",
             "2 % settling time; the text calls it longer than the 0.1 s goal"),
    Reported("controller", "step_fy", "overshoot_pct", 0.0, None, "%", "§2.5.1, fig. 2.10",
             "'no overshoot'"),
    Reported("controller", "step_fy/fx", "max_deviation_N", 0.5, None, "N", "§2.5.1, fig. 2.10",
             _UB + "'never more than 0.5 N'); the caption gives 0.5 N for both other axes"),
    Reported("controller", "step_fy/fx", "deviation_settling_s", 0.05, None, "s", "§2.5.1, fig. 2.10",
             _UB + "'settling back ... within 0.05 s')"),
    Reported("controller", "step_fy/fz", "max_deviation_N", 0.1, None, "N", "§2.5.1, fig. 2.10",
             _UB + "'oscillating between ± 0.1 N')"),
    Reported("controller", "step_fy/fz", "deviation_settling_s", 0.05, None, "s", "§2.5.1, fig. 2.10",
             _UB + "'settling to the desired value within 0.05 s')"),
    Reported("controller", "step_fz", "settling_s", 0.09, None, "s", "§2.5.1, fig. 2.11",
             "2 % settling time"),
    Reported("controller", "step_fz", "overshoot_pct", 25.0, None, "%", "§2.5.1",
             "the paragraph says 25 %; the caption of fig. 2.11 says 30 % (conflict)"),
    Reported("controller", "step_fz", "overshoot_pct", 30.0, None, "%", "fig. 2.11 (caption)",
             "the caption says 30 %; the paragraph of §2.5.1 says 25 % (conflict)"),
    Reported("controller", "step_fz/others", "max_deviation_N", 0.2, None, "N", "§2.5.1, fig. 2.11",
             "'maximum error of 0.2 N' in Fx and Fy"),
    Reported("controller", "step_fz/others", "deviation_settling_s", 0.05, None, "s", "§2.5.1, fig. 2.11",
             _UB + "'settle back ... within 0.05 s')"),
    Reported("controller", "step_shear", "settling_s", 0.25, None, "s", "§2.5.1, fig. 2.12",
             "2 % settling time, Fx and Fy stepped together"),
    Reported("controller", "step_shear", "overshoot_pct", 30.0, None, "%", "§2.5.1, fig. 2.12",
             "'approximately 30%' in both Fx and Fy"),
    Reported("controller", "step_shear/fz", "max_deviation_N", 0.4, None, "N", "§2.5.1, fig. 2.12",
             _UB + "'never deviating by more than 0.4 N'); Fz during the shear step"),
    Reported("controller", "step_shear/fz", "deviation_settling_s", 0.05, None, "s", "§2.5.1, fig. 2.12",
             _UB + "'settling within 0.05 s')"),
    Reported("controller", "step_all", "settling_s", 0.2, None, "s", "§2.5.1, fig. 2.13",
             _UB + "'settles within 0.2 s'); Fx, Fy and Fz stepped at once"),
    Reported("controller", "step_all/fz", "overshoot_pct", 40.0, None, "%", "§2.5.1, fig. 2.13",
             "the text says 'an overshoot in the z-direction of 40 %' (Fx, Fy: 'smaller', no "
             "number); the caption says 'less than 40 %'"),
    Reported("controller", "summary", "overshoot_pct", 30.0, None, "%", "§2.6",
             _UB + "'overshoot of less than 30% ... in all three directions'); conflicts with "
             "the 30 % (fig. 2.11) and 40 % (fig. 2.13) reported in §2.5.1"),
    Reported("controller", "summary", "settling_s", 0.13, None, "s", "§2.6",
             _UB + "'2% settling time of less than 0.13 s in all three directions'); conflicts "
             "with the 0.2–0.25 s reported for the Fx, Fy, shear and all-axis steps in §2.5.1"),
    Reported("controller", "rotating_shear/shear", "force_error_N", 0.05, None, "N", "§2.5.1, fig. 2.14",
             _UB + "'error of less than 0.05 N'); shear rotating at 1 rad/s at constant normal "
             "force; the text does not say whether the error is RMS or maximum"),
    Reported("controller", "rotating_shear/fz", "force_error_N", 0.05, None, "N", "§2.5.1, fig. 2.14",
             _UB + "'held ... with an error less than 0.05 N'); RMS or maximum not stated"),
    Reported("controller", "rotating_shear", "angle_error_rad", 0.1, None, "rad", "§2.5.1, fig. 2.14",
             _UB + "'0.1 rad'); error of the shear-force angle; RMS or maximum not stated"),
    Reported("controller", "fx", "bandwidth_hz", 1.4, None, "Hz", "§A.3", "closed-loop bandwidth"),
    Reported("controller", "fy", "bandwidth_hz", 1.4, None, "Hz", "§A.3", "closed-loop bandwidth"),
    Reported("controller", "fz", "bandwidth_hz", 7.0, None, "Hz", "§A.3", "closed-loop bandwidth"),
    Reported("controller", "thx", "bandwidth_hz", 32.7, None, "Hz", "§A.3", "closed-loop bandwidth"),
    Reported("controller", "thy", "bandwidth_hz", 31.7, None, "Hz", "§A.3", "closed-loop bandwidth"),
    Reported("controller", "thz", "bandwidth_hz", 12.8, None, "Hz", "§A.3", "closed-loop bandwidth"),
    Reported("controller", "fx", "gain_margin", 6.7, None, "ratio", "§A.3, fig. A.2",
             "printed without unit; read here as a magnitude ratio (not dB)"),
    Reported("controller", "fy", "gain_margin", 3.0, None, "ratio", "§A.3, fig. A.2",
             "printed without unit; read here as a magnitude ratio (not dB)"),
    Reported("controller", "fz", "gain_margin", 10.0, None, "ratio", "§A.3, fig. A.2",
             "lower bound, assumed not measured: the Fz phase never crosses −180° below 100 Hz, "
             "and the text 'assumes that the gain margin is at least 10'"),
    Reported("controller", "thx", "gain_margin", 2.3, None, "ratio", "§A.3, fig. A.3",
             "printed without unit; read here as a magnitude ratio (not dB)"),
    Reported("controller", "thy", "gain_margin", 1.8, None, "ratio", "§A.3, fig. A.3",
             "printed without unit; read here as a magnitude ratio (not dB)"),
    Reported("controller", "thz", "gain_margin", 16.7, None, "ratio", "§A.3, fig. A.3",
             "printed without unit; read here as a magnitude ratio (not dB)"),
    Reported("controller", "fx", "phase_margin_deg", 171.3, None, "deg", "§A.3, fig. A.2"),
    Reported("controller", "fy", "phase_margin_deg", 38.9, None, "deg", "§A.3, fig. A.2"),
    Reported("controller", "fz", "phase_margin_deg", 76.8, None, "deg", "§A.3, fig. A.2",
             "the text gives 76.8°, but the caption of fig. A.2 says 'No phase margin was found "
             "in the F_z plot' (probably meaning no phase crossover, i.e. no gain margin)"),
    Reported("controller", "thx", "phase_margin_deg", 8.0, None, "deg", "§A.3, fig. A.3"),
    Reported("controller", "thy", "phase_margin_deg", 5.8, None, "deg", "§A.3, fig. A.3"),
    Reported("controller", "thz", "phase_margin_deg", 89.4, None, "deg", "§A.3, fig. A.3"),
    # ------------------------------------------------------------------ rig tracking (§2.5.2, §2.6, ch. 5)
    Reported("tracking_sample", "fx", "force_rms_N", 0.06, None, "N", "§2.5.2, fig. 2.15",
             "one sample data set, not an average"),
    Reported("tracking_sample", "fy", "force_rms_N", 0.06, None, "N", "§2.5.2, fig. 2.15",
             "one sample data set, not an average"),
    Reported("tracking_sample", "fz", "force_rms_N", 0.03, None, "N", "§2.5.2, fig. 2.15",
             "one sample data set, not an average"),
    Reported("tracking_sample", "thx", "angle_rms_deg", 0.03, None, "deg", "§2.5.2, fig. 2.15",
             "one sample data set, not an average"),
    Reported("tracking_sample", "thy", "angle_rms_deg", 0.01, None, "deg", "§2.5.2, fig. 2.15",
             "one sample data set, not an average"),
    Reported("tracking_sample", "thz", "angle_rms_deg", 0.1, None, "deg", "§2.5.2, fig. 2.15",
             "one sample data set, not an average"),
    Reported("tracking_force_led", "white", "force_rms_N", 0.057, 0.001, "N", "§2.5.2, fig. 2.16",
             "across the three force directions"),
    Reported("tracking_force_led", "green", "force_rms_N", 0.058, 0.002, "N", "§2.5.2, fig. 2.16",
             "across the three force directions"),
    Reported("tracking_force_grid", "cartesian", "force_rms_N", 0.061, 0.002, "N", "§2.5.2, fig. 2.17",
             "across the three force directions; significantly larger than cylindrical"),
    Reported("tracking_force_grid", "cylindrical", "force_rms_N", 0.054, 0.001, "N", "§2.5.2, fig. 2.17",
             "across the three force directions"),
    Reported("tracking_force_finger", "index", "force_rms_N", 0.054, 0.001, "N", "§2.5.2, fig. 2.18",
             "the three directions are 'approximately equal' at this value on the index finger"),
    Reported("tracking_force_finger", "thumb/fx", "force_rms_N", 0.064, 0.001, "N", "§2.5.2, fig. 2.18"),
    Reported("tracking_force_finger", "thumb/fy", "force_rms_N", 0.055, 0.001, "N", "§2.5.2, fig. 2.18"),
    Reported("tracking_force_finger", "thumb/fz", "force_rms_N", 0.053, 0.001, "N", "§2.5.2, fig. 2.18"),
    Reported("tracking_force_direction", "fz", "force_rms_N", 0.065, 0.002, "N", "§2.6",
             "normal force, all data; exceeds every Fz value implied by figs 2.17–2.18 "
             "(index ≈ 0.054, thumb 0.053 N), so it may not be the same aggregate"),
    Reported("tracking_force_direction", "shear", "force_rms_N", 0.054, 0.001, "N", "§2.6",
             "shear force (Fx and Fy), all data"),
    Reported("tracking_force_direction", "overall", "force_rms_N", 0.05, None, "N", "ch. 5",
             "'an RMS error of 0.05 N in all three directions' (rounded summary)"),
    Reported("tracking_angle_grid", "cartesian/thx", "angle_rms_deg", 0.135, 0.004, "deg", "§2.5.2, fig. 2.20"),
    Reported("tracking_angle_grid", "cartesian/thy", "angle_rms_deg", 0.137, 0.004, "deg", "§2.5.2, fig. 2.20"),
    Reported("tracking_angle_grid", "cylindrical/thx", "angle_rms_deg", 0.104, 0.004, "deg", "§2.5.2, fig. 2.20"),
    Reported("tracking_angle_grid", "cylindrical/thy", "angle_rms_deg", 0.116, 0.004, "deg", "§2.5.2, fig. 2.20"),
    Reported("tracking_angle_direction", "overall", "angle_rms_deg", 0.173, 0.003, "deg", "§2.6",
             "'the three angular directions'; §2.5.2 adds that all angular errors are below "
             "one third of a degree (≈ 2 % of the ±8° range)"),
    # ------------------------------------------------------------------ force prediction by direction
    Reported("prediction_direction", "fx", "force_rms_N", 0.54, 0.02, "N", "§2.5.3, fig. 2.22",
             "EigenNail, chapter 2's data; " + _CH2_DEG),
    Reported("prediction_direction", "fy", "force_rms_N", 0.56, 0.03, "N", "§2.5.3, fig. 2.22",
             "EigenNail, chapter 2's data; " + _CH2_DEG),
    Reported("prediction_direction", "fz", "force_rms_N", 0.56, 0.03, "N", "§2.5.3, fig. 2.22",
             "EigenNail, chapter 2's data; " + _CH2_DEG),
    Reported("prediction_direction", "overall", "force_rms_N", 0.56, 0.03, "N", "§2.1, §2.6",
             "EigenNail, chapter 2's data ('in all directions')"),
    Reported("prediction_direction", "overall", "force_rms_N", 0.56, 0.03, "N", "§3.7, fig. 3.22",
             _UB + "'0.56 ± 0.03 N or less' in each direction); Standard registration, "
             "chapter 3's white-LED data sets (16 subjects × 2 fingers)"),
    Reported("prediction_direction", "overall", "force_rms_N", 0.55, None, "N", "§3.1, §3.8",
             "Standard registration, chapter 3's white-LED data; 'approximately'"),
    Reported("prediction_direction", "overall", "force_rms_N", 0.55, 0.02, "N",
             "§4.1, §4.5.3.1, fig. 4.14, §4.6, ch. 5",
             "the headline: EigenNail, all 64 data sets, 'in all three directions'"),
    Reported("prediction_direction", "overall", "rms_pct_of_range", 9.1, None, "%", "§3.1, §4.1",
             "0.55 N as a share of the force range (§4.1: 'of the normal force range of 6 N')"),
    Reported("prediction_direction", "overall", "rms_pct_of_range", 9.2, None, "%", "§3.8",
             "the same 0.55 N; §3.1 and §4.1 print 9.1 % (0.55 / 6 = 9.17 %)"),
    Reported("prediction_direction", "shear", "rms_pct_of_range", 8.0, None, "%", "§2.6",
             _UB + "'within 8% of the full range of -4 N to +4 N')"),
    Reported("prediction_direction", "fz", "rms_pct_of_range", 10.0, None, "%", "§2.6",
             _UB + "'within 10% of the full range of 0 N to 6 N')"),
    # ------------------------------------------------------------------ force prediction by data-set size
    Reported("prediction_size", "750", "force_rms_N", 0.55, 0.02, "N", "§2.5.4, fig. 2.25",
             "the 'standard model' (750 images); chapter 2 names no grid (750 is the "
             "cylindrical grid's size in §4.5.2.2)"),
    Reported("prediction_size", "625", "force_rms_N", 0.59, 0.02, "N", "§2.5.4, fig. 2.25",
             "not significantly different from 750; conflicts with §4.5.2.2 (625 cylindrical "
             "images: 0.60 ± 0.02 N, significantly larger)"),
    Reported("prediction_size", "500", "force_rms_N", 0.68, 0.02, "N", "§2.5.4, fig. 2.25",
             "significantly larger than 750"),
    Reported("prediction_size", "250", "force_rms_N", 1.00, 0.04, "N", "§2.5.4, fig. 2.25",
             "printed as 'the 250-point model'"),
    Reported("prediction_size", "cartesian/582", "force_rms_N", 0.57, 0.01, "N", "§4.5.2.2, fig. 4.10",
             "the full Cartesian grid; 388, 291 and 194 images are drawn but not quoted"),
    Reported("prediction_size", "cartesian/485", "force_rms_N", 0.62, 0.02, "N", "§4.5.2.2, fig. 4.10",
             "significantly larger than the full grid"),
    Reported("prediction_size", "cylindrical/750", "force_rms_N", 0.55, 0.02, "N", "§4.5.2.2, fig. 4.11",
             "the full cylindrical grid; 500, 375 and 250 images are drawn but not quoted"),
    Reported("prediction_size", "cylindrical/625", "force_rms_N", 0.60, 0.02, "N", "§4.5.2.2, fig. 4.11",
             "significantly larger than the full grid; conflicts with §2.5.4 (625: 0.59 ± 0.02 N, "
             "not significant)"),
    # ------------------------------------------------------------------ force prediction by registration variant
    Reported("prediction_density", "75_rgb", "force_rms_N", 0.55, 0.01, "N", "§3.7, fig. 3.23",
             "overall RMS; the Standard model"),
    Reported("prediction_density", "50_rgb", "force_rms_N", 0.56, 0.01, "N", "§3.7, fig. 3.23", "overall RMS"),
    Reported("prediction_density", "25_rgb", "force_rms_N", 0.56, 0.01, "N", "§3.7, fig. 3.23", "overall RMS"),
    Reported("prediction_density", "15_rgb", "force_rms_N", 0.56, 0.01, "N", "§3.7, fig. 3.23", "overall RMS"),
    Reported("prediction_density", "6_rgb", "force_rms_N", 0.62, 0.02, "N", "§3.7, fig. 3.23",
             "overall RMS; significantly higher than the rest"),
    Reported("prediction_channel", "75_rgb", "force_rms_N", 0.55, 0.01, "N", "§3.7, fig. 3.24",
             "overall RMS; the Standard model"),
    Reported("prediction_channel", "75_gray", "force_rms_N", 0.57, 0.01, "N", "§3.7, fig. 3.24", "overall RMS"),
    Reported("prediction_channel", "75_red", "force_rms_N", 0.57, 0.02, "N", "§3.7, fig. 3.24", "overall RMS"),
    Reported("prediction_channel", "75_green", "force_rms_N", 0.56, 0.01, "N", "§3.7, fig. 3.24", "overall RMS"),
    Reported("prediction_channel", "75_blue", "force_rms_N", 0.56, 0.01, "N", "§3.7, fig. 3.24", "overall RMS"),
    Reported("prediction_shape", "75_rgb", "force_rms_N", 0.55, 0.01, "N", "§3.7, fig. 3.25",
             "overall RMS; the Standard model, significantly lower than both Sides models"),
    Reported("prediction_shape", "sides_rgb", "force_rms_N", 0.60, 0.02, "N", "§3.7, fig. 3.25",
             "'Register Sides'; printed as 'approximately 0.60 ± 0.02 N' for both Sides models"),
    Reported("prediction_shape", "convert_sides", "force_rms_N", 0.60, 0.02, "N", "§3.7, fig. 3.25",
             "'Convert Sides'; printed as 'approximately 0.60 ± 0.02 N' for both Sides models"),
    # ------------------------------------------------------------------ force prediction by LED, grid, model
    Reported("prediction_led", "white", "force_rms_N", 0.55, 0.01, "N", "§4.1",
             "abstract only; §4.5.1.2 / fig. 4.7 give no number and find no significant difference"),
    Reported("prediction_led", "green", "force_rms_N", 0.59, 0.02, "N", "§4.1",
             "abstract only; §4.5.1.2 / fig. 4.7 give no number and find no significant difference"),
    Reported("prediction_grid", "cartesian", "force_rms_N", 0.57, 0.01, "N", "§4.5.2.2, fig. 4.10",
             "the full (582-image) Cartesian grid of the size reduction; fig. 4.9 gives no number"),
    Reported("prediction_grid", "cylindrical", "force_rms_N", 0.55, 0.02, "N", "§4.5.2.2, fig. 4.11",
             "the full (750-image) cylindrical grid of the size reduction; fig. 4.9 gives no number"),
    Reported("prediction_grid", "both", "force_rms_N", 0.57, 0.05, "N", "§4.1",
             _UB + "'less than 0.57 ± 0.05 N in all directions') for both grids"),
    Reported("prediction_model", "eigennail", "force_rms_N", 0.55, 0.02, "N", "§4.5.3.1, fig. 4.14",
             "'approximately 0.55 ± 0.02 N in all three directions'; significantly below all others"),
    Reported("prediction_model", "others_min", "force_rms_N", 0.65, 0.03, "N", "§4.1, §4.5.3.1, fig. 4.14",
             "lower end of 'the other four models' (LSM, Shape, Texture, Appearance Parameters); "
             "the text does not say which model (not LSM, the worst)"),
    Reported("prediction_model", "lsm", "force_rms_N", 2.8, 1.9, "N", "§4.5.3.1, fig. 4.14",
             "upper end of 'the other four models', assigned to LSM because the text calls it "
             "significantly worse than all other models; conflicts with the abstract's 1.30 ± 0.09 N"),
    Reported("prediction_model", "lsm", "force_rms_N", 1.30, 0.09, "N", "§4.1",
             "upper end of the range in the abstract, assigned to LSM as the worst model; "
             "conflicts with §4.5.3.1's 2.8 ± 1.9 N"),
    # ------------------------------------------------------------------ registration error (pixel intensity RMS)
    Reported("regerror_density", "75_rgb", "regerror_rms", 1.5, 0.3, _INTENSITY, "§3.1, §3.8, fig. 3.18",
             _REG_STANDARD),
    Reported("regerror_density", "50_rgb", "regerror_rms", 3.3, 0.7, _INTENSITY, "§3.6.1, fig. 3.18"),
    Reported("regerror_density", "25_rgb", "regerror_rms", 4.0, 0.6, _INTENSITY, "§3.6.1, fig. 3.18",
             "not significantly different from 50 points"),
    Reported("regerror_density", "15_rgb", "regerror_rms", 5.1, 0.8, _INTENSITY, "§3.6.1, fig. 3.18",
             "significantly higher than 50 points"),
    Reported("regerror_density", "6_rgb", "regerror_rms", 6.8, 1.4, _INTENSITY, "§3.6.1, fig. 3.18",
             "significantly higher than 50 points ('approximately 2.7%' of 0–255)"),
    Reported("regerror_channel", "75_rgb", "regerror_rms", 1.5, 0.3, _INTENSITY, "§3.1, §3.8, fig. 3.19",
             _REG_STANDARD),
    Reported("regerror_channel", "75_gray", "regerror_rms", 4.8, 0.9, _INTENSITY, "§3.6.2, fig. 3.19"),
    Reported("regerror_channel", "75_red", "regerror_rms", 4.9, 0.6, _INTENSITY, "§3.6.2, fig. 3.19"),
    Reported("regerror_channel", "75_green", "regerror_rms", 5.5, 0.9, _INTENSITY, "§3.6.2, fig. 3.19"),
    Reported("regerror_channel", "75_blue", "regerror_rms", 6.4, 1.1, _INTENSITY, "§3.6.2, fig. 3.19",
             "no significant difference among the four alternate channels"),
    Reported("regerror_shape", "sides_rgb", "regerror_rms", 4.7, 0.6, _INTENSITY, "§3.6.3",
             "'Register Sides', against the Standard contours converted to the Sides model; no "
             "error is printed for Convert Sides"),
    Reported("regerror_finger", "thumb", "regerror_rms", 1.5, 0.3, _INTENSITY, "§3.5; §B.6, fig. B.12",
             "the Standard model; §3.5 uses the 32 white-LED data sets, §B.6 says it covers all 64 "
             "and prints the same numbers; fig. B.12 is by finger and LED, only fingers are quoted"),
    Reported("regerror_finger", "index", "regerror_rms", 1.4, 0.3, _INTENSITY, "§3.5; §B.6, fig. B.12",
             "the Standard model; see the thumb row on the data sets"),
    # ------------------------------------------------------------------ observability / identifiability
    Reported("observability_grid", "white", "condition_number", 74.0, 12.0, "", "§4.5.2.3",
             "identifiability index I = μ1/μN; the sentence is about 'the two grids' but labels the "
             "values '(white)' and '(green)', so which grid (or LED) each belongs to is unclear; "
             "no significant difference"),
    Reported("observability_grid", "green", "condition_number", 70.0, 7.0, "", "§4.5.2.3",
             "identifiability index I = μ1/μN; labelled '(green)' though the sentence compares "
             "the two grids (see the 'white' row)"),
    Reported("observability_led", "white", "condition_number", 74.0, 12.0, "", "§4.5.2.3",
             "the same values read as by LED (the labels '(white)', '(green)'); see observability_grid"),
    Reported("observability_led", "green", "condition_number", 70.0, 7.0, "", "§4.5.2.3",
             "read as the green LED's; see observability_grid"),
    Reported("observability_grid", "threshold", "condition_number", 100.0, None, "", "§4.5.2.3",
             "criterion, not a result: parameters identifiable when I < 100 (Schröer [70]); fig. "
             "4.13's O1–O4 are drawn but not quoted"),
    # ------------------------------------------------------------------ prediction timing (§3.7)
    Reported("timing_variant", "75_rgb", "predict_ms", 0.63, 0.01, "ms", "§3.7",
             "EigenNail force prediction per image, 100 random images per subject"),
    Reported("timing_variant", "50_rgb", "predict_ms", 0.62, 0.01, "ms", "§3.7", "similar to 75_rgb"),
    Reported("timing_variant", "25_rgb", "predict_ms", 0.62, 0.01, "ms", "§3.7", "similar to 75_rgb"),
    Reported("timing_variant", "15_rgb", "predict_ms", 0.58, 0.01, "ms", "§3.7", "significantly faster"),
    Reported("timing_variant", "6_rgb", "predict_ms", 0.43, 0.01, "ms", "§3.7", "significantly faster"),
    Reported("timing_variant", "75_gray", "predict_ms", 0.67, 0.01, "ms", "§3.7",
             "significantly slower than RGB (the text's own finding, though Gray has a third of "
             "the pixels)"),
    Reported("timing_variant", "75_green", "predict_ms", 0.66, 0.01, "ms", "§3.7",
             "significantly slower than RGB, similar to Gray"),
    Reported("timing_variant", "75_red", "predict_ms", 1.04, 0.02, "ms", "§3.7",
             "significantly slower than RGB, Gray and Green"),
    Reported("timing_variant", "75_blue", "predict_ms", 0.94, 0.02, "ms", "§3.7",
             "significantly slower than RGB, Gray and Green"),
    Reported("timing_variant", "convert_sides", "predict_ms", 0.39, 0.01, "ms", "§3.7",
             "significantly faster than the Standard model"),
    Reported("timing_variant", "sides_rgb", "predict_ms", 0.37, 0.01, "ms", "§3.7",
             "'Register Sides'; significantly faster than the Standard model"),
    # ------------------------------------------------------------------ prior work the dissertation cites
    Reported("prior_work", "rigid", "force_rms_N", 0.3, None, "N", "§1.3.1",
             "cited from [26] (multivariable least squares on scaled-rigid-body registration, "
             "another data set); §1.2/§3.2.1 attribute it to finger motion in the bounding box, "
             "not to coloration; §3.2.1 gives no numbers for the prior registration methods"),
)
"""Every reported figure, in reading order within each comparison."""

UNREPORTED: tuple[str, ...] = (
    "tracking_angle_led",     # fig. 2.19: no significant LED difference, no number
    "tracking_angle_finger",  # fig. 2.21: significant interactions, no number
    "prediction_finger",      # no finger comparison of force prediction is quoted
    "regerror_led",           # fig. 4.6 (and B.12 by LED): no significant difference, no number
    "regerror_grid",          # fig. 4.8: no significant difference, no number
    "timing_model",           # chapter 4 reports no per-model timing
)
"""Comparisons of the study the dissertation makes without printing a number: :func:`reported`
returns an empty table for them."""

COMPARISONS: tuple[str, ...] = (*dict.fromkeys(r.comparison for r in REPORTED), *UNREPORTED)
"""Every comparison key :func:`reported` accepts (those with figures first, in table order)."""

COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(Reported))
"""Columns of :func:`reported`: the fields of :class:`Reported`."""


def reported(comparison: str | None = None) -> pd.DataFrame:
    """The reported figures as a table, for display beside the study's own (never for tuning).

    Parameters
    ----------
    comparison
        Keep only this comparison (one of :data:`COMPARISONS`; those in :data:`UNREPORTED`
        give an empty table); ``None`` for all rows.

    Returns
    -------
    pandas.DataFrame
        One row per :class:`Reported`, columns :data:`COLUMNS`; ``ci`` is NaN where the
        dissertation prints no ``±``.

    Raises
    ------
    ValueError
        If ``comparison`` is not one of :data:`COMPARISONS`.
    """
    if comparison is not None and comparison not in COMPARISONS:
        raise ValueError(f"unknown comparison {comparison!r}; known: {list(COMPARISONS)}")
    rows = [asdict(r) for r in REPORTED if comparison is None or r.comparison == comparison]
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    df["value"] = df["value"].astype(float)
    df["ci"] = pd.to_numeric(df["ci"], errors="coerce").astype(float)
    return df
