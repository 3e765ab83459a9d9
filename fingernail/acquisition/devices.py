"""Device interfaces of the rig (typing Protocols).

The trajectory runner (:mod:`.trajectory`), the session runner (:mod:`.session`) and the
controller characterisation (:mod:`.characterize`) talk to the rig only through these; the
simulated devices in :mod:`fingernail.acquisition.sim` implement them, and a driver for the
real hardware (the MLHD API, the Nano17 on a Sensoray S626, a FLEA camera, the LED boxes)
can implement them without touching the rest.

One array layout everywhere: **component-major**, ``(k, B)`` for ``k`` components of ``B``
lanes — a lane is one rig; the simulator runs many independent lanes side by side (the 27
trajectories of a session), a real rig is ``B = 1``. A run of ticks adds a leading axis:
``(n_ticks, k, B)``. Units: m, rad, N, N·m; sensor torques in N·mm (eq. A.1).

Frames: the pose and the coil wrench are in the flotor (world) frame; measured and desired
forces are in the finger's *data frame* (the sensor frame of the index rig; the thumb's rig
stands at 90°, :mod:`fingernail.acquisition.sim.rig`), the frame of every logged and
encoded force.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class TickBlock:
    """What a :class:`ForceRig` reports for a run of ``n`` 1 kHz ticks, per tick and lane.

    Attributes
    ----------
    pose
        ``(n, 6, B)``: flotor x, y, z [m] and ZYX Euler angles θx, θy, θz [rad], flotor frame.
    command
        ``(n, 6, B)``: the coil wrench sent, after the device limits [N, N·m], flotor frame.
    wrench
        ``(n, 6, B)``: the force sensor's reading, data frame: forces [N] (finger on
        plate; pressing gives Fz < 0), torques [N·mm].
    out_of_workspace, saturated
        ``(n, B)``: the flotor left its workspace; the sensor saturated (faults).
    contact_force
        ``(n, 3, B)`` exact force of the finger on the plate, data frame [N] — known to a
        simulated rig only (None otherwise).
    slipping
        ``(n, B)``: the pad slipped on the plate this tick — simulated rigs only (None otherwise).
    finger_displacement
        ``(3, B)``: how far the subject has moved the finger from where it was placed,
        after the last tick, data frame [m] — simulated rigs only (None otherwise).
    """

    pose: np.ndarray
    command: np.ndarray
    wrench: np.ndarray
    out_of_workspace: np.ndarray
    saturated: np.ndarray
    contact_force: np.ndarray | None = None
    slipping: np.ndarray | None = None
    finger_displacement: np.ndarray | None = None

    @property
    def n_ticks(self) -> int:
        return int(self.pose.shape[0])


@runtime_checkable
class ForceRig(Protocol):
    """The flotor under 1 kHz force control with its force sensor and the subject's finger on
    the plate (§2.3–2.4): ``B`` lanes, component-major arrays.

    A driver for the real rig runs the PIVF controller of :mod:`.control` in its servo loop
    (reading :class:`ForceSensor` and :class:`Flotor`, commanding the coils) for every tick
    of :meth:`run`.
    """

    n_lanes: int
    dt_s: float
    finger: str

    def place_finger(self, lanes: np.ndarray, preload_N: float) -> None:
        """Re-levitate the flotor of the selected lanes ``(B,)`` at the workspace centre,
        restart their controller, and have the subject rest the finger on the plate with
        about ``preload_N`` of normal force (the start of a trajectory, the end of a fault)."""

    def run(self, desired_N: np.ndarray, driven: np.ndarray,
            desired_angles_rad: np.ndarray | None = None) -> TickBlock:
        """Run ``n`` ticks towards the desired forces ``(n, 3, B)`` (data frame [N]).

        Stops early, after the first tick on which a ``driven`` lane ``(B,)`` leaves the
        workspace or saturates the sensor (faults of the other lanes do not stop it), so the
        returned block may be shorter than ``n``. ``desired_angles_rad`` ``(n, 3, B)``
        overrides the zero desired flotor angles (angle sweeps).
        """

    def settings(self) -> dict:
        """The rig's parameters as recorded in ``session.json`` (``rig``)."""


@runtime_checkable
class FaultInjection(Protocol):
    """A rig that can be made to fault on purpose (simulated rigs; tests of fault recovery)."""

    def knock(self, lane: int) -> None:
        """Push the flotor of ``lane`` along the plate hard enough to leave the workspace."""


@runtime_checkable
class Flotor(Protocol):
    """Magnetic-levitation haptic device (§2.3.1, §A.1.1)."""

    def read_pose(self) -> np.ndarray:
        """``(6, B)``: x, y, z [m] and ZYX Euler angles θx, θy, θz [rad]."""

    def read_velocity(self) -> np.ndarray:
        """``(6, B)``: linear [m/s] and angular [rad/s] velocity."""

    def command_wrench(self, wrench: np.ndarray) -> np.ndarray:
        """Command the Lorentz-coil wrench ``(6, B)`` = ``[F_m; τ_m]`` (``setForce()``);
        returns the command after the device limits (±20 N, ±4 N·m)."""

    def levitate(self, mask: np.ndarray | None = None) -> None:
        """Lift off / re-levitate the flotor at the workspace centre (after a fault)."""

    def in_workspace(self) -> np.ndarray:
        """``(B,)`` inside the 12 mm sphere and ±8°."""


@runtime_checkable
class ForceSensor(Protocol):
    """Six-axis force/torque sensor (ATI Nano17, §A.1.2)."""

    def read(self) -> np.ndarray:
        """Latest wrench ``(6, B)``: forces [N], torques [N·mm], sensor frame."""

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Re-zero / restart the acquisition of the selected sensors."""


@runtime_checkable
class Camera(Protocol):
    """Colour camera above the nail (§2.3.1)."""

    def capture(self, t_s: float) -> np.ndarray:
        """One RGB frame of the AOI, ``(h, w, 3)`` ``uint8`` or ``uint16``."""

    def settings(self) -> dict:
        """At least ``frame_width``, ``frame_height``, ``aoi`` [x0, y0, w, h] and ``bits``."""


@runtime_checkable
class LedBox(Protocol):
    """Diffuse LED illumination above and behind the finger (white or green, §2.3.1)."""

    @property
    def colour(self) -> str:
        """``"white"`` or ``"green"``."""

    def set_on(self, on: bool) -> None:
        """Switch the box on or off."""


@runtime_checkable
class PoseServo(Protocol):
    """The MLHD under its own pose controller with no finger on the plate — the device the
    identification experiments of §2.4.3 run (``B = 1``; arrays ``(n, 6)``, flotor frame)."""

    dt_s: float

    def run_setpoints(self, setpoints: np.ndarray):
        """Servo through ``setpoints`` ``(n, 6)`` (one per tick); returns a log with at least
        ``pose`` (measured, ``(n, 6)``) and ``command`` (the wrench sent, ``(n, 6)``)."""

    def hold(self, pose: np.ndarray, settle_s: float = 0.5):
        """Move to ``pose`` ``(6,)`` and settle; returns ``(measured pose, true pose or None)``."""


@runtime_checkable
class CalibrationCamera(Protocol):
    """The previously calibrated camera looking at the fiducial tape on the plate (§2.4.3.1)."""

    def capture(self) -> np.ndarray:
        """One frame ``(H, W, 3)`` of the tape at the flotor's current pose."""
