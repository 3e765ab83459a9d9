"""The whole workflow, end to end, on the CI study (config/mini.yaml) in a temporary
directory: simulated rig -> ingest -> registration -> validation -> study summary."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fingernail.io import discover_sessions, read_session


REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mini_run(tmp_path_factory):
    # FINGERNAIL_MINI_RUN=<dir> reuses (and brings up to date) a mini study run there, for
    # quick iterations on these tests; CI always runs the study afresh in a temporary directory
    reuse = os.environ.get("FINGERNAIL_MINI_RUN")
    work = Path(reuse) if reuse else tmp_path_factory.mktemp("mini")
    r = subprocess.run(
        [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(work),
         "--configfile", str(REPO / "config" / "mini.yaml"), "-j2", "--quiet", "rules",
         # these tests inspect intermediates (textures, variant AAMs); tests/test_reliability.py
         # runs without --notemp and checks that they are removed
         "--notemp"],
        capture_output=True, text=True, timeout=1200,
    )
    assert r.returncode == 0, (r.stdout + r.stderr)[-6000:]
    return work


@pytest.mark.slow
def test_every_session_is_simulated_and_readable(mini_run):
    sessions = discover_sessions(mini_run / "data" / "raw")
    assert len(sessions) == 3 * 2 * 2
    for sid in sessions:
        s = read_session(mini_run / "data" / "raw" / sid.subject / sid.dataset)
        assert s.simulated and s.n_images > 0
        forces = pd.read_parquet(mini_run / "results" / sid.subject / sid.dataset / "forces.parquet")
        assert len(forces) == s.n_images and not forces["mismatch"].any()


@pytest.mark.slow
def test_every_image_registered_none_dropped(mini_run):
    for sid in discover_sessions(mini_run / "data" / "raw"):
        res = mini_run / "results" / sid.subject / sid.dataset
        forces = pd.read_parquet(res / "forces.parquet")
        reg = pd.read_parquet(res / "registration" / "75_rgb.parquet")
        assert reg["image"].tolist() == forces["image"].tolist()
        assert reg["converged"].all()
        assert set(reg["start"]) <= {"auto", "previous"} and reg["start"].iloc[0] == "auto"
        with np.load(res / "textures" / "75_rgb.npz") as z:
            assert z["textures"].shape[0] == len(forces)
            assert np.isfinite(z["textures"].astype(np.float32)).all()


@pytest.mark.slow
def test_study_summary_has_a_row_per_dataset(mini_run):
    summary = pd.read_parquet(mini_run / "results" / "study" / "summary.parquet")
    assert len(summary) == 12
    assert (summary["n_registered"] == summary["n_images"]).all()
    for col in ("eigennail_rms_fx_N", "eigennail_rms_fy_N", "eigennail_rms_fz_N", "eigennail_rms_overall_N",
                "fixed_crop_rms_overall_N", "fixed_crop_minus_eigennail_N", "regerror_rms", "landmark_rms_median_px"):
        assert summary[col].notna().all(), col
    # force prediction must beat predicting the mean force (an uninformative model)
    assert (summary["eigennail_rms_overall_N"] < 1.5).all()
    assert (mini_run / "results" / "study" / "summary.csv").read_text().startswith("subject,finger,led")
    png = (mini_run / "results" / "study" / "figures" / "force_rms.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_rerun_is_a_no_op_and_one_subject_reruns_alone(mini_run):
    base = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(mini_run),
            "--configfile", str(REPO / "config" / "mini.yaml"), "-j2", "-n"]
    r = subprocess.run(base, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "Nothing to be done" in r.stdout + r.stderr
    # changing one subject's raw log reruns that session and the summary, nothing else
    log = mini_run / "data" / "raw" / "S02" / "index_white" / "logs" / "traj_01.txt"
    log.write_text(log.read_text().replace("# visit:", "# note: edited\n# visit:", 1))
    r = subprocess.run(base + ["--rerun-triggers", "mtime", "input"], capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    planned = [line for line in out.splitlines() if "results/" in line and "output:" in line]
    assert planned and all("S02/index_white" in line or "results/study" in line for line in planned), planned


def test_every_model_is_validated_on_the_same_splits_and_saved(mini_run):
    from fingernail.models import MODELS, load_fitted_model
    from fingernail.registration.textures import load_textures

    models = pd.read_parquet(mini_run / "results" / "study" / "models.parquet")
    n_sets = len(discover_sessions(mini_run / "data" / "raw"))
    assert len(models) == n_sets * len(MODELS) and set(models["model"]) == set(MODELS)
    assert models[["rms_fx_N", "rms_fy_N", "rms_fz_N", "rms_overall_N"]].notna().all().all()
    res = mini_run / "results" / "S01" / "index_white"
    counts = {m: pd.read_parquet(res / "validation" / m / "75_rgb.parquet")["held_out_count"].to_numpy()
              for m in MODELS}
    for m in MODELS:  # same seed → same splits → every image held out equally often by every model
        np.testing.assert_array_equal(counts[m], counts["eigennail"])
    model, meta = load_fitted_model(res / "models" / "eigennail" / "75_rgb.npz")
    tex = load_textures(res / "textures" / "75_rgb.npz", channel="green")
    assert meta["variant"] == "75_rgb" and meta["channel"] == "green" and meta["n_features"] == tex["textures"].shape[1]
    fit_rms = np.sqrt(np.mean((model.predict(tex["textures"].astype(np.float32)) - tex["forces"]) ** 2))
    val = models[(models["model"] == "eigennail") & (models["subject"] == "S01") & (models["finger"] == "index")
                 & (models["led"] == "white")]["rms_overall_N"].iloc[0]
    assert fit_rms < val  # the fit on all images explains them better than held-out prediction


def test_study_analyses_timing_reduction_observability_and_maps(mini_run):
    study = mini_run / "results" / "study"
    timing = pd.read_parquet(study / "timing.parquet")
    assert {"eigennail", "lsm", "pls", "registration"} <= set(timing["model"])
    assert (timing["predict_ms_ci_low"] <= timing["predict_ms_median"]).all()
    assert (timing["n_timed"] == 100).all()
    red = pd.read_parquet(study / "reduction.parquet")
    full = red[red["removed_fraction"] == 0].set_index(["subject", "finger", "led"])["n_images"]
    for frac, grp in red.groupby("removed_fraction"):
        kept = grp.set_index(["subject", "finger", "led"])["n_images"]
        assert (kept == (full * (1 - frac)).round().astype(int)).all()
    obs = pd.read_parquet(study / "observability.parquet")
    assert len(obs) == len(red) and (obs["condition_number"] >= 1).all()
    for name in ("models", "reduction", "observability"):
        assert (study / "figures" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    png = mini_run / "results" / "S01" / "index_white" / "figures" / "contributions_75_rgb.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_projected_shape_parameters_match_the_registrations(mini_run):
    # images registered by a rebuilt AAM get their parameters by projection onto the data
    # set's AAM; for the shape that is the search's own b_s (its landmarks are x(b_s) posed)
    from fingernail.aam import AAM
    from fingernail.landmarks.table import landmark_points
    from fingernail.models.parameters import project_parameters
    from fingernail.registration.textures import load_textures

    res = mini_run / "results" / "S02" / "thumb_green"
    reg = pd.read_parquet(res / "registration" / "75_rgb.parquet").iloc[:15]
    tex = load_textures(res / "textures" / "75_rgb.npz")
    rows = [list(tex["image"]).index(k) for k in reg["image"]]
    proj = project_parameters(AAM.load(res / "aam" / "75_rgb.npz"), np.stack(landmark_points(reg, "landmarks")),
                              tex["textures"][rows])
    b_s = np.stack(reg["b_s"])
    np.testing.assert_allclose(proj["b_s"], b_s, atol=5e-3 * np.abs(b_s).max())  # float32 search
    assert proj["b_g"].shape == np.stack(reg["b_g"]).shape and proj["c"].shape == np.stack(reg["c"]).shape


def test_full_size_row_of_the_reduction_is_the_eigennail_validation(mini_run):
    red = pd.read_parquet(mini_run / "results" / "study" / "reduction.parquet")
    models = pd.read_parquet(mini_run / "results" / "study" / "models.parquet")
    full = red[red["removed_fraction"] == 0].set_index(["subject", "finger", "led"])["rms_overall_N"]
    en = models[models["model"] == "eigennail"].set_index(["subject", "finger", "led"])["rms_overall_N"]
    np.testing.assert_allclose(full.sort_index().to_numpy(), en.sort_index().to_numpy(), rtol=1e-9)


def test_the_configured_registrations_are_compared_in_the_study(mini_run):
    import yaml

    cfg = yaml.safe_load((REPO / "config" / "mini.yaml").read_text())["analysis"]
    names = cfg["variants"] + cfg["registration_methods"]
    study = mini_run / "results" / "study"
    table = pd.read_parquet(study / "registrations.parquet")
    n_sets = len(discover_sessions(mini_run / "data" / "raw"))
    assert len(table) == n_sets * len(names) and set(table["registration"]) == set(names)
    assert table[["regerror_rms", "landmark_rms_median_px", "eigennail_rms_overall_N"]].notna().all().all()
    variants = table[table["registration"].isin(cfg["variants"])]
    assert variants["regerror_standard_rms"].notna().all()  # the dissertation's way, for every variant
    gap = pd.read_parquet(study / "oracle_gap.parquet")
    assert len(gap) == n_sets and np.isfinite(gap["gap_overall_N"]).all()
    # the standard row of the comparison is the study's EigenNail validation
    summary = pd.read_parquet(study / "summary.parquet").set_index(["subject", "finger", "led"])
    std = table[table["registration"] == "75_rgb"].set_index(["subject", "finger", "led"])
    np.testing.assert_allclose(std["eigennail_rms_overall_N"].sort_index(),
                               summary["eigennail_rms_overall_N"].sort_index())
    assert (study / "figures" / "registrations.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (study / "registrations.csv").read_text().startswith("subject,finger,led,registration")


ALL_REGISTRATIONS = ("50_rgb", "25_rgb", "15_rgb", "6_rgb", "75_gray", "75_red", "75_green", "75_blue", "sides_rgb",
                     "rigid", "harris", "canny", "convert_sides", "oracle")


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL_REGISTRATIONS)
def test_every_variant_and_method_runs_through_its_stages(mini_run, tmp_path, name):
    """Each registration the schema accepts, through the stage functions of its rules on one
    mini data set: registration, RGB textures in its frame, its registration error both ways
    and EigenNail on the green pixels (the crash of single-channel variants is gone)."""
    from fingernail import vocab
    from fingernail.io.atomic import read_parquet_summary
    from fingernail.registration.textures import load_textures
    from fingernail.workflow import evaluate, register

    sid = "S01/index_white"
    raw, res, truth = (mini_run / d / sid for d in ("data/raw", "results", "data/truth"))
    out = tmp_path
    std_reg = res / "registration" / "75_rgb.parquet"
    frame = vocab.frame_variant(name)
    aam = res / "aam" / f"{frame}.npz"
    if vocab.is_variant(name):
        register.smooth_contours(str(res / "annotations"), name, str(out / "landmarks.parquet"),
                                 "smoothing_spline", 6.0, str(raw))
        aam = out / "aam.npz"
        register.build_aam(str(raw), str(out / "landmarks.parquet"), name, str(aam))
        register.register_images(str(raw), str(res / "forces.parquet"), str(out / "landmarks.parquet"), str(aam),
                                 str(truth), str(out / "reg.parquet"), name, 7, True, progress=False)
    elif name in vocab.PRIOR_METHODS:
        register.register_prior_method(name, str(raw), str(res / "forces.parquet"),
                                          str(res / "landmarks" / "75_rgb.parquet"), str(out / "reg.parquet"), 7,
                                          progress=False)
    elif name == "convert_sides":
        if not aam.exists():  # the mini config may not build the Sides AAM
            register.smooth_contours(str(res / "annotations"), "sides_rgb", str(out / "lm_sides.parquet"),
                                     "smoothing_spline", 6.0, str(raw))
            aam = out / "aam.npz"
            register.build_aam(str(raw), str(out / "lm_sides.parquet"), "sides_rgb", str(aam))
        register.convert_registration(str(std_reg), str(out / "reg.parquet"))
    else:
        register.register_oracle(str(res / "forces.parquet"), str(truth), str(out / "reg.parquet"))
    reg = pd.read_parquet(out / "reg.parquet")
    forces = pd.read_parquet(res / "forces.parquet")
    assert reg["image"].tolist() == forces["image"].tolist()  # every image, none dropped
    register.extract_textures(str(raw), str(out / "reg.parquet"), str(aam), str(res / "forces.parquet"),
                              str(out / "tex.npz"), name)
    tex = load_textures(out / "tex.npz")
    assert str(tex["channel"]) == "rgb" and tex["textures"].shape[1] == 3 * int(tex["n_pixels"])
    standard_way = vocab.is_variant(name)
    summary = evaluate.compute_registration_error(
        str(out / "tex.npz"), str(out / "reg.parquet"), str(out / "regerror.parquet"), str(truth),
        registration=name, standard_registration_path=str(std_reg) if standard_way else None,
        session_dir=str(raw), aam_path=str(aam))
    assert summary["regerror_channel"] == vocab.registration_channel(name)
    assert np.isfinite(summary["regerror_rms"]) and np.isfinite(summary["landmark_rms_median_px"])
    assert np.isfinite(summary.get("regerror_standard_rms", np.nan)) == standard_way
    if name == "oracle":  # the true contours, resampled: the best registration there is
        std = read_parquet_summary(res / "regerror" / "75_rgb.parquet")
        assert summary["landmark_rms_median_px"] < min(0.3, std["landmark_rms_median_px"])
    val = evaluate.validate_model("eigennail", name, str(out / "tex.npz"), str(out / "val.parquet"),
                                  str(out / "model.npz"), 7, sid, n_splits=5, progress=False)
    assert np.isfinite(val["rms_overall_N"]) and val["n_features"] == int(tex["n_pixels"])


def _mini_config():
    import yaml

    return yaml.safe_load((REPO / "config" / "mini.yaml").read_text())


def test_the_study_statistics_state_every_comparison(mini_run):
    from fingernail.study.comparisons import TABLE_COLUMNS, available

    cfg = _mini_config()["analysis"]
    comps = available(cfg["variants"] + cfg["registration_methods"], cfg["models"], cfg["variant_models"])
    assert {"prediction_led", "prediction_model", "prediction_shape", "tracking_force_led"} <= {c.name for c in comps}
    st = mini_run / "results" / "study"
    table = pd.read_parquet(st / "table.parquet")
    assert tuple(table.columns) == TABLE_COLUMNS
    assert table["value"].notna().all() and table["grid"].notna().all()
    findings = (st / "findings.md").read_text()
    anova = pd.read_csv(st / "statistics" / "anova.csv")
    for c in comps:
        assert f"**{c.title}**" in findings, c.name
        assert (st / "figures" / f"chapter{c.chapter}" / f"{c.name}.png").stat().st_size > 10_000, c.name
    # with 3 subjects × 2 fingers × 2 LEDs every comparison of the mini study is tested
    assert set(anova["comparison"]) == {c.name for c in comps}
    tukey = pd.read_csv(st / "statistics" / "tukey.csv")
    assert tukey["p_adj"].between(0, 1).all()
    # the force models differ (LSM and the parameter models are far worse than EigenNail)
    model = anova[(anova.comparison == "prediction_model") & (anova.term == "factor")]
    assert float(model["p"].iloc[0]) < 0.01
    for sid in ("S01/index_white", "S03/thumb_green"):
        tr = pd.read_parquet(mini_run / "results" / sid / "tracking.parquet").iloc[0]
        assert 0 < tr["force_rms_fz_N"] < 0.2 and 0 < tr["angle_rms_thz_deg"] < 1.0
    ctrl = pd.read_csv(mini_run / "results" / "controller" / "characterisation.csv")
    both = ctrl.dropna(subset=["simulated", "dissertation"])
    assert {"settling_s", "overshoot_pct", "bandwidth_hz", "phase_margin_deg"} <= set(both["measure"])
    assert "## The controller" in findings and "| step_fz | settling_s (s) |" in findings


def test_the_report_builds_with_every_entry(mini_run, tmp_path):
    from fingernail.study.comparisons import available

    report = tmp_path / "report.html"
    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(mini_run),
                        "--configfile", str(REPO / "config" / "mini.yaml"), "--report", str(report)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    html = report.read_text(encoding="utf-8")
    cfg = _mini_config()["analysis"]
    expected = ["findings.md", "reference.csv", "table.csv", "anova.csv", "tukey.csv", "groups.csv",
                "summary.csv", "force_rms.png", "models.png", "registrations.png", "characterisation.csv",
                "steps.png", "bode_force.png", "contributions_75_rgb.png", "aam_75_rgb_shape_modes.png"]
    expected += [f"{c.name}.png" for c in available(cfg["variants"] + cfg["registration_methods"], cfg["models"],
                                                     cfg["variant_models"])]
    missing = [e for e in expected if e not in html]
    assert not missing, missing
    for category in ("Chapter 2", "Chapter 3", "Chapter 4", "Study"):
        assert category in html
    # captions are rendered (the comparison's title comes from its parameters)
    assert "EigenNail force RMS by LED" in html and "{{" not in html.split("<script", 1)[0]


@pytest.mark.slow
def test_live_prediction_from_a_video_tracks_the_pixel_forces_and_flags_a_lost_frame(mini_run, tmp_path):
    """fingernail-predict on a lossless video of a session's images with a blank frame
    inserted: the forces follow those encoded in pixel (1,1) within 1.5 × the data set's
    validation error, the blank frame is flagged lost (no force) and the next one tracked."""
    import cv2

    from fingernail.io.atomic import read_parquet_summary

    res = mini_run / "results" / "S01" / "index_white"
    images = sorted((mini_run / "data" / "raw" / "S01" / "index_white" / "images").glob("*.png"))
    first = cv2.imread(str(images[0]))
    video = tmp_path / "session.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 30, first.shape[1::-1])
    blank = 40
    for k, f in enumerate(images):
        if k == blank:
            writer.write(np.zeros_like(first))
        writer.write(cv2.imread(str(f)))
    writer.release()
    out, overlay = tmp_path / "forces.parquet", tmp_path / "overlay.mp4"
    r = subprocess.run([sys.executable, "-m", "fingernail.live.cli", "--model", str(res), "--source", str(video),
                        "--out", str(out), "--overlay", str(overlay), "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"{len(images) + 1} frames in" in r.stdout
    table = pd.read_parquet(out)
    assert len(table) == len(images) + 1
    assert table.at[blank, "quality"] == "lost" and table.loc[blank, ["fx_N", "fy_N", "fz_N"]].isna().all()
    assert table.at[blank + 1, "quality"] in ("tracked", "reinitialised")
    kept = table.drop(index=blank).reset_index(drop=True)
    assert kept["quality"].isin(["tracked", "reinitialised"]).all()
    truth = pd.read_parquet(res / "forces.parquet")[["fx_N", "fy_N", "fz_N"]].to_numpy()
    rms = float(np.sqrt(np.mean((kept[["fx_N", "fy_N", "fz_N"]].to_numpy() - truth) ** 2)))
    validation = read_parquet_summary(res / "validation" / "eigennail" / "75_rgb.parquet")["rms_overall_N"]
    assert rms <= 1.5 * validation, (rms, validation)
    cap = cv2.VideoCapture(str(overlay))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(images) + 1
    cap.release()


def test_fingernail_predict_names_a_missing_model_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "fingernail.live.cli", "--model", str(tmp_path / "S01" / "index_white"),
                        "--source", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (f"fingernail-predict: {tmp_path}/S01/index_white/aam/75_rgb.npz: AAM file is missing "
                                "(has the workflow run for this data set, and is this the right --variant / "
                                "--force-model?)")
