"""What the subject's display draws (dissertation §2.3.2, fig. 2.4), and what a subject reads off it.

Two rigs, two displays: the maglev's workspace (below), and the fixed force sensor's forces
(:func:`force_view`: the target and the current force, normal as a bar and shear as a point
in the friction cone).

The display is a pure function of the flotor's position ``p = (x, y, z)``:

- the white L-shaped cross-hairs at the workspace origin and the white circle of the
  workspace's largest radius ``R = 12 mm`` (its cross-section at ``z = 0``);
- L-shaped cross-hairs at the flotor's ``(x, y)``;
- a circle centred at the origin of the workspace's cross-section at the current height,
  radius ``√(R² − z²)`` (none once ``|z| ≥ R``);
- cross-hairs and circle green for ``|z| ≤ 1 mm``, red above, magenta below.

The page draws exactly these numbers (:func:`display_view`, sent by the session's feed), and
the simulated subject steers by :func:`subject_reading` of the same view: ``x`` and ``y``
from the cross-hairs, the size of ``z`` from the circle's radius and its sign from the
colour. Inside the green band the circle is within 0.04 mm of the white one, which nobody
can tell apart, so the reading there is ``z = 0``: the green band is the subject's dead
band in ``z`` (as §2.3.2 intends it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WORKSPACE_RADIUS_M = 12e-3
"""Radius of the flotor's spherical workspace (§2.3.1): the white circle."""
LEVEL_BAND_M = 1e-3
"""The green band ``|z| ≤ 1 mm`` (§2.3.2)."""
COLOURS = ("green", "red", "magenta")
"""Colour names by code: level, above (z > 1 mm), below (z < −1 mm)."""
GREEN, RED, MAGENTA = 0, 1, 2


@dataclass(frozen=True)
class DisplayView:
    """What the display shows for one or more flotor positions (arrays of one shape).

    Attributes
    ----------
    x_m, y_m
        Where the flotor's cross-hairs are drawn [m].
    radius_m
        Radius of the coloured circle [m]; 0 when the flotor is at or beyond ``|z| = R``.
    colour
        Colour code of cross-hairs and circle (:data:`COLOURS`).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    radius_m: np.ndarray
    colour: np.ndarray

    def as_dict(self, index: int | tuple = ()) -> dict:
        """One view's drawing instructions in millimetres (what the page receives)."""
        return {"kind": "workspace", "x_mm": round(float(self.x_m[index]) * 1e3, 4), "y_mm": round(float(self.y_m[index]) * 1e3, 4),
                "radius_mm": round(float(self.radius_m[index]) * 1e3, 4),
                "colour": COLOURS[int(self.colour[index])]}


def display_view(position_m: np.ndarray) -> DisplayView:
    """The display for flotor positions ``(3, …)`` [m] (fig. 2.4).

    Parameters
    ----------
    position_m
        ``(3,)`` or ``(3, B)``: x, y, z of the flotor in its own frame [m].

    Returns
    -------
    DisplayView
        Arrays of shape ``position_m.shape[1:]``.
    """
    p = np.asarray(position_m, dtype=np.float64)
    if p.shape[:1] != (3,):
        raise ValueError(f"positions must be (3, ...), got shape {p.shape}")
    z = p[2]
    radius = np.sqrt(np.maximum(WORKSPACE_RADIUS_M ** 2 - z * z, 0.0))
    colour = np.where(z > LEVEL_BAND_M, RED, np.where(z < -LEVEL_BAND_M, MAGENTA, GREEN)).astype(np.int8)
    return DisplayView(p[0].copy(), p[1].copy(), radius, colour)


def subject_reading(view: DisplayView) -> np.ndarray:
    """The flotor position ``(3, …)`` [m] a subject reads off the display.

    ``x, y`` where the cross-hairs are; ``|z| = √(R² − r²)`` from the circle's radius ``r``,
    upward when red, downward when magenta, and 0 when green (see the module docstring).
    Once the circle has vanished (``|z| ≥ R``) the reading is ``±R``.
    """
    r = np.asarray(view.radius_m, dtype=np.float64)
    height = np.sqrt(np.maximum(WORKSPACE_RADIUS_M ** 2 - r * r, 0.0))
    sign = np.where(view.colour == RED, 1.0, np.where(view.colour == MAGENTA, -1.0, 0.0))
    return np.stack([np.asarray(view.x_m, float), np.asarray(view.y_m, float), sign * height])


def force_view(measured_N: np.ndarray, target_N: np.ndarray, mu: float = 2.0 / 3.0) -> dict:
    """What the fixed force sensor's display draws: the measured force and the target (data
    frame, N; pressing is F_z < 0).

    The normal force ``−F_z`` is a bar with the target's level marked; the shear ``(F_x, F_y)``
    is a point in the plane of shear, with the target's point and the friction cone's section
    ``μ · normal`` at the target's normal force (μ = 2/3, the calibration grid's, §2.5.1). A
    subject reads the numbers as drawn: the simulated subject
    (:class:`~fingernail.acquisition.sim.press.FixedSensorRig`) acts on the measured force and
    the target exactly, a reaction time late.
    """
    f = np.asarray(measured_N, float).reshape(3)
    t = np.asarray(target_N, float).reshape(3)
    return {"kind": "force", "normal_N": round(float(-f[2]), 4), "target_normal_N": round(float(-t[2]), 4),
            "shear_N": [round(float(f[0]), 4), round(float(f[1]), 4)],
            "target_shear_N": [round(float(t[0]), 4), round(float(t[1]), 4)],
            "cone_radius_N": round(float(mu * max(-t[2], 0.0)), 4)}
