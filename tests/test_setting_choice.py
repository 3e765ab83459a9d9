"""Choosing registration settings by measures a lab has (fingernail.study.setting_choice)."""

import numpy as np
import pandas as pd
import pytest

from fingernail.registration.sequential import RegistrationParams
from fingernail.study.setting_choice import RegistrationSettings, choice_table, kendall_tau, markdown_table


def test_one_setting_changed_at_a_time():
    base = RegistrationSettings("smoothing_spline", 6.0, RegistrationParams())
    assert base.with_value("interpolation", "linear").interpolation == "linear"
    assert base.with_value("snap_radius_px", 0.0).snap_radius_px == 0.0
    assert base.with_value("max_search_pixels", None).registration.fit.max_pixels is None
    assert base.with_value("kernel_rounds", 2).registration.kernel_rounds == 2
    assert base.with_value("kernel_rounds", 0) == base
    with pytest.raises(ValueError, match="unknown setting"):
        base.with_value("snap", 3)


def test_kendall_tau_of_agreeing_opposite_and_unrelated_orders():
    assert kendall_tau([1, 2, 3], [10, 20, 30]) == pytest.approx(1.0)
    assert kendall_tau([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0)
    assert np.isnan(kendall_tau([1, np.nan], [1, 2]))


def _results(kernel_follows_truth: bool) -> pd.DataFrame:
    rows = []
    rng = np.random.default_rng(0)
    for d in ("S01/index_white", "S01/thumb_green", "S02/index_green"):
        truth = {"0": 2.0, "3": 1.5, "6": 1.0}
        for v, t in truth.items():
            kernel = 10 + t + rng.normal(0, 0.01) if kernel_follows_truth else 10 - t
            rows.append({"dataset": d, "setting": "snap_radius_px", "value": v, "kernel_error": kernel,
                         "eigennail_rms_N": 0.1 + 0.01 * t, "landmark_median_px": t})
    return pd.DataFrame(rows)


def test_the_choice_by_a_lab_measure_is_compared_with_truths():
    agree = choice_table(_results(True))
    k = agree[agree["criterion"] == "kernel_error"].iloc[0]
    assert k["chosen"] == "6" and k["chosen_by_truth"] == "6" and k["same_choice_share"] == 1.0
    assert k["kendall_tau"] == pytest.approx(1.0) and k["n_datasets"] == 3
    assert k["mean[0]"] > k["mean[6]"] and k["truth[6]"] == pytest.approx(1.0)
    # a criterion that ranks the values against truth is shown to
    disagree = choice_table(_results(False))
    k = disagree[disagree["criterion"] == "kernel_error"].iloc[0]
    assert k["chosen"] == "0" and k["chosen_by_truth"] == "6" and k["same_choice_share"] == 0.0
    assert k["kendall_tau"] == pytest.approx(-1.0)
    text = markdown_table(agree)
    assert text.startswith("| setting | criterion |") and text.count("\n") == len(agree) + 2


def test_without_truth_the_table_has_the_lab_measures_only():
    r = _results(True).assign(landmark_median_px=np.nan)
    table = choice_table(r)
    assert "chosen_by_truth" not in table
    assert set(table["criterion"]) == {"kernel_error", "eigennail_rms_N", "kernel_error+eigennail_rms_N"}



def test_a_choice_is_checked_against_truth_on_runs_it_was_not_made_on():
    from fingernail.study.setting_choice import held_out_agreement

    # chosen on a run where the kernel error follows truth; checked on one where it does and
    # one where truth's order is the opposite
    flipped = _results(True).assign(landmark_median_px=lambda r: 3.0 - r["landmark_median_px"])
    table = held_out_agreement(_results(True), {"seed 1": _results(True), "seed 2": flipped})
    k = table[table["criterion"] == "kernel_error"].iloc[0]
    assert k["chosen"] == "6" and k["chosen_by_truth"] == "6"
    assert k["truth[seed 1]"] == "6" and k["truth[seed 2]"] == "0" and k["truth_agrees"] == "1/2"
    assert k["lab[seed 1]"] == k["lab[seed 2]"] == "6"      # the lab's measure is the same on both
    assert k["tau[seed 1]"] == pytest.approx(1.0) and k["tau[seed 2]"] == pytest.approx(-1.0)
    assert k["mean_tau"] == pytest.approx(0.0)


def test_the_combined_criterion_needs_both_measures_and_a_tie_keeps_the_dissertations_value():
    from fingernail.study.setting_choice import COMBINED

    # EigenNail prefers snapping, the kernel error does not: the two ranks tie, so the
    # dissertation's value (no snap) stands
    r = _results(False)
    r = r[r["value"].isin(["0", "6"])]
    assert choice_table(r).set_index("criterion").loc["eigennail_rms_N", "chosen"] == "6"
    both = choice_table(r).set_index("criterion").loc[COMBINED]
    assert both["chosen"] == "0" and np.isnan(both["kendall_tau"])
    # where both measures agree, the combined criterion follows them
    agree = choice_table(_results(True)).set_index("criterion").loc[COMBINED]
    assert agree["chosen"] == "6" and agree["kendall_tau"] == pytest.approx(1.0)


def test_results_read_back_with_every_value_label(tmp_path):
    from fingernail.io.atomic import write_csv
    from fingernail.study.setting_choice import read_results

    rows = pd.DataFrame({"dataset": ["S01/index_white"] * 2, "setting": ["max_search_pixels"] * 2,
                         "value": ["null", "6000"], "kernel_error": [1.0, np.nan]})
    write_csv(tmp_path / "results.csv", rows)
    back = read_results(tmp_path / "results.csv")
    assert back["value"].tolist() == ["null", "6000"] and np.isnan(back["kernel_error"].iloc[1])
