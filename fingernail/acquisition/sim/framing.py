"""How the simulated experimenter frames the camera's area of interest (AOI).

A person setting up the camera reads out a window of the sensor that keeps the whole finger —
its outline down to the proximal end of the traced contour, and the nail — in view wherever
the subject can move it during a session, with a small margin. :func:`frame_aoi` does the
same from the finger's *reachable motion*: every combination of a displacement of up to
``reach_mm`` laterally, distally and towards the camera (through
:func:`~fingernail.acquisition.sim.pose.finger_motion_pose`: translation, the turn about the
MCP joint, magnification) stacked on the restraint's largest settling offsets
(:class:`~fingernail.acquisition.sim.pose.PoseParams` ``max_*``).

Reach (documented choice, ``Framing.reach_mm`` = 6 mm): the largest pad deflection a grid
asks for (4 N of shear on a pad at the soft end of the subjects' stiffness, ≈ 1340 N/m:
3 mm), the GUI's ±1 mm dead band the subject lets the flotor wander in (§2.3.2) and one
sudden twitch (2 mm, :class:`~fingernail.acquisition.sim.human.HumanParams`). Measured on
48 simulated sessions (8 study seeds × 3 subjects × both fingers) the finger's displacement
at a capture stayed within 4.8 mm. Beyond the reach the finger may leave the frame; the
registration then sets the image aside with its reason (§ "set aside" in
:mod:`fingernail.registration.sequential`).

The force deformation of the outline (≲ 1 mm) is covered by ``margin_mm``. The window is
rounded outwards to multiples of ``step_px`` (machine-vision cameras set AOIs in steps of
a few pixels) and clipped to the sensor; ``clipped`` records when the sensor is too small
for the reach. On the default 1024×768 sensor that happened to 5 of 2000 simulated subjects
(seeds 0–999, both fingers): the sensor's edge cut the margin at the extreme corner of the
reach, the outline itself passing it by at most 0.09 mm.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from fingernail.acquisition.sim.pose import (FingerMotionParams, FingerPose, PoseParams, compose, finger_motion_pose,
                                             pose_matrix)


@dataclass(frozen=True)
class Framing:
    """The experimenter's framing rule (see the module docstring).

    Attributes
    ----------
    reach_mm :
        How far from where it was placed the finger may move, per axis [mm].
    margin_mm :
        Border kept around the finger's swept outline [mm at the nail].
    step_px :
        The AOI's origin and size are multiples of this [px].
    """

    reach_mm: float = 6.0
    margin_mm: float = 1.0
    step_px: int = 8

    def __post_init__(self) -> None:
        if not (self.reach_mm >= 0 and self.margin_mm >= 0 and self.step_px >= 1):
            raise ValueError(f"framing needs reach_mm ≥ 0, margin_mm ≥ 0 and step_px ≥ 1, got {self}")


@dataclass(frozen=True)
class FramedAoi:
    """The AOI :func:`frame_aoi` chose: ``window`` = ``(x0, y0, w, h)`` in sensor px; ``swept`` =
    the swept outline's bounding box ``(xmin, ymin, xmax, ymax)`` before margin and rounding;
    ``clipped`` = the sensor could not hold the reach on some side."""

    window: tuple[int, int, int, int]
    swept: tuple[float, float, float, float]
    clipped: bool


def reach_poses(reach_mm: float, px_per_mm: float, ref_angle_rad: float, motion: FingerMotionParams,
                restraint: PoseParams) -> list[FingerPose]:
    """Every corner of the reachable motion: displacements in ``{−r, 0, r}³`` composed with the
    restraint's extreme offsets (translations ±``max_px``, rotation ±``max_rad``, scale
    ``exp(±max_scale)``)."""
    r = 1e-3 * reach_mm
    moved = [finger_motion_pose(np.array(d, float), px_per_mm, ref_angle_rad, motion)
             for d in itertools.product((-r, 0.0, r), repeat=3)]
    t = restraint.max_px * restraint.px_scale
    drifts = [FingerPose(tx, ty, th, float(np.exp(ls)))
              for tx, ty, th, ls in itertools.product((-t, t), (-t, t), (-restraint.max_rad, restraint.max_rad),
                                                       (-restraint.max_scale, restraint.max_scale))]
    return [compose(m, d) for m in moved for d in drifts]


def frame_aoi(subject, frame_size: tuple[int, int], framing: Framing, motion: FingerMotionParams | None = None,
              restraint: PoseParams | None = None) -> FramedAoi:
    """The AOI that keeps ``subject``'s finger and nail in view over its reachable motion.

    Parameters
    ----------
    subject :
        A :class:`~fingernail.acquisition.sim.subject.Subject` (its truth contours, reference
        placement and image scale).
    frame_size :
        ``(width, height)`` of the sensor [px].
    framing :
        :class:`Framing`.
    motion, restraint :
        How the finger's displacement shows in the image and the restraint's settling limits
        (defaults if ``None``; ``restraint.px_scale`` should be the camera's finger scale).
    """
    motion = motion or FingerMotionParams()
    restraint = restraint or PoseParams(px_scale=subject.finger_scale)
    W, H = (int(v) for v in frame_size)
    canonical = np.vstack([subject.finger_contour, subject.nail_contour])
    M0 = subject.canonical_to_frame()
    placed = canonical @ M0[:, :2].T + M0[:, 2]
    centre = tuple(subject.ref_centre_xy)
    poses = reach_poses(framing.reach_mm, subject.px_per_mm, subject.ref_angle_rad, motion, restraint)
    mats = np.stack([pose_matrix(p, centre) for p in poses])                  # (P, 2, 3)
    pts = np.einsum("pij,nj->pni", mats[:, :, :2], placed) + mats[:, None, :, 2]
    lo, hi = pts.reshape(-1, 2).min(0), pts.reshape(-1, 2).max(0)
    margin = framing.margin_mm * subject.px_per_mm
    s = framing.step_px
    x0, y0 = (int(np.floor((v - margin) / s) * s) for v in lo)
    x1, y1 = (int(np.ceil((v + margin + 1) / s) * s) for v in hi)
    clipped = x0 < 0 or y0 < 0 or x1 > W or y1 > H
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
    return FramedAoi((x0, y0, x1 - x0, y1 - y0), (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])), clipped)
