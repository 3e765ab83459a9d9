"""The whole workflow, end to end, on the CI study (config/mini.yaml) in a temporary
directory: simulated rig -> ingest -> registration -> validation -> study summary."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fingernail.io import discover_sessions, read_session


REPO = Path(__file__).resolve().parents[1]
DIRECTIONS = ("fx", "fy", "fz")
EIGENNAIL_VS_MEAN = 0.6
"""EigenNail's pooled validation RMS on each mini data set is at most this share of the mean
predictor's on the same splits (measured: 0.17–0.42 over the 12 data sets of three subjects,
0.19–0.40 over today's 8 of two; EigenNail fitted on shuffled forces: 1.09–1.21)."""
EIGENNAIL_VS_MEAN_DIRECTION = 0.85
"""… and in each direction at most this share (measured: Fx 0.21–0.63, Fy 0.26–0.71,
Fz 0.07–0.18, two subjects Fx 0.25–0.46, Fy 0.31–0.70, Fz 0.08–0.22; shuffled forces
1.03–1.27): a model that predicts the normal force but not the
shear (Fx, Fy ratios ≈ 1) misses it."""


class MeanForce:
    """The uninformative force model: it predicts the mean force of its training images,
    whatever the pixels (the baseline every force model must beat)."""

    def fit(self, x: np.ndarray, f: np.ndarray) -> "MeanForce":
        """Keep the mean of the training forces ``f`` ``(n, 3)``; ``x`` is ignored."""
        self.mean_ = np.asarray(f, dtype=np.float64).mean(axis=0)
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        """The training mean for each of the ``len(x)`` images, ``(len(x), 3)``."""
        return np.tile(self.mean_, (len(x), 1))


def mean_predictor_rms(run: Path, session_id: str, study_seed: int, model_file: str = "eigennail/75_rgb"):
    """The mean predictor's validation RMS on a data set, computed as the workflow validates.

    The same repeated random splits as every model of the data set (checked against the
    held-out counts of ``model_file``'s validation), each split predicting the training mean,
    the per-image errors averaged over the splits that held the image out and their RMS per
    direction and pooled (:func:`fingernail.evaluation.validation.validate`).

    Parameters
    ----------
    run
        The study's working directory.
    session_id
        ``"{subject}/{finger}_{led}"``.
    study_seed
        The study seed (the splits' seed).
    model_file
        The validation whose splits are reproduced, ``{model}/{registration}``.

    Returns
    -------
    tuple
        ``(rms, forces)``: ``rms`` maps ``fx, fy, fz, overall`` to the RMS (N); ``forces`` is
        the data set's ``(n, 3)`` measured forces in image order.
    """
    from fingernail.evaluation.validation import dataset_splits, validate

    res = run / "results" / session_id
    forces = pd.read_parquet(res / "forces.parquet")
    f = forces[[f"{d}_N" for d in DIRECTIONS]].to_numpy(np.float64)
    table = pd.read_parquet(res / "validation" / f"{model_file}.parquet")
    assert table["image"].tolist() == forces["image"].tolist()
    splits = dataset_splits(study_seed, session_id, len(f))
    # the workflow's own splits, or the comparison would be of different held-out sets
    np.testing.assert_array_equal(splits.sum(axis=0), table["held_out_count"].to_numpy())
    result = validate(MeanForce(), np.zeros((len(f), 1)), f, splits, progress=False)
    return dict(zip(DIRECTIONS, map(float, result.rms))) | {"overall": result.overall}, f


def tab10(k: int) -> np.ndarray:
    """Colour ``k`` of matplotlib's default cycle (``"Ck"``, tab10) as RGB in [0, 1]."""
    from matplotlib import colors

    return np.array(colors.to_rgb(f"C{k}"))


def figure_pixels(path: Path) -> np.ndarray:
    """A figure's RGB pixels, after checking that it is a plausible, drawn figure.

    Decodes the PNG and checks its size (a few hundred to a few thousand pixels a side), that
    it is not blank (mostly background, but with content: pixel variance, many colours).

    Parameters
    ----------
    path
        The PNG.

    Returns
    -------
    numpy.ndarray
        ``(h, w, 3)`` float RGB in [0, 1].
    """
    from matplotlib import image

    img = image.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4), (path, img.shape)
    rgb = img[..., :3].astype(np.float64)
    h, w = rgb.shape[:2]
    assert 300 <= h <= 5000 and 300 <= w <= 5000, (path, rgb.shape)
    white = (rgb > 0.98).all(axis=2).mean()
    assert 0.3 < white < 0.98, (path, white)                    # a white page with something on it
    assert rgb.std() > 0.05, path
    rgb8 = (rgb * 255).round().astype(np.uint32)
    assert len(np.unique(rgb8[..., 0] << 16 | rgb8[..., 1] << 8 | rgb8[..., 2])) >= 50, path   # colours
    return rgb


def colour_pixels(rgb: np.ndarray, colour, tol: float = 0.02) -> int:
    """How many pixels of ``rgb`` are ``colour`` (RGB in [0, 1]) within ``tol`` per channel."""
    c = np.asarray(colour, dtype=np.float64)
    near = np.abs(rgb[..., 0] - c[0]) <= tol            # channel by channel: no (h, w, 3) temporaries
    near &= np.abs(rgb[..., 1] - c[1]) <= tol
    near &= np.abs(rgb[..., 2] - c[2]) <= tol
    return int(near.sum())


