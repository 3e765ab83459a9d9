"""Device interfaces of the rig (typing Protocols).

The controller, the trajectory runner and the session logic talk to devices only through
these; the simulated devices in :mod:`fingernail.acquisition.sim` implement them, and a
driver for the real hardware (the MLHD API, the Nano17 on a Sensoray S626, a FLEA camera,
the LED boxes) can implement them later without touching the rest.

Arrays follow the simulation's batch convention: component-major ``(k, B)`` for ``B`` rigs
(a real device is ``B = 1``). Units: m, rad, N, N·m; sensor torques in N·mm as eq. A.1.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Flotor(Protocol):
    """Magnetic-levitation haptic device (§2.3.1, §A.1.1)."""

    def read_pose(self) -> np.ndarray:
        """``(B, 6)``: x, y, z [m] and ZYX Euler angles θx, θy, θz [rad]."""

    def read_velocity(self) -> np.ndarray:
        """``(B, 6)``: linear [m/s] and angular [rad/s] velocity."""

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
