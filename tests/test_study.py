"""Study summary table, confidence intervals across subjects, fig. 3.22."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fingernail.study.figures import figure_force_rms
from fingernail.study.summary import dataset_row, force_rms_ci, mean_ci, summarize, summary_columns


def _validation(model, rms, never=0):
    rms = np.asarray(rms, float)
    d = {f"{model}_rms_{k}_N": float(v) for k, v in zip(("fx", "fy", "fz"), rms)}
    return d | {f"{model}_rms_overall_N": float(np.sqrt(np.mean(rms ** 2))), f"{model}_rms_mag_N": 0.0,
                f"{model}_n_never_held_out": never}


def _registration(n, training=9, passes=1):
    return pd.DataFrame({"converged": np.ones(n, bool), "training": np.arange(n) < training,
                         "registration_pass": np.full(n, passes)})


def test_dataset_row_and_summarize():
    regerror = {"regerror_rms": 2.0, "regerror_mean_rms": 1.9, "regerror_n_isolated": 0,
                "landmark_rms_median_px": 1.0, "landmark_rms_max_px": 2.0}
    r1 = dataset_row("S02/thumb_white", _registration(10, passes=2), regerror, _validation("eigennail", [.5, .6, .7], 1),
                     _validation("fixed_crop", [1.0, 1.1, 1.2]), {"grid": "cartesian"})
    r0 = dataset_row("S01/index_green", _registration(8), _validation("eigennail", [.4, .4, .4]))
    df = summarize([r1, r0], ["eigennail", "fixed_crop"])
    known = summary_columns(["eigennail", "fixed_crop"])
    assert tuple(df.columns[:len(known)]) == known and df.columns[-1] == "grid"
    assert df.subject.tolist() == ["S01", "S02"]  # sorted
    s2 = df.iloc[1]
    assert (s2.n_images, s2.n_registered, s2.n_training, s2.passes) == (10, 10, 9, 2)
    assert s2.landmark_rms_median_px == 1.0 and s2.regerror_rms == 2.0
    assert s2.eigennail_n_never_held_out == 1
    assert s2.fixed_crop_minus_eigennail_N == pytest.approx(
        _validation("fixed_crop", [1, 1.1, 1.2])["fixed_crop_rms_overall_N"]
        - _validation("eigennail", [.5, .6, .7])["eigennail_rms_overall_N"])
    assert np.isnan(df.iloc[0].fixed_crop_rms_fx_N) and np.isnan(df.iloc[0].regerror_rms)
    assert "fixed_crop_minus_eigennail_N" not in summary_columns(["eigennail"])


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
                crop = rng.normal(1.1, 0.1, 3).clip(0.5)
                rows.append(dataset_row(f"S{s + 1:02d}/{finger}_{led}", _registration(20),
                                        _validation("eigennail", reg), _validation("fixed_crop", crop)))
    return summarize(rows, ["eigennail", "fixed_crop"])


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
    figure_force_rms(df, p, models=[("eigennail", "registered"), ("fixed_crop", "fixed crop")])
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p2 = tmp_path / "one_panel.png"
    figure_force_rms(df.drop(columns=[c for c in df.columns if c.startswith("fixed_crop")]), p2, by=())
    assert p2.stat().st_size > 1000
    assert not list(tmp_path.glob(".*"))  # written atomically: no temporary file left
    with pytest.raises(ValueError, match="fixed_crop"):
        figure_force_rms(df.assign(fixed_crop_rms_fx_N=np.nan, fixed_crop_rms_fy_N=np.nan,
                                   fixed_crop_rms_fz_N=np.nan, fixed_crop_rms_overall_N=np.nan),
                         tmp_path / "x.png", models=[("eigennail", "a"), ("fixed_crop", "b")])