def cycle_colours(rgb: np.ndarray, min_pixels: int, alpha: float = 1.0) -> set[int]:
    """Which colours ``Ck`` of the default cycle fill at least ``min_pixels`` pixels.

    ``alpha`` < 1: the colour drawn translucent on white. ``C7`` (grey) is never reported:
    anti-aliased black text on white makes its grey too.
    """
    return {k for k in range(10) if k != 7
            and colour_pixels(rgb, alpha * tab10(k) + (1.0 - alpha)) >= min_pixels}


def within(rgb: np.ndarray, frames: list[tuple[slice, slice]]) -> np.ndarray:
    """``rgb`` with every pixel outside the ``frames`` (:func:`axes_frames`) made white: what the
    axes draw, without the legends and titles around them."""
    out = np.ones_like(rgb)
    for b in frames:
        out[b] = rgb[b]
    return out


def axes_frames(rgb: np.ndarray, min_side: int = 60) -> list[tuple[slice, slice]]:
    """The boxes of the figure's axes, found by their black frames (spines).

    Dark pixels are grouped 8-connected; a group is an axes frame if its box is at least
    ``min_side`` pixels both ways and it holds the frame's four sides: at least two rows and two
    columns dark over 85 % of the box (ticks stick out of the frame by a few pixels), and is
    hollow (under 30 % of the box dark). Text, error bars, curves, colour bars (narrow) and the
    dark parts of an image are not.

    Parameters
    ----------
    rgb
        ``(h, w, 3)`` float RGB in [0, 1].
    min_side
        Smallest width and height of a frame (pixels).

    Returns
    -------
    list of tuple of slice
        ``(rows, columns)`` of each frame, top to bottom and left to right.
    """
    from scipy import ndimage

    labels, _ = ndimage.label(rgb.max(axis=2) < 0.3, structure=np.ones((3, 3)))
    boxes = []
    for k, b in enumerate(ndimage.find_objects(labels), start=1):
        if b[0].stop - b[0].start < min_side or b[1].stop - b[1].start < min_side:
            continue
        own = labels[b] == k
        sides = (own.mean(axis=1) > 0.85).sum() >= 2 and (own.mean(axis=0) > 0.85).sum() >= 2
        if sides and own.mean() < 0.3:                      # hollow: a frame, not a dark patch
            boxes.append(b)
    return sorted(boxes, key=lambda b: (b[0].start, b[1].start))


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
        capture_output=True, text=True, timeout=1500,
    )
    assert r.returncode == 0, (r.stdout + r.stderr)[-6000:]
    return work


@pytest.mark.slow
def test_every_session_is_simulated_and_readable(mini_run):
    sessions = discover_sessions(mini_run / "data" / "raw")
    study = _mini_config()["study"]
    assert len(sessions) == len(study["subjects"]) * len(study["fingers"]) * len(study["leds"])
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
    study = _mini_config()["study"]
    assert len(summary) == len(study["subjects"]) * len(study["fingers"]) * len(study["leds"])
    assert (summary["n_registered"] == summary["n_images"]).all()
    for col in ("eigennail_rms_fx_N", "eigennail_rms_fy_N", "eigennail_rms_fz_N", "eigennail_rms_overall_N",
                "fixed_crop_rms_overall_N", "fixed_crop_minus_eigennail_N", "regerror_rms", "landmark_rms_median_px"):
        assert summary[col].notna().all(), col
    # force prediction must beat predicting the mean force (an uninformative model): on each
    # data set, pooled and in each direction, EigenNail's validation RMS is a fraction of the
    # mean predictor's on the same splits
    seed = _mini_config()["study"]["seed"]
    for row in summary.itertuples():
        sid = f"{row.subject}/{row.finger}_{row.led}"
        baseline, _ = mean_predictor_rms(mini_run, sid, seed)
        ratio = {d: getattr(row, f"eigennail_rms_{d}_N") / baseline[d] for d in (*DIRECTIONS, "overall")}
        assert ratio["overall"] <= EIGENNAIL_VS_MEAN, (sid, ratio)
        assert max(ratio[d] for d in DIRECTIONS) <= EIGENNAIL_VS_MEAN_DIRECTION, (sid, ratio)
    assert (mini_run / "results" / "study" / "summary.csv").read_text().startswith("subject,finger,led")
    # fig. 3.22: a panel per validated model, in each a bar per finger × LED group and direction
    rgb = figure_pixels(mini_run / "results" / "study" / "figures" / "force_rms.png")
    models = _mini_config()["analysis"]["models"]
    frames = axes_frames(rgb)
    assert len(frames) == len(models)
    groups = len(summary[["finger", "led"]].drop_duplicates())
    # each group's bars fill many pixels in every panel (the legend is outside them); no colour
    # for a group that is not there
    for b in frames:
        shown = [colour_pixels(rgb[b], tab10(k)) for k in range(groups)]
        assert min(shown) > 300, (b, shown)
    assert colour_pixels(rgb, tab10(groups)) == 0


