"""The controller characterisation beside the dissertation's reported figures (§2.5.1,
figs 2.9–2.14; §A.3, figs A.2–A.3)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from fingernail.study.reference import reported

_AXIS = {"x": "fx", "y": "fy", "z": "fz"}
UNITS = {"settling_s": "s", "overshoot_pct": "%", "max_deviation_N": "N", "force_error_N": "N",
         "angle_error_rad": "rad", "bandwidth_hz": "Hz", "gain_margin": "ratio", "phase_margin_deg": "deg"}


def controller_table(steps: pd.DataFrame, rotating: pd.Series | dict, margins: pd.DataFrame) -> pd.DataFrame:
    """The simulated controller's figures keyed as :mod:`fingernail.study.reference` keys them.

    Parameters
    ----------
    steps
        ``step_metrics.parquet`` of :func:`fingernail.acquisition.characterize.characterize`
        (a row per step test × axis: ``stepped``, ``settling_s``, ``overshoot_pct``,
        ``max_deviation_N``).
    rotating
        The rotating-shear summary (``rms_{x,y,z}_N``, ``rms_angle_rad``).
    margins
        ``margins.parquet`` (a row per direction: ``bandwidth_hz``, ``gain_margin``,
        ``phase_margin_deg``).

    Returns
    -------
    DataFrame
        ``group, measure, simulated``: per step test the slowest settling and the largest
        overshoot of its stepped axes and the largest deviation of the others (also per
        axis); the rotating-shear errors; bandwidth and margins per direction.
    """
    rows = []
    for test, g in steps.groupby("step", sort=False):
        key = f"step_{str(test).lower()}"
        on = g[g["stepped"]]
        off = g[~g["stepped"]]
        rows += [(key, "settling_s", float(on["settling_s"].max())),
                 (key, "overshoot_pct", float(on["overshoot_pct"].max()))]
        if len(off):
            rows.append((f"{key}/others", "max_deviation_N", float(off["max_deviation_N"].max())))
        for r in off.itertuples():
            rows.append((f"{key}/{_AXIS[r.axis]}", "max_deviation_N", float(r.max_deviation_N)))
        for r in on.itertuples():
            rows.append((f"{key}/{_AXIS[r.axis]}", "overshoot_pct", float(r.overshoot_pct)))
    rot = dict(rotating)
    rows += [("rotating_shear/shear", "force_error_N", float(max(rot["rms_x_N"], rot["rms_y_N"]))),
             ("rotating_shear/fz", "force_error_N", float(rot["rms_z_N"])),
             ("rotating_shear", "angle_error_rad", float(rot["rms_angle_rad"]))]
    for r in margins.itertuples():
        d = str(r.direction).lower()
        rows += [(d, "bandwidth_hz", float(r.bandwidth_hz)), (d, "gain_margin", float(r.gain_margin)),
                 (d, "phase_margin_deg", float(r.phase_margin_deg))]
    return pd.DataFrame(rows, columns=["group", "measure", "simulated"])


def controller_comparison(steps: pd.DataFrame, rotating: pd.Series | dict, margins: pd.DataFrame) -> pd.DataFrame:
    """:func:`controller_table` beside the dissertation's values (for reference only):
    ``group, measure, unit, simulated, dissertation, source, note``; the simulated rotating
    errors are RMS (the text does not say whether its bounds are RMS or maximum)."""
    ours = controller_table(steps, rotating, margins)
    rep = reported("controller").rename(columns={"value": "dissertation"})
    merged = ours.merge(rep[["group", "measure", "unit", "dissertation", "source", "note"]], on=["group", "measure"],
                        how="outer")
    order = {g: i for i, g in enumerate(dict.fromkeys(list(ours["group"]) + list(rep["group"])))}
    merged["_o"] = merged["group"].map(order)
    merged = merged.sort_values(["_o", "measure"], kind="stable").drop(columns="_o").reset_index(drop=True)
    merged["simulated"] = merged["simulated"].astype(np.float64)
    merged["unit"] = merged["unit"].fillna(merged["measure"].map(UNITS))
    return merged[["group", "measure", "unit", "simulated", "dissertation", "source", "note"]]
