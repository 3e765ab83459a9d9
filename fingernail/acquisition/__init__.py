"""Acquisition: the (simulated) calibration rig and its session runner.

Modules (one concern each):

- :mod:`.devices` — Protocols a real driver can implement: ``Flotor``, ``ForceSensor``,
  ``Camera``, ``LedBox``.
- :mod:`.sim` — simulated devices: ``flotor`` (6-DOF rigid body, eqs A.3–A.8), ``sensor``
  (Nano17, eq. A.1), ``contact`` (pad stiffness/damping, friction, slip), ``human`` (the
  subject following the GUI, fatigue) and the synthetic camera (issue 3).
- :mod:`.control` — PIVF force control with nonlinear compensation (eqs 2.4–2.7, Table 2.2).
- :mod:`.rig` — the devices and controller closed at 1 kHz for a batch of rigs (frames).
- :mod:`.grids` — calibration grids, friction cone, regions, region orders (§4.3, C.1).
- :mod:`.trajectory` — ramp-and-hold trajectories, capture rule, fault recovery.
- :mod:`.session` — one session end to end in the data contract (``run_session``).
- :mod:`.characterize` — controller characterisation (steps, tracking, sweeps, margins).
- :mod:`.cli` — ``fingernail-rig grid | session | characterize``.
"""