def test_the_mean_predictor_and_a_model_of_shuffled_forces_miss_the_bound(mini_run):
    """The bound of the summary test separates a model from no model: EigenNail fitted on a
    data set's forces shuffled against its images (so its pixels carry no information on the
    force) misses it, as the mean predictor does by construction."""
    from fingernail.evaluation.validation import dataset_splits, validate
    from fingernail.models import get_model
    from fingernail.registration.textures import load_textures

    seed, sid = _mini_config()["study"]["seed"], "S01/index_white"
    baseline, f = mean_predictor_rms(mini_run, sid, seed)
    tex = load_textures(mini_run / "results" / sid / "textures" / "75_rgb.npz", channel="green")
    np.testing.assert_allclose(tex["forces"], f)
    x = tex["textures"].astype(np.float32)
    shuffled = f[np.random.default_rng(0).permutation(len(f))]
    result = validate(get_model("eigennail").make(), x, shuffled, dataset_splits(seed, sid, len(f)), progress=False)
    assert result.overall > EIGENNAIL_VS_MEAN * baseline["overall"], (result.overall, baseline)
    assert all(r > EIGENNAIL_VS_MEAN_DIRECTION * baseline[d] for d, r in zip(DIRECTIONS, result.rms)), result.rms
    # and on the true forces the same call gives the workflow's validation (the bound is on it)
    true = validate(get_model("eigennail").make(), x, f, dataset_splits(seed, sid, len(f)), progress=False)
    summary = pd.read_parquet(mini_run / "results" / "study" / "summary.parquet")
    row = summary[(summary["subject"] == "S01") & (summary["finger"] == "index") & (summary["led"] == "white")]
    assert true.overall == pytest.approx(float(row["eigennail_rms_overall_N"].iloc[0]), rel=1e-6)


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
    tables = {m: pd.read_parquet(res / "validation" / m / "75_rgb.parquet") for m in MODELS}
    counts = {m: (t["held_out_count"] + t["unpredicted_count"]).to_numpy() for m, t in tables.items()}
    for m in MODELS:  # same seed → same splits → every image held out equally often by every model
        np.testing.assert_array_equal(counts[m], counts["eigennail"])
    # only the LSM declines predictions (images outside its pixels' saturation limits), and rarely
    assert all(tables[m]["unpredicted_count"].sum() == 0 for m in MODELS if m != "lsm")
    assert tables["lsm"]["unpredicted_count"].sum() <= 0.01 * counts["lsm"].sum()
    model, meta = load_fitted_model(res / "models" / "eigennail" / "75_rgb.npz")
    tex = load_textures(res / "textures" / "75_rgb.npz", channel="green")
    assert meta["variant"] == "75_rgb" and meta["channel"] == "green" and meta["n_features"] == tex["textures"].shape[1]
    fit_rms = np.sqrt(np.mean((model.predict(tex["textures"].astype(np.float32)) - tex["forces"]) ** 2))
    val = models[(models["model"] == "eigennail") & (models["subject"] == "S01") & (models["finger"] == "index")
                 & (models["led"] == "white")]["rms_overall_N"].iloc[0]
    assert fit_rms < val  # the fit on all images explains them better than held-out prediction


COVERAGE_BAND = (0.90, 0.985)
"""Held-out coverage of the 95 % intervals per axis and data set on the mini study (≈ 26 held-out
images per split; measured 0.934–0.952 over every model and data set, EigenNail 0.938–0.949): a
calibration that let an image's own error size its interval would sit at ≈ 1, one without the
finite-sample rank below 0.9 on the smallest data sets."""


def test_every_prediction_has_calibrated_intervals_and_the_model_file_keeps_them(mini_run):
    from fingernail.evaluation.intervals import IntervalCalibration
    from fingernail.evaluation.monitor import PlacementMonitor
    from fingernail.models import load_fitted_model

    models = pd.read_parquet(mini_run / "results" / "study" / "models.parquet")
    for axis in ("fx", "fy", "fz", "3d"):
        cov = models[f"images_coverage_{axis}"]
        assert cov.between(*COVERAGE_BAND).all(), models[["subject", "finger", "led", "model", cov.name]]
        # unfitted placements make wider intervals than held-out images of fitted ones
        assert (models[f"placements_halfwidth_{axis}_N"] > models[f"images_halfwidth_{axis}_N"]).mean() > 0.8
    # the interval is about as wide as the error makes it: ≈ 2 RMS for a roughly normal error
    en = models[models["model"] == "eigennail"]
    ratio = en[[f"images_halfwidth_{a}_N" for a in ("fx", "fy", "fz")]].to_numpy() / \
        en[[f"rms_{a}_N" for a in ("fx", "fy", "fz")]].to_numpy()
    assert ((ratio > 1.2) & (ratio < 4.0)).all(), ratio
    res = mini_run / "results" / "S01" / "index_white"
    table = pd.read_parquet(res / "validation" / "eigennail" / "75_rgb.parquet")
    covered = table[[f"images_covered_{a}" for a in ("fx", "fy", "fz", "3d")]].to_numpy()
    assert ((covered >= 0) & (covered <= 1)).all()
    _, meta = load_fitted_model(res / "models" / "eigennail" / "75_rgb.npz")
    for kind in ("images", "placements"):
        cal = IntervalCalibration.from_meta(meta, kind)
        assert cal is not None and np.isfinite(cal.quantiles).all() and cal.n_scores.min() >= 20
    assert PlacementMonitor.from_meta(meta) is not None
    _, meta = load_fitted_model(res / "models" / "eigennail" / "oracle.npz")
    assert PlacementMonitor.from_meta(meta) is None          # no AAM parameters to watch
    assert IntervalCalibration.from_meta(meta, "images") is not None


