"""ANOVA + Tukey HSD against textbook examples, the study's comparisons, rig tracking RMS and
the controller table."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from statsmodels.stats.multicomp import pairwise_tukeyhsd

from fingernail.evaluation.tracking import TrackingParams, tracking_mask, tracking_rms
from fingernail.io.logs import EVENT_CODES
from fingernail.study.comparisons import (BY_NAME, COMPARISONS, available, conclusion, result_tables,
                                          run_comparison, study_table)
from fingernail.study.controller import controller_table
from fingernail.study.reference import reported
from fingernail.study.stats import anova_tukey, choose_block, compact_letters, tukey_kramer

# Montgomery, Design and Analysis of Experiments, Example 3.1 / 3.7: tensile strength of
# cotton fibre by cotton weight percent (one-way, 5 levels × 5 replicates)
COTTON = {"15": [7, 7, 15, 11, 9], "20": [12, 17, 12, 18, 18], "25": [14, 18, 18, 19, 19],
          "30": [19, 25, 22, 19, 23], "35": [7, 10, 11, 15, 11]}
# Montgomery, Example 4.1: vascular graft, extrusion pressure in blocks of resin batches
# (randomised complete block design, 4 treatments × 6 blocks)
GRAFT = {"8500": [90.3, 89.2, 98.2, 93.9, 87.4, 97.9], "8700": [92.5, 89.5, 90.6, 94.7, 87.0, 95.8],
         "8900": [85.5, 90.8, 89.6, 86.2, 88.0, 93.4], "9100": [82.5, 89.5, 85.6, 87.4, 78.9, 90.7]}


def _cotton():
    return pd.DataFrame([{"w": k, "y": float(v)} for k, vs in COTTON.items() for v in vs])


def _graft():
    return pd.DataFrame([{"p": k, "y": v, "subject": f"S{i + 1:02d}", "finger": "index", "led": "white"}
                         for k, vs in GRAFT.items() for i, v in enumerate(vs)])


def test_one_way_anova_and_tukey_match_the_textbook():
    r = anova_tukey(_cotton(), "y", "w", block=False)
    assert r.design == "between data sets"
    assert r.F() == pytest.approx(14.76, abs=0.01)
    assert r.df() == 4 and r.df_resid == 20
    assert r.mse == pytest.approx(8.06, abs=0.001)
    assert r.p() < 1e-4
    not_different = {frozenset(p) for p in (("15", "35"), ("20", "25"), ("25", "30"), ("20", "35"))}
    for row in r.tukey.itertuples():
        assert row.reject == (frozenset((row.group1, row.group2)) not in not_different), row
    letters = dict(zip(r.groups["factor"], r.groups["letters"]))
    assert letters == {"30": "a", "25": "ab", "20": "bc", "35": "cd", "15": "d"}


def test_blocked_anova_and_tukey_match_the_textbook():
    r = anova_tukey(_graft(), "y", "p")
    assert r.design.startswith("blocked by data set")
    assert r.F() == pytest.approx(8.11, abs=0.01)
    assert r.p() == pytest.approx(0.0019, abs=0.0002)
    assert r.F("block") == pytest.approx(5.25, abs=0.01)
    assert r.df_resid == 15 and r.mse == pytest.approx(7.33, abs=0.01)
    rejected = {frozenset((a, b)) for a, b, x in zip(r.tukey.group1, r.tukey.group2, r.tukey.reject) if x}
    assert rejected == {frozenset(("8500", "9100")), frozenset(("8700", "9100"))}
    # without the block the treatment effect drowns in the batch variation
    assert anova_tukey(_graft(), "y", "p", block=False).p() > 0.01


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(2, 7), min_size=2, max_size=5), st.integers(0, 2**31 - 1))
def test_tukey_kramer_equals_statsmodels_on_unbalanced_one_way_data(sizes, seed):
    rng = np.random.default_rng(seed)
    labels = [f"g{i}" for i in range(len(sizes))]
    y = np.concatenate([rng.normal(i * 0.5, 1.0, n) for i, n in enumerate(sizes)])
    g = np.repeat(labels, sizes)
    ref = pairwise_tukeyhsd(y, g)
    ours = anova_tukey(pd.DataFrame({"y": y, "g": g}), "y", "g", block=False).tukey
    np.testing.assert_allclose(ours["meandiff"], ref.meandiffs, atol=1e-12)
    np.testing.assert_allclose(ours["p_adj"], ref.pvalues, atol=2e-3)
    np.testing.assert_allclose(ours[["lower", "upper"]].to_numpy(), ref.confint, atol=1e-6)
    assert list(ours["reject"]) == list(ref.reject) or np.any(np.abs(ref.pvalues - 0.05) < 2e-3)


def test_tukey_kramer_without_residual_variance_is_empty():
    assert tukey_kramer(["a", "b"], np.array([1.0, 2.0]), np.array([3, 3]), 0.0, 4).empty


def test_compact_letters_share_a_letter_only_when_not_different():
    labels = ["A", "B", "C", "D"]
    means = [4.0, 3.0, 2.0, 1.0]
    differ = {frozenset(("A", "C")), frozenset(("A", "D")), frozenset(("B", "D"))}
    letters = compact_letters(labels, means, differ)
    assert letters == {"A": "a", "B": "ab", "C": "bc", "D": "c"}
    for a in labels:
        for b in labels:
            if a != b:
                assert bool(set(letters[a]) & set(letters[b])) == (frozenset((a, b)) not in differ)


def test_block_is_the_data_set_or_the_subject_or_none():
    rows = [{"subject": s, "finger": f, "led": "white", "level": lv, "y": 1.0}
            for s in ("S01", "S02") for f in ("index", "thumb") for lv in ("a", "b")]
    assert choose_block(pd.DataFrame(rows), ["level"])[0] == "dataset"
    # a factor varying between data sets but within subjects (finger) blocks by subject
    assert choose_block(pd.DataFrame(rows), ["finger"])[0] == "subject"
    # a level only some subjects have (a grid drawn per data set): no block
    uneven = [r for r in rows if not (r["subject"] == "S02" and r["finger"] == "index")]
    uneven = [dict(r, grid="cartesian" if r["subject"] == "S01" else "cylindrical") for r in uneven]
    assert choose_block(pd.DataFrame(uneven), ["grid"])[0] is None


def test_one_level_or_confounded_factors_are_reported_untested():
    one = anova_tukey(pd.DataFrame({"g": ["a"] * 4, "y": [1.0, 2, 3, 4]}), "y", "g")
    assert not one.tested and one.design.startswith("one level")
    # the factor is the subject: nothing left to separate them
    d = pd.DataFrame({"g": ["a", "a", "b", "b"], "h": ["x", "y", "x", "x"], "y": [1.0, 2, 3, 4]})
    r = anova_tukey(d, "y", "g", by="h", block=False)
    assert r.tested and "factor:by" not in set(r.anova["term"])  # empty cell: interaction dropped


# ---------------------------------------------------------------------------- rig tracking

def _log(n=20000, dt=1e-3, amplitude=0.03, angle=0.02, seed=0):
    t = np.arange(n) * dt
    fd = np.stack([np.sin(t), np.cos(t), -2 - np.sin(0.5 * t)], axis=1)
    err = amplitude * np.sin(2 * np.pi * 5 * t)
    log = pd.DataFrame({"t_s": t, "trajectory": np.ones(n, int), "event": np.zeros(n, int)})
    for j, a in enumerate("xyz"):
        log[f"fd_{a}_N"] = fd[:, j]
        log[f"fs_{a}_N"] = fd[:, j] + err
        log[f"th{a}_deg"] = angle
    return log


def test_tracking_rms_of_a_known_error():
    r = tracking_rms(_log(amplitude=0.03, angle=0.02))
    for d in ("fx", "fy", "fz", "overall"):
        assert r[f"force_rms_{d}_N"] == pytest.approx(0.03 / np.sqrt(2), rel=1e-3)
    for d in ("thx", "thy", "thz"):
        assert r[f"angle_rms_{d}_deg"] == pytest.approx(0.02, rel=1e-9)
    assert r["n_ticks"] == 20000 and r["n_excluded"] == 0


def test_tracking_leaves_out_faults_and_the_windows_around_them():
    log = _log()
    # a fault at t = 5 s after 0.5 s of growing error, then reset and resume 2 s later
    bad = (log.t_s > 4.6) & (log.t_s < 5.0)
    log.loc[bad, "fs_x_N"] += 5.0
    log.loc[np.isclose(log.t_s, 5.0), "event"] = EVENT_CODES["fault_workspace"]
    log.loc[np.isclose(log.t_s, 7.0), "event"] = EVENT_CODES["reset"]
    transient = (log.t_s > 7.0) & (log.t_s < 7.4)
    log.loc[transient, "fs_z_N"] += 3.0
    log.loc[transient, "thz_deg"] = 4.0
    clean = tracking_rms(_log())
    r = tracking_rms(log, TrackingParams(pre_fault_s=0.5, settle_s=0.5))
    assert r["force_rms_fx_N"] == pytest.approx(clean["force_rms_fx_N"], rel=0.02)
    assert r["force_rms_fz_N"] == pytest.approx(clean["force_rms_fz_N"], rel=0.02)
    assert r["angle_rms_thz_deg"] == pytest.approx(0.02)
    assert r["n_excluded"] == pytest.approx(1000, abs=4)  # 0.5 s before the fault, 0.5 s after the reset
    # without the windows, the instability and the transient count
    assert tracking_rms(log, TrackingParams(0.0, 0.0))["force_rms_fx_N"] > 10 * clean["force_rms_fx_N"]
    # a window never reaches into another trajectory
    other = log.copy()
    other.loc[other.t_s < 5.0, "trajectory"] = 2
    mask = tracking_mask(other, TrackingParams(pre_fault_s=0.5, settle_s=0.0))
    assert mask[(other.trajectory == 2).to_numpy()].all()


def test_tracking_without_tracking_ticks_is_an_error():
    log = _log(n=100)
    log["event"] = EVENT_CODES["rest"]
    with pytest.raises(ValueError, match="no tracking ticks"):
        tracking_rms(log)
    with pytest.raises(ValueError, match="fd_x_N"):
        tracking_rms(log.drop(columns="fd_x_N"))


# ----------------------------------------------------------------------- study comparisons

def _study_inputs(seed=0, n_subjects=4, led_effect=0.0):
    rng = np.random.default_rng(seed)
    regs, models, track, sets = [], [], [], []
    for s in range(n_subjects):
        subject = f"S{s + 1:02d}"
        for finger in ("index", "thumb"):
            for led in ("white", "green"):
                base = 0.07 + 0.01 * rng.normal() + (led_effect if led == "green" else 0.0)
                key = {"subject": subject, "finger": finger, "led": led}
                sets.append(key | {"grid": "cartesian" if (s + (finger == "thumb")) % 2 else "cylindrical",
                                   "n_images": 800})
                for reg, extra in (("75_rgb", 0.0), ("6_rgb", 0.03), ("rigid", 0.06)):
                    row = key | {"registration": reg, "regerror_rms": 1.5 + rng.normal(0, 0.1),
                                 "regerror_standard_rms": 1.6, "landmark_rms_median_px": 0.5, "n_failed": 0}
                    for d in ("fx", "fy", "fz", "overall"):
                        row[f"eigennail_rms_{d}_N"] = base + extra + 0.002 * rng.normal()
                    regs.append(row)
                for m, extra in (("eigennail", 0.0), ("lsm", 0.05)):
                    models.append(key | {"model": m, "variant": "75_rgb",
                                         **{f"rms_{d}_N": base + extra + 0.002 * rng.normal()
                                            for d in ("fx", "fy", "fz", "overall")}})
                track.append(key | {f"force_rms_{d}_N": 0.03 + 0.001 * rng.normal() for d in ("fx", "fy", "fz")}
                             | {f"angle_rms_{d}_deg": 0.02 for d in ("thx", "thy", "thz")})
    return (pd.DataFrame(regs), pd.DataFrame(models), pd.DataFrame(track), pd.DataFrame(sets))


def _table(**kw):
    regs, models, track, sets = _study_inputs(**kw)
    return study_table(regs, models, tracking=track, datasets=sets)


def test_study_table_is_tidy_with_every_factor():
    t = _table()
    assert list(t.columns) == ["subject", "finger", "led", "grid", "n_images", "registration", "registration_group",
                               "model", "size_fraction", "direction", "measure", "value"]
    groups = t.dropna(subset=["registration"]).groupby("registration")["registration_group"].first().to_dict()
    assert groups == {"75_rgb": "standard", "6_rgb": "point density", "rigid": "methods"}
    force = t[t.measure == "force_rms_N"]
    # 16 data sets × (2 models on the standard + 2 compared registrations) × 4 directions
    assert len(force) == 16 * 4 * 4
    assert set(t.measure) >= {"force_rms_N", "regerror_rms", "tracking_force_rms_N", "tracking_angle_rms_deg"}
    assert t["grid"].notna().all()
    assert not t.duplicated(["subject", "finger", "led", "registration", "model", "size_fraction", "direction",
                             "measure"]).any()


def test_study_table_refuses_a_measure_listed_twice():
    regs, models, track, sets = _study_inputs()
    with pytest.raises(ValueError, match="measured twice"):
        study_table(regs, pd.concat([models, models]), tracking=track, datasets=sets)


def test_comparisons_find_a_real_effect_and_no_false_one():
    t = _table(led_effect=0.02)
    led = run_comparison(t, BY_NAME["prediction_led"]).strata[None]
    assert led.design.startswith("blocked by subject") and led.p() < 0.001
    line = conclusion(run_comparison(t, BY_NAME["prediction_led"]))
    assert "significant difference between the LEDs" in line and "no significant" not in line.split(";")[0]
    same = run_comparison(_table(led_effect=0.0), BY_NAME["tracking_force_led"])
    assert same.strata[None].p() > 0.01
    assert "no significant difference between the LEDs" in conclusion(same)
    model = run_comparison(t, BY_NAME["prediction_model"]).strata[None]
    assert model.design.startswith("blocked by data set") and model.p() < 1e-6


def test_a_measure_that_never_varies_is_said_to_be_untestable_not_equal():
    """A rig without a flotor tracks no angles: every value 0, F undefined — the line must not
    claim "no significant difference"."""
    t = _table()
    t.loc[t.measure == "tracking_angle_rms_deg", "value"] = 0.0
    line = conclusion(run_comparison(t, BY_NAME["tracking_angle_led"]))
    assert "not testable (the measure is the same in every data set)" in line
    assert "significant difference" not in line


def test_every_available_comparison_runs_and_tabulates():
    t = _table()
    comps = available(["75_rgb", "6_rgb", "rigid"], ["eigennail", "lsm"], ["eigennail"])
    names = [c.name for c in comps]
    assert "prediction_density" in names and "prediction_method" in names
    assert "prediction_channel" not in names  # only the standard of its levels is configured
    results = [run_comparison(t, c) for c in comps]
    tables = result_tables(results)
    assert set(tables["anova"]["comparison"]) <= set(names)
    assert {"comparison", "stratum", "design", "factor", "by", "mean", "ci", "n", "letters"} <= set(tables["groups"])
    for r in results:
        assert conclusion(r).startswith(f"**{r.comparison.title}**")


def test_draw_comparisons_writes_each_figure_by_chapter_and_names_an_unknown_one(tmp_path):
    from fingernail.io.atomic import write_parquet
    from fingernail.workflow.statistics import comparison_figure_name, draw_comparisons

    table = tmp_path / "table.parquet"
    write_parquet(table, _table())
    comps = available(["75_rgb", "6_rgb", "rigid"], ["eigennail", "lsm"], ["eigennail"])
    names = list({c.chapter: c.name for c in comps}.values())        # one comparison per chapter
    assert len(names) == 3
    out = tmp_path / "figures" / "comparisons"
    results = draw_comparisons(str(table), names, str(out))
    assert [r.comparison.name for r in results] == names
    written = sorted(str(p.relative_to(out)) for p in out.rglob("*.png"))
    assert written == sorted(comparison_figure_name(n) for n in names) == sorted(
        f"chapter{BY_NAME[n].chapter}/{n}.png" for n in names)
    assert all((out / w).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for w in written)
    with pytest.raises(ValueError, match="unknown comparison.*no_such_comparison"):
        draw_comparisons(str(table), ["no_such_comparison"], str(tmp_path / "none"))
    assert not (tmp_path / "none").exists()


def test_comparisons_need_their_model():
    names = {c.name for c in available(["75_rgb", "6_rgb"], ["lsm"], ["lsm"])}
    assert "prediction_density" not in names and "prediction_led" not in names
    assert "tracking_force_led" in names
    assert len({c.name for c in COMPARISONS}) == len(COMPARISONS)


# ------------------------------------------------------------------------------ controller

def test_controller_table_uses_the_reference_keys():
    steps = pd.DataFrame([{"step": s, "axis": a, "stepped": a in on, "settling_s": 0.2, "overshoot_pct": 10.0,
                           "max_deviation_N": 0.1 if a not in on else 1.0}
                          for s, on in (("Fx", "x"), ("Fy", "y"), ("Fz", "z"), ("shear", "xy"), ("all", "xyz"))
                          for a in "xyz"])
    margins = pd.DataFrame([{"direction": d, "bandwidth_hz": 10.0, "gain_margin": 3.0, "phase_margin_deg": 45.0}
                            for d in ("Fx", "Fy", "Fz", "thx", "thy", "thz")])
    ours = controller_table(steps, {"rms_x_N": 0.01, "rms_y_N": 0.02, "rms_z_N": 0.003, "rms_angle_rad": 0.01},
                            margins)
    keys = set(zip(ours.group, ours.measure))
    rep = reported("controller")
    measured = {(g, m) for g, m in zip(rep.group, rep.measure)
                if g not in ("requirement", "simulation", "summary") and m != "deviation_settling_s"}
    assert measured <= keys, measured - keys
    assert ours.set_index(["group", "measure"]).loc[("rotating_shear/shear", "force_error_N"), "simulated"] == 0.02
