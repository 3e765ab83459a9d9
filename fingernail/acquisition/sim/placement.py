"""Placement variability: at the start of every trajectory the subject lifts the
finger and places it again on the plate and in the restraint, never quite where it was.

What a new placement changes, with its nominal spread (standard deviations, drawn per
trajectory from the session's own seed stream):

- **Contact point on the pad** (``contact_sd_mm``: 1.5 mm along the finger, 1.0 mm across;
  a pad contact a few mm long lands within a few mm of where it did). The pressure field under
  the pad moves with it and so does the blanching it causes in the nail bed and skin; the bone
  spreads the load, so the colour pattern moves by ``pattern_follow`` (0.5) of the contact shift.
- **Roll about the finger's axis** (``roll_sd_deg``: 3°). The silhouette of the near-cylindrical
  finger barely changes, while the nail on its top moves sideways by ``nail_height_mm · sin(roll)``
  (6 mm: half the thickness of a 12-mm finger), so more skin shows on one side.
- **Pitch** (``pitch_sd_deg``: 3°) foreshortens the nail by ``1 − cos(pitch)`` (0.14 % at 3°):
  below a pixel at the default scale, so it is only drawn for the record.
- **Seat in the restraint** (``seat_sd_mm``: 0.5 mm, ``seat_sd_deg``: 1.5°): the cradle and strap
  hold the finger, the slack they leave shifts and turns the whole finger in the image.

Torque at the contact is not modelled: the plate's friction allows one, but the dissertation's
sensor frame gives no torque to relate it to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingernail.acquisition.sim.pose import FingerPose


@dataclass(frozen=True)
class PlacementParams:
    """Spread of the finger's placement from one trajectory to the next (module docstring).

    ``enabled`` False: the finger returns exactly to its first placement (the earlier model).
    ``scale`` multiplies every spread (the sensitivity study's knob).
    ``replace_at``: the trajectories before which the finger is lifted and placed anew; None
    (the default) before every one but the first, ``(14,)`` once half way through a session
    (the finger stays where it is in between).
    """

    enabled: bool = True
    scale: float = 1.0
    contact_sd_mm: tuple[float, float] = (1.0, 1.5)    # across (x), along (y) the finger
    pattern_follow: float = 0.5
    roll_sd_deg: float = 3.0
    nail_height_mm: float = 6.0
    pitch_sd_deg: float = 3.0
    seat_sd_mm: float = 0.5
    seat_sd_deg: float = 1.5
    replace_at: tuple[int, ...] | None = None

    def replaces(self, trajectory: int) -> bool:
        """Whether the finger is placed anew before ``trajectory``."""
        return self.replace_at is None or trajectory in self.replace_at


@dataclass(frozen=True)
class Placement:
    """One placement: how the colour pattern and the nail sit relative to the reference.

    Attributes
    ----------
    pattern_shift_px :
        ``(dx, dy)`` shift of the force-colour maps in the canonical patch (whole px: the
        maps are added on pixel slices), +y proximal.
    nail_shift_px :
        Lateral shift of the nail relative to the finger's outline (canonical +x), px.
    seat :
        The whole finger's pose change in the restraint (image px and radians).
    roll_deg, pitch_deg, contact_mm :
        The drawn placement, for the record.
    """

    pattern_shift_px: tuple[int, int] = (0, 0)
    nail_shift_px: float = 0.0
    seat: FingerPose = FingerPose()
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    contact_mm: tuple[float, float] = (0.0, 0.0)


def draw_placement(rng: np.random.Generator, params: PlacementParams, px_per_mm: float,
                   ref_angle_rad: float) -> Placement:
    """A new placement for a subject imaged at ``px_per_mm`` whose canonical patch is turned
    by ``ref_angle_rad`` into the frame (the seat's shift is in image axes)."""
    if not params.enabled or params.scale == 0:
        return Placement()
    k = params.scale
    contact = rng.normal(0.0, 1.0, 2) * np.asarray(params.contact_sd_mm) * k
    roll, pitch = rng.normal(0.0, 1.0, 2) * np.array([params.roll_sd_deg, params.pitch_sd_deg]) * k
    seat_mm = rng.normal(0.0, 1.0, 2) * params.seat_sd_mm * k
    seat_rad = float(np.deg2rad(rng.normal(0.0, params.seat_sd_deg * k)))
    # canonical −y is distal: a contact moved distally (+y in the data frame) moves the pattern to −y
    pattern = np.rint(params.pattern_follow * np.array([contact[0], -contact[1]]) * px_per_mm).astype(int)
    c, s = np.cos(ref_angle_rad), np.sin(ref_angle_rad)
    t = np.array([[c, -s], [s, c]]) @ seat_mm * px_per_mm
    return Placement(pattern_shift_px=(int(pattern[0]), int(pattern[1])),
                     nail_shift_px=float(params.nail_height_mm * np.sin(np.deg2rad(roll)) * px_per_mm),
                     seat=FingerPose(float(t[0]), float(t[1]), seat_rad, 1.0), roll_deg=float(roll),
                     pitch_deg=float(pitch), contact_mm=(float(contact[0]), float(contact[1])))