def test_study_analyses_timing_reduction_observability_and_maps(mini_run):
    study = mini_run / "results" / "study"
    timing = pd.read_parquet(study / "timing.parquet")
    assert {"eigennail", "lsm", "pls", "registration"} <= set(timing["model"])
    assert (timing["predict_ms_ci_low"] <= timing["predict_ms_median"]).all()
    assert (timing["n_timed"] == _mini_config()["analysis"]["timing"]["n_images"]).all()
    red = pd.read_parquet(study / "reduction.parquet")
    full = red[red["removed_fraction"] == 0].set_index(["subject", "finger", "led"])["n_images"]
    for frac, grp in red.groupby("removed_fraction"):
        kept = grp.set_index(["subject", "finger", "led"])["n_images"]
        assert (kept == (full * (1 - frac)).round().astype(int)).all()
    obs = pd.read_parquet(study / "observability.parquet")
    assert len(obs) == len(red) and (obs["condition_number"] >= 1).all()
    # the default reading is EigenNail's own design [w 1]: one parameter per EigenNail and the
    # constant, and an index that, unlike the force design's, varies with the images
    assert (obs["matrix"] == "eigennail_design").all()
    full_obs = obs[obs["removed_fraction"] == 0]
    assert (full_obs["n_parameters"] > 4).all() and full_obs["condition_number"].std() > 1.0
    assert (full_obs["condition_number"] > full_obs["force_design_condition_number"]).all()
    # the LSM reports the share of pixels it kept (§4.4.1) and the predictions it left out
    models = pd.read_parquet(study / "models.parquet")
    lsm = models[models["model"] == "lsm"]
    assert len(lsm) and lsm["kept_pixel_fraction"].between(0, 1, inclusive="neither").all()
    assert (lsm["n_unpredicted"] >= 0).all()
    cfg = _mini_config()["analysis"]
    # fig. 4.14: one axes, a bar colour per validated model
    rgb = figure_pixels(study / "figures" / "models.png")
    frames = axes_frames(rgb)
    assert len(frames) == 1
    # bars inside the axes (the legend, outside, has every model's patch whatever the bars)
    assert cycle_colours(within(rgb, frames), 300) == set(range(len(cfg["models"]))) - {7}
    # figs 4.10–4.12: one axes, a curve per force direction and the pooled RMS
    from fingernail.study.summary import DIRECTION_LABELS

    rgb = figure_pixels(study / "figures" / "reduction.png")
    frames = axes_frames(rgb)
    assert len(frames) == 1
    inside = rgb[frames[0]]
    assert cycle_colours(inside, 100) == set(range(len(DIRECTION_LABELS))) - {7}
    for k in range(len(DIRECTION_LABELS)):
        # a curve across the sizes, not only its legend entry (inside the axes, ≈ 4 % of the width)
        columns = np.flatnonzero((np.abs(inside - tab10(k)) <= 0.02).all(axis=2).any(axis=0))
        assert columns.max() - columns.min() > 0.5 * inside.shape[1], k
    # fig. 4.13: a panel each for O1–O4 and the condition number, a box colour per grid type
    rgb = figure_pixels(study / "figures" / "observability.png")
    frames = axes_frames(rgb)
    assert len(frames) == 5
    grids = obs["grid"].nunique() if "grid" in obs.columns else 1
    assert cycle_colours(rgb, 50, alpha=0.6) == set(range(grids)) - {7}
    for b in frames:                                  # every panel draws every grid's boxes
        assert all(colour_pixels(rgb[b], 0.6 * tab10(k) + 0.4) > 100 for k in range(grids)), b
    # figs 4.15–4.20: a row per model with maps, each the base image (grey) and a map per direction
    rgb = figure_pixels(mini_run / "results" / "S01" / "index_white" / "figures" / "contributions_75_rgb.png")
    rows = [m for m in ("eigennail", "lsm", "texture_params") if m in cfg["models"]]
    frames = axes_frames(rgb)
    assert len(frames) == 4 * len(rows)
    left = min(b[1].start for b in frames)
    for b in frames:
        px = rgb[b][3:-3, 3:-3].reshape(-1, 3)       # inside the frame
        coloured = (px.max(axis=1) - px.min(axis=1) > 0.15).mean()
        if b[1].start < left + 20:                    # the mean pixels / offset: a grey image
            grey = ((px.max(axis=1) - px.min(axis=1) < 0.03) & (px.min(axis=1) > 0.1) & (px.max(axis=1) < 0.95))
            assert coloured < 1e-3 and grey.mean() > 0.05, (b, coloured, grey.mean())
        else:                                         # a contribution map: green or yellow, not all black
            # (the LSM's row shows only the pixels it kept, a few per cent of the frame)
            assert coloured > 0.0005, (b, coloured)


def test_projected_shape_parameters_match_the_registrations(mini_run):
    # images registered by a rebuilt AAM get their parameters by projection onto the data
    # set's AAM; for the shape that is the search's own b_s (its landmarks are x(b_s) posed)
    from fingernail.aam import AAM
    from fingernail.landmarks.table import landmark_points
    from fingernail.models.parameters import project_parameters
    from fingernail.registration.textures import load_textures

    # (pass 1; a kept kernel round re-registers every image with a rebuilt model, whose
    # parameters are then projected like the refinement's)
    compared = 0
    for session in discover_sessions(mini_run / "data" / "raw"):
        res = mini_run / "results" / session.subject / session.dataset
        reg = pd.read_parquet(res / "registration" / "75_rgb.parquet")
        reg = reg[reg["registration_pass"] == 1].iloc[:15]
        if reg.empty:
            continue
        tex = load_textures(res / "textures" / "75_rgb.npz")
        rows = [list(tex["image"]).index(k) for k in reg["image"]]
        proj = project_parameters(AAM.load(res / "aam" / "75_rgb.npz"), np.stack(landmark_points(reg, "landmarks")),
                                  tex["textures"][rows])
        b_s = np.stack(reg["b_s"])
        np.testing.assert_allclose(proj["b_s"], b_s, atol=5e-3 * np.abs(b_s).max())  # float32 search
        assert proj["b_g"].shape == np.stack(reg["b_g"]).shape and proj["c"].shape == np.stack(reg["c"]).shape
        compared += len(reg)
    assert compared >= 15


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
    # figs 3.18–3.25: three panels (registration error, landmark error, force RMS), a bar
    # colour per group of registrations compared
    from fingernail.study.registrations import GROUPS, registration_group

    rgb = figure_pixels(study / "figures" / "registrations.png")
    frames = axes_frames(rgb)
    assert len(frames) == 3
    present = {GROUPS.index(registration_group(n)) for n in names}
    assert cycle_colours(rgb, 100) == present - {7}
    for b in frames:                                  # each panel has a bar of every group
        assert all(colour_pixels(rgb[b], tab10(k)) > 100 for k in present - {7}), b
    assert (study / "registrations.csv").read_text().startswith("subject,finger,led,registration")


