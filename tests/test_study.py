"""Study summary table, confidence intervals across subjects, fig. 3.22."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fingernail.figures import figure_force_rms
from fingernail.regerror import registration_error
from fingernail.study import SUMMARY_COLUMNS, dataset_row, force_rms_ci, mean_ci, summarize
from fingernail.validation import ValidationResult


def _vr(rms, overall=None):
    rms = np.asarray(rms, float)
    return ValidationResult(mean_error=np.zeros((4, 3)), held_out_count=np.array([3, 2, 0, 1]),
                            split_rms=np.zeros((2, 3)), rms=rms,
                            overall=float(np.sqrt(np.mean(rms ** 2))) if overall is None else overall,
                            rms_magnitude=0.0)


def test_dataset_row_and_summarize():
    rng = np.random.default_rng(0)
    re = registration_error(rng.uniform(0, 255, (10, 20)), rng.uniform(0, 0.3, (10, 3)))
    r1 = dataset_row("S02", "thumb", "white", n_images=10, n_registered=10, passes=1, regerror=re,
                     landmark_rms_px=np.array([0.5, 1.0, 2.0]), eigennail=_vr([0.5, 0.6, 0.7]),
                     baseline=_vr([1.0, 1.1, 1.2]), grid="cartesian")
    r0 = dataset_row("S01", "index", "green", n_images=8, eigennail=_vr([0.4, 0.4, 0.4]))
    df = summarize([r1, r0])
    assert list(df.columns[:len(SUMMARY_COLUMNS)]) == list(SUMMARY_COLUMNS)
    assert df.columns[-1] == "grid"
    assert df.subject.tolist() == ["S01", "S02"]  # sorted
    s2 = df.iloc[1]
    assert s2.landmark_rms_median_px == 1.0 and s2.landmark_rms_max_px == 2.0
    assert s2.regerror_rms == pytest.approx(re.dataset_rms)
    assert s2.eigennail_n_never_held_out == 1
    assert s2.baseline_minus_registered_N == pytest.approx(_vr([1, 1.1, 1.2]).overall - _vr([.5, .6, .7]).overall)
    assert np.isnan(df.iloc[0].baseline_rms_fx_N) and np.isnan(df.iloc[0].regerror_rms)


def test_summarize_errors():
    with pytest.raises(ValueError, match="lacks"):
        summarize([{"subject": "S01", "finger": "index"}])
    row = {"subject": "S01", "finger": "index", "led": "white"}
    with pytest.raises(ValueError, match="S01/index/white"):
        summarize([row, dict(row)])


def test_mean_ci_t_distribution():
    v = np.array([0.5, 0.55, 0.6, 0.52, np.nan])
    m, h, n = mean_ci(v)
    x = v[:4]
    assert n == 4 and m == pytest.approx(x.mean())
    assert h == pytest.approx(stats.t.ppf(0.975, 3) * x.std(ddof=1) / 2)
    assert np.isnan(mean_ci([1.0])[1]) and mean_ci([])[2] == 0


def _study(n_subj=5, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for s in range(n_subj):
        for finger in ("index", "thumb"):
            for led in ("white", "green"):
                reg = rng.normal(0.55, 0.03, 3).clip(0.3)
                bl = rng.normal(1.1, 0.1, 3).clip(0.5)
                rows.append(dataset_row(f"S{s + 1:02d}", finger, led, eigennail=_vr(reg), baseline=_vr(bl)))
    return summarize(rows)


def test_force_rms_ci_is_across_subjects():
    df = _study()
    by_finger = force_rms_ci(df, by=("finger",))
    assert set(by_finger.direction) == {"fx", "fy", "fz", "overall"}
    assert (by_finger.n_subjects == 5).all()  # two LEDs per subject averaged, not 10 samples
    row = by_finger[(by_finger.finger == "index") & (by_finger.direction == "fx")].iloc[0]
    per_subject = df[df.finger == "index"].groupby("subject").eigennail_rms_fx_N.mean()
    m, h, _ = mean_ci(per_subject.to_numpy())
    assert row.mean_N == pytest.approx(m) and row.ci_N == pytest.approx(h)
    overall = force_rms_ci(df, by=())
    assert len(overall) == 4 and (overall.n_subjects == 5).all()
    with pytest.raises(ValueError, match="lacks"):
        force_rms_ci(df.drop(columns="eigennail_rms_fz_N"))


def test_figure_written(tmp_path):
    df = _study()
    p = tmp_path / "fig" / "force_rms.png"
    figure_force_rms(df, p)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p2 = tmp_path / "noblines.png"
    figure_force_rms(df.drop(columns=[c for c in df.columns if c.startswith("baseline")]), p2, by=())
    assert p2.stat().st_size > 1000
    with pytest.raises(ValueError, match="baseline"):
        figure_force_rms(df.assign(baseline_rms_fx_N=np.nan, baseline_rms_fy_N=np.nan,
                                   baseline_rms_fz_N=np.nan, baseline_rms_overall_N=np.nan),
                         tmp_path / "x.png", show_baseline=True)
