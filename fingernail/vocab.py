"""The one vocabulary of the project: the names every layer must agree on.

Fingers, LED colours, calibration grids and regions, force columns and directions, colour
channels and landmark point sets, the ``{points}_{channel}`` registration variant and the
registration methods without an AAM of their own. The
data contract (:mod:`fingernail.io`), the rig (:mod:`fingernail.acquisition`), the analysis,
the JSON schema of the configuration and the workflow's wildcard constraints all take them
from here (the schema and the constraints are tested against this module).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FINGERS = ("index", "thumb")
LEDS = ("white", "green")
SUBJECT_PATTERN = r"S\d{2,3}"
"""Subject ids: ``S01`` … ``S999``."""

GRID_TYPES = ("cartesian", "cylindrical")
"""Calibration grids (§4.3.2)."""
N_REGIONS = 9
VISITS_PER_REGION = 3
REGION_ORDER_LENGTH = N_REGIONS * VISITS_PER_REGION
"""Trajectories per session: each region visited three times (Table C.1's 27-digit orders)."""
CORE_SHEAR_N = 0.5
"""Region 1, the near-zero-shear core: ``|(Fx, Fy)| <= 0.5 N`` (appendix C.1)."""
WEDGE_START_DEG = -157.5
"""Region 2 starts at this shear angle; regions 2–9 are 45° wedges counter-clockwise (C.1)."""
_REGION_TOL = 1e-9

FORCE_COLUMNS = ("fx_N", "fy_N", "fz_N")
"""Measured force per image in the analysis tables (data frame, N; pressing is Fz < 0)."""
DIRECTIONS = ("fx", "fy", "fz")
"""Force directions as used in column names (``rms_fx_N``, ``err_fy_N``, …)."""

CHANNELS = ("rgb", "gray", "red", "green", "blue")
"""Colour channels an AAM can be built on (§3.6.2); ``red``/``green``/``blue`` are the
single channels of an RGB image."""
RGB = ("red", "green", "blue")
POINT_VARIANTS = ("75", "50", "25", "15", "6", "sides")
"""Landmark point sets (§3.6.1, §3.6.3): 75 is the standard model."""


@dataclass(frozen=True)
class Variant:
    """A registration model, written ``{points}_{channel}``, e.g. ``75_rgb`` (the standard model)."""

    points: str
    channel: str

    def __post_init__(self) -> None:
        if self.points not in POINT_VARIANTS or self.channel not in CHANNELS:
            raise ValueError(f"variant must be {{points}}_{{channel}} with points in {POINT_VARIANTS} "
                             f"and channel in {CHANNELS}, got {self.points!r}_{self.channel!r}")

    @classmethod
    def parse(cls, text: str) -> "Variant":
        """Parse ``"75_rgb"``; ValueError for anything else."""
        points, sep, channel = str(text).partition("_")
        if not sep:
            raise ValueError(f"variant must be {{points}}_{{channel}}, got {text!r}")
        return cls(points, channel)

    def __str__(self) -> str:
        return f"{self.points}_{self.channel}"


STANDARD_VARIANT = Variant("75", "rgb")


def variant_pattern() -> str:
    """Regular expression of every AAM variant name."""
    return f"({'|'.join(POINT_VARIANTS)})_({'|'.join(CHANNELS)})"


PRIOR_METHODS = ("rigid", "harris", "canny", "hand_to_finger")
"""Registration methods before the AAM (§3.2.1): scaled rigid body, Harris and Canny + RANSAC, and the
Hand-to-Finger Transform."""
MARKS_METHOD = "marks_3d"
"""The 2-D-to-3-D registration (§3.2.1): fiducial marks drawn on the finger and a stereo pair
(sessions simulated with ``simulation.fiducial_marks``)."""
REGISTRATION_METHODS = (*PRIOR_METHODS, MARKS_METHOD, "convert_sides", "oracle")
"""Registrations without an AAM of their own: the prior methods (the 2-D-to-3-D one among
them, on sessions with marks); ``convert_sides``, the
standard registration's contours converted to the Sides model (§3.7, fig. 3.25); and
``oracle``, the true contours of a simulated session resampled like the standard landmarks."""
SIDES_VARIANT = Variant("sides", "rgb")


def is_variant(name: str) -> bool:
    """True for an AAM variant ``{points}_{channel}``, False for a registration method."""
    try:
        Variant.parse(name)
    except ValueError:
        return False
    return True


def check_registration(name: str) -> str:
    """``name`` if it is an AAM variant or a registration method, else ValueError."""
    if not is_variant(name) and name not in REGISTRATION_METHODS:
        raise ValueError(f"unknown registration {name!r}: expected a variant {{points}}_{{channel}} "
                         f"(points {POINT_VARIANTS}, channel {CHANNELS}) or a method {REGISTRATION_METHODS}")
    return name


def frame_variant(name: str) -> Variant:
    """The AAM variant whose mean shape and triangulation are the reference frame of the
    registration ``name``: the variant itself; the Sides model for ``convert_sides``; the
    standard model for the other methods (their landmarks are the standard's)."""
    check_registration(name)
    if is_variant(name):
        return Variant.parse(name)
    return SIDES_VARIANT if name == "convert_sides" else STANDARD_VARIANT


def registration_channel(name: str) -> str:
    """The colour channel the registration ``name`` registers on (its kernel error's channel)."""
    return Variant.parse(name).channel if is_variant(name) else "rgb"


def registration_pattern() -> str:
    """Regular expression of every registration name: variants and methods (the workflow's
    ``{variant}`` wildcard constraint)."""
    return f"({variant_pattern()}|{'|'.join(REGISTRATION_METHODS)})"


def region_of(forces: np.ndarray, core_shear_N: float = CORE_SHEAR_N) -> np.ndarray:
    """Calibration region 1–9 of each force ``(…, 3)`` (appendix C.1).

    Region 1: ``|(Fx, Fy)| <= core_shear_N``. Regions 2–9: 45° wedges of the shear angle
    ``θ = atan2(Fy, Fx)``, region 2 = [−157.5°, −112.5°), region 3 = [−112.5°, −67.5°), …,
    region 9 = [157.5°, 202.5°) (θ ≥ 157.5° or θ < −157.5°). Boundaries are taken with a
    1e-9 tolerance so that grid points computed in floating point exactly on the core's edge
    or on a wedge edge fall on the documented side.

    Returns
    -------
    ndarray of int
        ``(n,)`` region numbers (a single force gives one element).
    """
    f = np.atleast_2d(np.asarray(forces, float))
    if f.shape[-1] != 3:
        raise ValueError(f"forces must be (n, 3) Fx, Fy, Fz in N, got shape {np.shape(forces)}")
    mag = np.hypot(f[:, 0], f[:, 1])
    theta = np.degrees(np.arctan2(f[:, 1], f[:, 0]))
    wedge = np.floor(np.mod(theta - WEDGE_START_DEG, 360.0) / 45.0 + 1e-12).astype(int)
    wedge = np.minimum(wedge, N_REGIONS - 2)
    return np.where(mag <= core_shear_N + _REGION_TOL, 1, 2 + wedge)
