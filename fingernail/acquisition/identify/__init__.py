"""Rig identification (§2.4.3, appendix A.2) and controller tuning.

- :mod:`.kinematic` — the static camera/flotor model (A.9–A.13), its Jacobian and the scaled
  Gauss–Newton calibration (Table A.1);
- :mod:`.corners` — tape-corner extraction from a calibration view (Canny + Hough, sub-pixel);
- :mod:`.inertial` — eq. 2.3's regressor and the least-squares inertial identification (Table 2.1);
- :mod:`.experiments` — the experiments on any rig that implements the device interfaces, with
  their tables and figures;
- :mod:`.tuning` — PIVF gains chosen on the identified plant.
"""
