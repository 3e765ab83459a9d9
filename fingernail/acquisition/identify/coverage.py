"""Are the identification's 95 % intervals honest? Both identifications on many simulated rigs,
and how often each interval holds the rig's true value.

Each seed draws a rig (:class:`~fingernail.acquisition.sim.hardware.RigHardware`); the inertial
identification runs twice, with the rig's coils (their few-percent ``setForce()`` error, which
eq. 2.3 cannot separate from the inertial parameters: gravity scales a coil gain and the mass
alike) and with exact coils (the model of eq. 2.3 then holds exactly).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.acquisition.identify.experiments import calibration_poses, run_kinematic
from fingernail.acquisition.identify.inertial import TABLE_NAMES, excitation_setpoints, identify_inertial, table_of
from fingernail.acquisition.identify.kinematic import PARAMETER_NAMES
from fingernail.acquisition.sim.fiducial import SimFiducialCamera
from fingernail.acquisition.sim.flotor import ActuatorModel
from fingernail.acquisition.sim.hardware import RigHardware
from fingernail.acquisition.sim.servo import SimServoFlotor
from fingernail.io.atomic import write_csv, write_figure


def coverage_study(out_dir: str | Path, n_seeds: int = 20, n_poses: int = 120, duration_s: float = 80.0,
                   progress: bool = False, first_seed: int = 0) -> pd.DataFrame:
    """One row per (seed, experiment, coils, parameter): estimate, interval, truth, covered.

    Writes ``coverage.csv`` (those rows), ``coverage_summary.csv`` (per parameter: fraction covered,
    mean standardised error and its spread) and ``coverage.png``.
    """
    from fingernail.progress import progress as tqdm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in tqdm(range(first_seed, first_seed + n_seeds), desc="rigs", disable=not progress):
        hw = RigHardware.draw(np.random.default_rng(np.random.SeedSequence([seed, 7])))
        r_servo, r_cam, r_poses, r_traj, r_exact = np.random.default_rng(np.random.SeedSequence([seed, 8])).spawn(5)
        servo = SimServoFlotor(hw.flotor, hw.actuator, r_servo)
        exp = run_kinematic(servo, SimFiducialCamera(hw.kinematic, servo, r_cam), calibration_poses(r_poses, n_poses),
                            truth=hw.kinematic.phi)
        lo, hi = exp.fit.interval()
        for k, name in enumerate(PARAMETER_NAMES):
            t = hw.kinematic.phi[k]
            rows.append({"seed": seed, "experiment": "kinematic", "coils": "rig", "parameter": name,
                         "estimate": exp.fit.phi[k], "std": exp.fit.std[k], "truth": t, "covered": bool(lo[k] <= t <= hi[k])})
        setpoints = excitation_setpoints(r_traj, duration_s)
        for coils, act in (("rig", hw.actuator), ("exact", ActuatorModel())):
            sv = SimServoFlotor(hw.flotor, act, np.random.default_rng(np.random.SeedSequence([seed, 9])))
            lg = sv.run_setpoints(setpoints)
            fit = identify_inertial(lg.pose, lg.command, sv.dt_s)
            lo, hi = fit.interval()
            tv = table_of(hw.flotor)
            for k, name in enumerate(TABLE_NAMES):
                rows.append({"seed": seed, "experiment": "inertial", "coils": coils, "parameter": name,
                             "estimate": fit.table[k], "std": fit.table_std[k], "truth": tv[k],
                             "covered": bool(lo[k] <= tv[k] <= hi[k])})
    table = pd.DataFrame(rows)
    table["z"] = (table.estimate - table.truth) / table["std"]
    write_csv(out / "coverage.csv", table)
    summary = (table.groupby(["experiment", "coils", "parameter"], sort=False)
               .agg(covered=("covered", "mean"), mean_z=("z", "mean"), sd_z=("z", "std"), n=("seed", "size")).reset_index())
    write_csv(out / "coverage_summary.csv", summary)
    _plot(summary, out / "coverage.png", n_seeds)
    return table


def _plot(summary: pd.DataFrame, path: Path, n: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups = list(summary.groupby(["experiment", "coils"], sort=False))
    fig, axs = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 4.5))
    for a, ((exp, coils), g) in zip(np.atleast_1d(axs), groups):
        a.barh(g.parameter, g.covered * 100)
        a.axvline(90, color="k", ls="--", lw=0.8)
        a.axvline(95, color="grey", ls=":", lw=0.8)
        a.set_xlim(0, 100)
        a.invert_yaxis()
        a.set_xlabel(f"95 % intervals holding the truth [% of {n} rigs]")
        a.set_title(f"{exp} ({coils} coils)")
    fig.suptitle("Coverage of the identification's confidence intervals over simulated rigs")
    write_figure(path, fig)