# The standard registration on the mini study's default (physical) camera with the default's
# settings (spline smoothing, 3 px edge snap, every pixel searched, one round of groupwise
# refinement of the training clicks), as measured when the refinement was chosen: landmark
# medians 1.04 px over data sets (worst 1.20 px) and EigenNail 1.21 × the oracle's error (with the
# clicks as they are: 1.21 px, worst 1.79 px, 1.45 ×, which these bounds now miss). They are also
# missed by the prior method (rigid: 1.78 px, worst 2.26 px, 1.57 ×) and by Convert Sides, whose
# landmarks are the standard's converted (1.00 px, worst 1.05 px) but whose force error is 1.70 ×.
# With the refinement's models per fold of three and the image-motion jump rule (shipped since):
# 1.06 px, worst 1.18 px, 1.24 ×.
STANDARD_LANDMARK_MEDIAN_PX = 1.15
STANDARD_LANDMARK_WORST_PX = 1.45
STANDARD_VS_ORACLE = 1.32


@pytest.mark.slow
def test_the_standard_registration_stays_as_close_to_truth_as_measured(mini_run):
    study = mini_run / "results" / "study"
    table = pd.read_parquet(study / "registrations.parquet").set_index(["subject", "finger", "led"])
    std, oracle = table[table["registration"] == "75_rgb"], table[table["registration"] == "oracle"]
    landmarks = std["landmark_rms_median_px"]
    assert landmarks.median() <= STANDARD_LANDMARK_MEDIAN_PX and landmarks.max() <= STANDARD_LANDMARK_WORST_PX, \
        landmarks.to_dict()
    ratio = std["eigennail_rms_overall_N"].mean() / oracle["eigennail_rms_overall_N"].mean()
    assert 1.0 <= ratio <= STANDARD_VS_ORACLE, ratio
    # the study's gap table says the same
    gap = pd.read_parquet(study / "oracle_gap.parquet")
    assert gap["eigennail_rms_overall_N_aam"].mean() / gap["eigennail_rms_overall_N_oracle"].mean() == \
        pytest.approx(ratio)


@pytest.mark.slow
def test_registration_diagnostics_and_outliers_are_written(mini_run):
    res = mini_run / "results"
    shown = _mini_config()["analysis"]["figures_for"]
    for session in discover_sessions(mini_run / "data" / "raw"):
        sid = f"{session.subject}/{session.dataset}"
        # the per-data-set figures only for the data sets the configuration names
        assert (res / sid / "figures" / "registration_diagnostics_75_rgb.png").exists() == (sid in shown), sid
        assert (res / sid / "figures" / "aam_75_rgb_covariance.png").exists() == (sid in shown), sid
        if sid not in shown:
            continue
        d = pd.read_parquet(res / sid / "diagnostics" / "75_rgb.parquet")
        assert {"texture region", "contour region", "|Fz|", "shear direction"} <= set(d["by"]), sid
        contour = d[(d["by"] == "contour region") & (d["measure"] == "signed_rms_px")]
        assert {"nail distal", "nail side", "fingertip", "finger side"} <= set(contour["group"]), sid
        assert np.isfinite(d["value"]).all() and (d["n"] > 0).all(), sid
        # four panels: landmarks by contour region, kernel error by texture region, |Fz|, shear
        assert len(axes_frames(figure_pixels(res / sid / "figures" / "registration_diagnostics_75_rgb.png"))) == 4
    outliers = pd.read_csv(res / "study" / "outliers.csv")
    assert list(outliers.columns) == ["subject", "finger", "led", "registration", "image", "regerror_rms",
                                      "regerror_z"]
    assert (outliers["regerror_z"] > 3.5).all()
    # every flagged image of the standard registration is one its own table flags
    for (subject, finger, led), rows in outliers[outliers["registration"] == "75_rgb"].groupby(
            ["subject", "finger", "led"]):
        err = pd.read_parquet(res / subject / f"{finger}_{led}" / "regerror" / "75_rgb.parquet")
        assert set(rows["image"]) == set(err.loc[err["outlier"], "image"])


