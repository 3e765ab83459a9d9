"""Acquisition: the calibration rig and its session runner (simulated devices in :mod:`.sim`).

Device-agnostic modules, which talk to the rig only through :mod:`.devices`:

- :mod:`.devices` — the Protocols a driver implements: ``ForceRig`` (flotor + sensor under
  1 kHz force control, run in blocks of ticks), ``FaultInjection``, ``Flotor``,
  ``ForceSensor``, ``Camera``, ``LedBox``; one array layout, component-major ``(k, B)``.
- :mod:`.control` — PIVF force control with nonlinear compensation (eqs 2.4–2.7, Table 2.2).
- :mod:`.grids` — calibration grids, friction cone, region orders (§4.3, C.1).
- :mod:`.trajectory` — ramp-and-hold trajectories, capture rule, fault recovery.
- :mod:`.session` — one session end to end in the data contract (``record_session``).
- :mod:`.characterize` — controller characterisation (steps, tracking, sweeps, margins).
- :mod:`.cli` — ``fingernail-rig grid | session | characterize``.

Simulated (:mod:`.sim`): the rig (``rig``, its compiled ``kernels``; ``flotor``, eqs A.3–A.8;
``sensor``, Nano17, eq. A.1; ``contact``; ``human``, the subject following the GUI), the
synthetic camera (``subject``, ``perfusion``, ``pose``, ``camera``), the camera and LED box
devices, the simulated annotator, and ``session`` (a simulated session with its truth).
"""
