"""The simulated rig's hardware as built: one draw per study, shared by all its sessions.

A lab has one rig (the thumb's mount stands the same MLHD at 90°, §2.3.1), so its flotor, coils,
camera mount and fiducial tape are drawn once from the study seed (``derive_rng(seed, "rig",
"hardware")``) and every session, identification and characterisation of the study uses them.

- flotor: Table 2.1 ± its one-sigma uncertainties (× ``RigParams.inertial_error_scale``);
- coils: the ``setForce()`` gain and coupling errors of :class:`~fingernail.acquisition.sim.flotor.ActuatorModel`;
- static geometry: camera pose and tape corners (:class:`~fingernail.acquisition.sim.fiducial.KinematicTruth`),
  z_s the flotor's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingernail.acquisition.sim.fiducial import FiducialParams, KinematicTruth
from fingernail.acquisition.sim.flotor import ActuatorModel, FlotorParams, perturbed_params


@dataclass(frozen=True)
class RigHardware:
    """The true (as-built) parameters of a simulated rig."""

    flotor: FlotorParams
    actuator: ActuatorModel
    kinematic: KinematicTruth

    @classmethod
    def draw(cls, rng: np.random.Generator, nominal: FlotorParams = FlotorParams(), inertial_error_scale: float = 1.0,
             actuator_gain_error: float = 0.03, actuator_coupling_error: float = 0.003,
             fiducial: FiducialParams = FiducialParams()) -> "RigHardware":
        """Draw a rig (flotor, then coils, then geometry, each from its own stream)."""
        r_flotor, r_coils, r_geometry = rng.spawn(3)
        flotor = perturbed_params(nominal, r_flotor, inertial_error_scale)
        actuator = ActuatorModel.random(r_coils, actuator_gain_error, actuator_coupling_error)
        return cls(flotor=flotor, actuator=actuator, kinematic=KinematicTruth.draw(r_geometry, flotor.z_s_m, fiducial))


def study_hardware(study_seed: int, rig_params=None) -> RigHardware:
    """The hardware of the study's rig (see the module docstring); ``rig_params`` a
    :class:`~fingernail.acquisition.sim.rig.RigParams` (default settings if None)."""
    from fingernail.acquisition.sim.rig import RigParams
    from fingernail.seeds import derive_rng

    p = rig_params or RigParams()
    return RigHardware.draw(derive_rng(study_seed, "rig", "hardware"), p.nominal, p.inertial_error_scale,
                            p.actuator_gain_error, p.actuator_coupling_error)