ALL_REGISTRATIONS = ("50_rgb", "25_rgb", "15_rgb", "6_rgb", "75_gray", "75_red", "75_green", "75_blue", "sides_rgb",
                     "rigid", "harris", "canny", "hand_to_finger", "convert_sides", "oracle")


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL_REGISTRATIONS)
def test_every_variant_and_method_runs_through_its_stages(mini_run, tmp_path, name):
    """Each registration the schema accepts, through the stage functions of its rules on one
    mini data set: registration, RGB textures in its frame, its registration error both ways
    and EigenNail on the green pixels (the crash of single-channel variants is gone). The
    2-D-to-3-D registration needs sessions drawn with marks, which the mini study's are not:
    tests/test_reliability.py runs it through its rule on a run that has them."""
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


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sides_rgb", "rigid"])
def test_a_compared_registration_evaluated_in_one_job_equals_its_three_stages_run_apart(mini_run, tmp_path, name):
    """The workflow's one job per compared registration (textures, registration error,
    validation) gives the values the three stage functions give when run one by one from
    files — for a variant (its registration error also the dissertation's way) and a method."""
    from fingernail import vocab
    from fingernail.io.atomic import read_parquet_summary
    from fingernail.workflow import evaluate, register

    sid = "S01/index_white"
    raw, res, truth = (mini_run / d / sid for d in ("data/raw", "results", "data/truth"))
    reg = res / "registration" / f"{name}.parquet"
    frame_aam = res / "aam" / f"{vocab.frame_variant(name)}.npz"
    register.extract_textures(str(raw), str(reg), str(frame_aam), str(res / "forces.parquet"),
                              str(tmp_path / "tex.npz"), name)
    standard_way = dict(standard_registration_path=str(res / "registration" / "75_rgb.parquet"),
                        session_dir=str(raw), aam_path=str(res / "aam" / f"{name}.npz")) if vocab.is_variant(name) else {}
    kernel = _mini_config()["analysis"].get("registration_error", {})
    apart = evaluate.compute_registration_error(str(tmp_path / "tex.npz"), str(reg), str(tmp_path / "regerror.parquet"),
                                                str(truth), **kernel, registration=name, **standard_way)
    workflow = read_parquet_summary(res / "regerror" / f"{name}.parquet")
    assert set(workflow) == set(apart)
    for key, value in apart.items():
        assert workflow[key] == (pytest.approx(value, rel=1e-12) if isinstance(value, float) else value), key
    pd.testing.assert_frame_equal(pd.read_parquet(res / "regerror" / f"{name}.parquet"),
                                  pd.read_parquet(tmp_path / "regerror.parquet"))
    evaluate.validate_model("eigennail", name, str(tmp_path / "tex.npz"), str(tmp_path / "val.parquet"),
                            str(tmp_path / "model.npz"), _mini_config()["study"]["seed"], sid, session_dir=str(raw),
                            progress=False, registration_path=str(reg), forces_path=str(res / "forces.parquet"),
                            aam_path=standard_way.get("aam_path"), frame_aam_path=str(frame_aam))
    pd.testing.assert_frame_equal(pd.read_parquet(res / "validation" / "eigennail" / f"{name}.parquet"),
                                  pd.read_parquet(tmp_path / "val.parquet"))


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
        # its panels, and in them bars of at least two levels (counted inside the axes: the
        # legend above has a patch per level whatever the bars)
        rgb = figure_pixels(st / "figures" / "comparisons" / f"chapter{c.chapter}" / f"{c.name}.png")
        frames = axes_frames(rgb)
        assert len(frames) >= 1 and {0, 1} <= cycle_colours(within(rgb, frames), 300), c.name
    # with 2 subjects × 2 fingers × 2 LEDs every comparison of the mini study is tested
    assert set(anova["comparison"]) == {c.name for c in comps}
    tukey = pd.read_csv(st / "statistics" / "tukey.csv")
    assert tukey["p_adj"].between(0, 1).all()
    # the force models differ (LSM and the parameter models are far worse than EigenNail)
    model = anova[(anova.comparison == "prediction_model") & (anova.term == "factor")]
    assert float(model["p"].iloc[0]) < 0.01
    for sid in ("S01/index_white", "S02/thumb_green"):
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
                "steps.png", "bode_force.png", "contributions_75_rgb.png", "aam_75_rgb_shape_modes.png",
                "registration_diagnostics_75_rgb.png", "outliers.csv", "intervals.png", "visits.png", "visits.csv"]
    comparisons = available(cfg["variants"] + cfg["registration_methods"], cfg["models"], cfg["variant_models"])
    expected += [f"{c.name}.png" for c in comparisons]
    missing = [e for e in expected if e not in html]
    assert not missing, missing
    for category in ("Chapter 2", "Chapter 3", "Chapter 4", "Study"):
        assert category in html
    # captions are rendered, each comparison's figure with its own title and name (the one job
    # that draws them all has every title in its parameters: the caption picks its figure's)
    assert "{{" not in html.split("<script", 1)[0]
    for c in comparisons:
        entry = re.search(rf'"[^"]*/figures/comparisons/chapter{c.chapter}/{c.name}\.png": \{{"name": '
                          rf'"{c.name}\.png", "filename": "[^"]*", "labels": \{{[^}}]*\}}, "size": "[^"]*", '
                          rf'"caption": "((?:[^"\\]|\\.)*)"', html)
        assert entry, c.name
        caption = json.loads(f'"{entry.group(1)}"')
        assert caption.startswith(f"<p><strong>{c.title}</strong>") and f"{c.name}</tt>" in caption, (c.name, caption)


@pytest.mark.slow
def test_the_calibration_efficiency_target_compares_every_strategy_at_equal_image_counts(mini_run):
    """`snakemake calibration_efficiency` on the mini study: every data set's strategies, the
    study's table with intervals, the comparison at each budget and the figure; the pooled
    models against per-subject EigenNail, tested, and their figure."""
    from fingernail.evaluation.calibration_design import STRATEGIES

    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(mini_run),
                        "--configfile", str(REPO / "config" / "mini.yaml"), "-j2", "calibration_efficiency"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, (r.stdout + r.stderr)[-6000:]
    cal = _mini_config()["analysis"]["calibration"]
    budgets = [0.1, 0.2, 0.3, 0.4, 0.5, 0.75]            # the schema's default
    sessions = discover_sessions(mini_run / "data" / "raw")
    for sid in sessions:
        t = pd.read_parquet(mini_run / "results" / sid.subject / sid.dataset / "calibration" / "strategies.parquet")
        assert len(t) == cal["n_repeats"] * (1 + len(STRATEGIES) * len(budgets))
        assert t[["rms_fx_N", "rms_fy_N", "rms_fz_N", "rms_overall_N", "session_min"]].notna().all().all()
    study_dir = mini_run / "results" / "study"
    eff = pd.read_csv(study_dir / "calibration" / "efficiency.csv")
    assert len(eff) == 1 + len(STRATEGIES) * len(budgets) and (eff["n_datasets"] == len(sessions)).all()
    # a tenth of the pool costs accuracy for every strategy, and the whole pool is the best there is
    small = eff[eff["budget"] == 0.1]
    assert (small["minus_full_N"] > 0).all(), small
    full = eff[eff["strategy"] == "full"].iloc[0]
    assert (eff["rms_overall_N"] >= full["rms_overall_N"] - 0.05).all()
    anova = pd.read_csv(study_dir / "calibration" / "anova.csv")
    assert np.isfinite(anova.loc[anova["term"] == "factor", "p"]).all() and len(anova)
    assert len(pd.read_csv(study_dir / "calibration" / "tukey.csv"))
    rgb = figure_pixels(study_dir / "figures" / "calibration_efficiency.png")
    assert len(axes_frames(rgb)) == 2
    # models that start from other people: every finger and LED, each subject left out in turn
    pooled = pd.read_parquet(study_dir / "calibration" / "pooled.parquet")
    assert set(pooled["dataset"]) == {str(s) for s in sessions} and set(pooled["model"]) == {"pooled", "per_subject"}
    tests = pd.read_csv(study_dir / "calibration" / "pooled_tests.csv")
    assert -1 in set(tests["n_images"]) and 10 in set(tests["n_images"])
    assert (tests["n_subjects"] == len(_mini_config()["study"]["subjects"])).all()
    assert len(axes_frames(figure_pixels(study_dir / "figures" / "pooled_models.png"))) == 1


def simulate_another_session(subject: str, finger: str, led: str, grid: str, data_root: Path,
                             visit: str = "visit 2", replace_at: tuple[int, ...] | None = None):
    """Simulate the same person's finger under the same LED on the same rig again, on another day
    (:func:`fingernail.workflow.simulate.simulate_visit` of ``config/mini.yaml``, the grid type
    fixed to ``grid``: a new calibration plan, new placements and pose drift, new rig and camera
    noise, new hemodynamics; the same person, rig and framing). Returns its raw directory."""
    from fingernail.workflow.simulate import simulate_visit

    cfg = _mini_config()
    simulate_visit(subject, finger, led, cfg["study"]["seed"], cfg["simulation"], visit, data_root / "raw",
                   data_root / "truth", grid=grid, replace_at=replace_at)
    return data_root / "raw" / subject / f"{finger}_{led}"


LIVE_VS_MEAN = 0.85
"""On a session the model has not seen, live force RMS (pooled) is at most this share of the
mean predictor's on that session (measured on S01/index_white's second session: 0.72; over
eight re-keyed sessions 0.47–0.72)."""
LIVE_FZ_VS_MEAN = 0.4
"""… and in Fz at most this share (measured 0.19; 0.14–0.22 over eight sessions). Fz is the
direction that carries over to a new session: in Fx and Fy the live RMS is about the mean
predictor's there (0.67–1.05 N and 0.82–1.26 N against 1.08 N), so no shear bound is set."""
LIVE_VS_VALIDATION = 3.0
"""… and at most this multiple of the data set's held-out validation RMS (measured 2.30;
1.5–2.3 over eight sessions): a new session brings placements, drift and perfusion that no
split of the first session holds out."""


@pytest.mark.slow
def test_live_prediction_on_an_unseen_session_beats_the_mean_and_flags_a_lost_frame(mini_run, tmp_path):
    """fingernail-predict with S01/index_white's saved AAM and EigenNail on a lossless video of
    a second session of that person's finger (simulated with other session seeds: images the
    model was never fitted on), with a blank frame inserted: the blank frame is flagged lost
    (no force) and the next one tracked, and the live forces follow those the rig encoded in
    pixel (1,1) better than predicting that session's own mean force could."""
    import cv2

    from fingernail.io.atomic import read_parquet_summary
    from fingernail.io.codec import decode_force
    from fingernail.io.images import read_image

    res = mini_run / "results" / "S01" / "index_white"
    first = read_session(mini_run / "data" / "raw" / "S01" / "index_white")
    raw = simulate_another_session("S01", "index", "white", first.grid, tmp_path / "visit2")
    second = read_session(raw)
    assert second.region_order != first.region_order               # another session indeed
    images = sorted((raw / "images").glob("*.png"))
    trained = sorted((mini_run / "data" / "raw" / "S01" / "index_white" / "images").glob("*.png"))
    assert not any(np.array_equal(read_image(a), read_image(b)) for a, b in zip(images[:5], trained[:5]))
    forces = np.stack([decode_force(read_image(p), second.bits) for p in images])
    first_img = cv2.imread(str(images[0]))
    video = tmp_path / "session.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 30, first_img.shape[1::-1])
    blank = 40
    for k, f in enumerate(images):
        if k == blank:
            writer.write(np.zeros_like(first_img))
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
    assert table.at[blank, "quality"] == "lost" and table.loc[blank, ["fx_N", "fy_N", "fz_N", "radius_N"]].isna().all()
    assert table.at[blank + 1, "quality"] in ("tracked", "reinitialised")
    kept = table.drop(index=blank).reset_index(drop=True)
    assert kept["quality"].isin(["tracked", "reinitialised"]).all()
    err = kept[["fx_N", "fy_N", "fz_N"]].to_numpy() - forces
    rms, rms_fz = float(np.sqrt(np.mean(err ** 2))), float(np.sqrt(np.mean(err[:, 2] ** 2)))
    # every force with its interval (the default: calibrated on unfitted placements)
    for a in ("fx", "fy", "fz"):
        assert (kept[f"{a}_lo_N"] <= kept[f"{a}_N"]).all() and (kept[f"{a}_N"] <= kept[f"{a}_hi_N"]).all()
    covered = np.mean([(np.abs(err[:, k]) <= kept[f"{a}_hi_N"] - kept[f"{a}_N"]).mean()
                       for k, a in enumerate(("fx", "fy", "fz"))])
    # on this new session the placements' intervals cover far more than held-out images' would
    from fingernail.evaluation.intervals import IntervalCalibration
    from fingernail.models import load_fitted_model
    _, meta = load_fitted_model(res / "models" / "eigennail" / "75_rgb.npz")
    narrow = IntervalCalibration.from_meta(meta, "images").halfwidths(kept[["fx_N", "fy_N", "fz_N"]].to_numpy())
    covered_narrow = np.mean([(np.abs(err[:, k]) <= narrow[:, k]).mean() for k in range(3)])
    assert covered >= 0.8 and covered > covered_narrow + 0.05, (covered, covered_narrow)
    # the monitor has a statistic exactly where its design gives one: at frames that meet earlier
    # ones at their predicted force, once a window of such frames has filled
    from fingernail.evaluation.monitor import PlacementMonitor, window_means
    monitor = PlacementMonitor.from_meta(meta)
    predicted = kept[["fx_N", "fy_N", "fz_N"]].to_numpy()
    matched = monitor.differences(np.zeros((len(kept), 1)), predicted)
    expected = np.isfinite(window_means(matched, monitor.window)).all(axis=1)
    watched = kept["monitor"].notna().to_numpy()
    assert expected.any() and np.array_equal(watched, expected), (watched.sum(), expected.sum())
    assert table["alarm"].dtype == bool
    # the best constant for this session: its own mean force (lower than the training mean's)
    dev = forces - forces.mean(axis=0)
    mean_rms, mean_fz = float(np.sqrt(np.mean(dev ** 2))), float(np.sqrt(np.mean(dev[:, 2] ** 2)))
    validation = read_parquet_summary(res / "validation" / "eigennail" / "75_rgb.parquet")["rms_overall_N"]
    figures = dict(rms=rms, mean_rms=mean_rms, rms_fz=rms_fz, mean_fz=mean_fz, validation=validation)
    assert rms <= LIVE_VS_MEAN * mean_rms, figures
    assert rms_fz <= LIVE_FZ_VS_MEAN * mean_fz, figures
    assert rms <= LIVE_VS_VALIDATION * validation, figures
    cap = cv2.VideoCapture(str(overlay))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == len(images) + 1
    cap.release()


def test_live_prediction_registers_frames_as_the_data_set_was_registered(mini_run, tmp_path, caplog):
    """fingernail-predict (and the visits' rule) registers each frame with the settings the data
    set's registration recorded, the configuration's, not the defaults, but for the search's
    lattice (live: 6000 pixels per level unless asked otherwise); a registration table without
    them is named, and the defaults used."""
    import shutil
    from dataclasses import replace

    from fingernail.live.cli import LIVE_SEARCH_PIXELS, load_predictor
    from fingernail.registration.sequential import RegistrationParams

    res = mini_run / "results" / "S01" / "index_white"
    configured = RegistrationParams.from_config(_mini_config()["analysis"]["registration"])
    assert replace(configured, fit=RegistrationParams().fit) != RegistrationParams()   # else no test
    live = load_predictor(res, "75_rgb", "eigennail").params.registration
    assert live == replace(configured, fit=replace(configured.fit, max_pixels=LIVE_SEARCH_PIXELS))
    assert configured.fit.max_pixels is None           # the mini study searches every pixel
    every = load_predictor(res, "75_rgb", "eigennail", search_pixels=None).params.registration
    assert every == configured
    # a results directory from before the settings were recorded
    old = tmp_path / "S01" / "index_white"
    for sub in ("aam", "models/eigennail", "registration"):
        (old / sub).mkdir(parents=True)
    shutil.copy(res / "aam" / "75_rgb.npz", old / "aam")
    shutil.copy(res / "models" / "eigennail" / "75_rgb.npz", old / "models" / "eigennail")
    pd.read_parquet(res / "registration" / "75_rgb.parquet").to_parquet(old / "registration" / "75_rgb.parquet")
    with caplog.at_level("WARNING"):
        assert load_predictor(old, "75_rgb", "eigennail", search_pixels=None).params.registration == \
            replace(RegistrationParams(), fit=replace(RegistrationParams().fit, max_pixels=None))
    assert "75_rgb.parquet does not record its registration settings" in caplog.text


def test_fingernail_predict_names_a_missing_model_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "fingernail.live.cli", "--model", str(tmp_path / "S01" / "index_white"),
                        "--source", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (f"fingernail-predict: {tmp_path}/S01/index_white/aam/75_rgb.npz: AAM file is missing "
                                "(has the workflow run for this data set, and is this the right --variant / "
                                "--force-model?)")
