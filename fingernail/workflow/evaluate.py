"""Rule functions of ``rules/evaluate.smk``: registration error and validated force prediction."""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fingernail.aam import AAM, FitParams, fit
from fingernail.evaluation.intervals import ALPHA, N_BINS, calibrate, held_out_coverage, trajectory_folds
from fingernail.evaluation.monitor import calibrate_monitor
from fingernail.evaluation.observability import (MATRICES, eigennail_design_matrix, grid_observability,
                                                 observability_indices)
from fingernail.evaluation.reduction import fraction_label, reduced_subsets
from fingernail.evaluation.timing import median_ci, time_each, time_predictions
from fingernail.evaluation.validation import dataset_splits, kept_image_splits, validate
from fingernail.io import DataError, read_images, read_session
from fingernail.io.decoded import image_reader
from fingernail.io.atomic import write_parquet
from fingernail.landmarks.table import landmark_points
from fingernail.models import EigenNail, get_model, load_fitted_model
from fingernail.models.eigennail import VARIANCE_KEPT
from fingernail.models.features import load_features, registered_pixels
from fingernail.models.fixed_crop import CropBox, crop_pixels
from fingernail.seeds import derive_rng
from fingernail.registration.error import OUTLIER_Z, landmark_error_vs_truth_dir, outlying, registration_error
from fingernail.registration.convert import convert_landmarks
from fingernail.registration.textures import load_textures, sample_textures, select_channel
from fingernail.vocab import STANDARD_VARIANT, Variant, registration_channel

log = logging.getLogger("fingernail")


def standard_way_textures(registration: str, standard_registration_path: str, session_dir: str, aam_path: str,
                          interpolation: str = "linear", images: np.ndarray | None = None,
                          decoded_dir: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The dissertation's registration error input for a variant (§3.6.1–3.6.3): the
    standard model's registered contours converted into the variant's frame (re-smoothed to
    its point set, or as they are when the points agree) and the images sampled there in the
    variant's channel. Returns the textures and the image numbers (``images``, in that order,
    if given: the variant's registered images). Images from the decoded copy ``decoded_dir``
    when given, else the PNGs."""
    v = Variant.parse(registration)
    reg = pd.read_parquet(standard_registration_path, columns=["image", "landmarks", "n_finger"])
    if images is not None:
        pos = pd.Index(reg["image"].astype(np.int64)).get_indexer(np.asarray(images, np.int64))
        if (pos < 0).any():
            raise DataError(standard_registration_path, f"lacks {int((pos < 0).sum())} image(s) of the variant's textures")
        reg = reg.iloc[pos].reset_index(drop=True)
    numbers = reg["image"].astype(int).tolist()
    lm = np.stack(landmark_points(reg, "landmarks"))
    if v.points != STANDARD_VARIANT.points:
        lm, _, _, ok = convert_landmarks(lm, int(reg["n_finger"].iloc[0]), v.points, interpolation,
                                         names=[f"{standard_registration_path}: image {k}" for k in numbers],
                                         hold_failures=True)
        if not ok.all():
            log.warning("%d standard contour(s) could not be converted to %s; they hold the nearest converted "
                        "image's landmarks: %s", int((~ok).sum()), registration,
                        ", ".join(str(k) for k in np.asarray(numbers)[~ok][:20]))
    model = AAM.load(aam_path)
    session = read_session(session_dir)
    return sample_textures(model, image_reader(session, decoded_dir), numbers, lm, channel=v.channel), \
        np.asarray(numbers)


def compute_registration_error(textures_path: str, registration_path: str, out_path: str, truth_dir: str | None,
                               kernel_width_N: float = 0.25, cutoff_N: float = 0.5, *,
                               registration: str | None = None, standard_registration_path: str | None = None,
                               session_dir: str | None = None, aam_path: str | None = None,
                               interpolation: str = "linear", decoded_dir: str | None = None,
                               textures: Mapping[str, np.ndarray] | None = None) -> dict[str, Any]:
    """The registration error of rule evaluate_registration (eqs 3.8–3.9), plus landmark error
    vs truth when simulated.

    ``regerror_rms`` is the registration's own kernel error, on its registered textures in the
    channel it registers on (:func:`fingernail.vocab.registration_channel`). For a variant other
    than the standard, given ``standard_registration_path``, ``session_dir`` and the variant's
    ``aam_path``, ``regerror_standard_rms`` is the error as the dissertation computes it
    (:func:`standard_way_textures`). The summary also counts failed (``converged = False``)
    images and those whose kernel error is an outlier of the data set (``outlier``, ``regerror_z``,
    ``n_outliers``: :func:`fingernail.registration.error.outlying`) and, for simulated sessions,
    gives the landmark error's median, 90th percentile and maximum. ``decoded_dir``: the session's decoded copy, for the standard way (else the PNGs).
    ``textures``: the textures artefact already in memory (``textures_path`` then only names it).
    """
    tex = textures if textures is not None else load_textures(textures_path)
    channel = registration_channel(registration) if registration else str(tex["channel"])
    x = select_channel(tex["textures"], str(tex["channel"]), int(tex["n_pixels"]), channel)
    # registration_error reads float32 column blocks itself: a whole float32 copy took 1.3 s a call
    err = registration_error(x, tex["forces"], kernel_width_N=kernel_width_N, cutoff_N=cutoff_N)
    table = err.to_frame().drop(columns="image_index")
    table.insert(0, "image", tex["image"])
    table["outlier"], table["regerror_z"] = outlying(err.rms)
    reg = pd.read_parquet(registration_path)
    aside = reg["set_aside"].to_numpy(bool) if "set_aside" in reg else np.zeros(len(reg), bool)
    summary: dict[str, Any] = {"registration": registration or "", "regerror_channel": channel,
                               "regerror_rms": err.dataset_rms, "regerror_mean_rms": err.mean_rms,
                               "regerror_n_isolated": err.n_isolated,
                               "n_failed": int((~reg["converged"].astype(bool) & ~aside).sum()),
                               "n_set_aside": int(aside.sum()), "n_outliers": int(table["outlier"].sum())}
    # the textures hold the images the registration kept, in its order
    pos = pd.Index(reg["image"].astype(np.int64)).get_indexer(np.asarray(tex["image"], np.int64))
    if (pos < 0).any():
        raise DataError(registration_path, f"lacks {int((pos < 0).sum())} image(s) of {textures_path}")
    reg = reg.iloc[pos].reset_index(drop=True)
    if standard_registration_path:
        if not (session_dir and aam_path and registration):
            raise ValueError("the standard-way registration error needs registration, session_dir and aam_path")
        xs, numbers = standard_way_textures(registration, standard_registration_path, session_dir, aam_path,
                                            interpolation, images=tex["image"], decoded_dir=decoded_dir)
        if not np.array_equal(numbers, tex["image"]):
            raise DataError(standard_registration_path, f"images differ from those of {textures_path}")
        std = registration_error(xs, tex["forces"], kernel_width_N=kernel_width_N,
                                 cutoff_N=cutoff_N)
        table["regerror_standard_rms"] = std.rms
        summary.update(regerror_standard_rms=std.dataset_rms, regerror_standard_mean_rms=std.mean_rms)
    if truth_dir and Path(truth_dir).is_dir():
        rms = landmark_error_vs_truth_dir(reg["image"], np.stack(landmark_points(reg, "landmarks")),
                                          int(reg["n_finger"].iloc[0]), truth_dir)
        table["landmark_rms_px"] = rms
        summary.update(landmark_rms_median_px=float(np.nanmedian(rms)),
                       landmark_rms_p90_px=float(np.nanpercentile(rms, 90)), landmark_rms_max_px=float(np.nanmax(rms)))
    write_parquet(out_path, table, summary=summary)
    log.info("registration error: %s", summary)
    if summary["n_outliers"]:
        out = table.loc[table["outlier"]].sort_values("regerror_z", ascending=False)
        log.warning("%d image(s) whose kernel registration error is an outlier of the data set (robust z > %g), "
                    "offered for correction by fingernail-annotate:\n%s", len(out), OUTLIER_Z,
                    "\n".join(f"  {int(k):06d}.png: {e:.2f} (z {z:.1f})"
                              for k, e, z in zip(out["image"], out["regerror_rms"], out["regerror_z"])))
    return summary


def model_settings(spec_name: str, variance_kept: float, settings: Mapping[str, Mapping[str, Any]] | None,
                   meta: Mapping[str, Any]) -> dict[str, Any]:
    """Settings of one model from the configuration (``analysis.<model>``) and its features."""
    out: dict[str, Any] = {"variance_kept": variance_kept}
    out.update((settings or {}).get(spec_name, {}))
    if "intensity_full_scale" in meta:
        out.setdefault("full_scale", meta["intensity_full_scale"])
    return out


def fitted_summary(model: Any) -> dict[str, float]:
    """What the fit on all images says about the model: components kept, pixels kept (and their fraction)."""
    out: dict[str, float] = {}
    for attr in ("n_components", "n_kept"):
        try:
            v = getattr(model, attr)
        except (AttributeError, ValueError):
            continue
        if v is not None:
            out["n_kept_pixels" if attr == "n_kept" else attr] = int(v)
    if "n_kept_pixels" in out and getattr(model, "keep", None) is not None:
        # §4.4.1: the LSM "generally rejects more than 80 % of the pixels"
        out["kept_pixel_fraction"] = out["n_kept_pixels"] / int(model.keep.size)
    return out


def _splits_of(numbers: np.ndarray, session_dir: str | None, study_seed: int, session_id: str, n_splits: int,
               validation_fraction: float, tag: str = "validation_splits") -> np.ndarray:
    """The validation splits of the images ``numbers`` a registration kept: drawn over all the
    session's images when the session is known (:func:`kept_image_splits`, the same splits
    for an image whichever registration kept it), else over ``numbers`` alone."""
    if session_dir is None:
        return dataset_splits(study_seed, session_id, len(numbers), n_splits, validation_fraction, tag=tag)
    return kept_image_splits(study_seed, session_id, read_session(session_dir).n_images, numbers, n_splits,
                             validation_fraction, tag=tag)


def validate_model(model: str, registration: str, textures_path: str, out_path: str, model_path: str,
                   study_seed: int, session_id: str, *, registration_path: str | None = None,
                   session_dir: str | None = None, forces_path: str | None = None,
                   landmarks_path: str | None = None, aam_path: str | None = None, n_splits: int = 100,
                   validation_fraction: float = 0.25,
                   variance_kept: float = 0.99, settings: Mapping[str, Mapping[str, Any]] | None = None,
                   progress: bool = True, decoded_dir: str | None = None,
                   textures: Mapping[str, np.ndarray] | None = None,
                   intervals: Mapping[str, Any] | None = None, frame_aam_path: str | None = None,
                   context: ImageContext | None = None) -> dict[str, Any]:
    """One model of :func:`validate_models`: ``model`` over repeated random splits (§4.5.1.2), and
    fitted on all images.

    Every model of a data set is validated on the same splits (seeded by the study seed and the
    session, not the model, and drawn over all the session's images: :func:`_splits_of`), so
    models and registrations are compared image for image. Features by the model's registry entry (:func:`fingernail.models.features.load_features`).
    The model fitted on every image is saved to ``model_path`` with what it needs to predict
    from a new frame. The summary (kept in the Parquet metadata) carries ``model``,
    ``variant`` (the registration's name), the RMS figures, ``n_features`` and what the full fit kept.
    ``textures``: the textures artefact already in memory (``textures_path`` then only names it).

    Every prediction also gets its conformal 95 % intervals (:func:`interval_figures`):
    their held-out coverage and widths go to the table and the summary, their calibration
    into the model file (``intervals``: the settings of :class:`IntervalSettings`), with the
    re-placement monitor of an AAM registration (:func:`monitor_meta`; the registration's AAM:
    ``aam_path``, else ``frame_aam_path``). ``context``: what they read besides the features,
    already read (:meth:`ImageContext.read`; :func:`validate_models` reads it once).
    """
    spec = get_model(model)
    feats = load_features(spec, registration, textures_path, registration_path=registration_path,
                          session_dir=session_dir, forces_path=forces_path, landmarks_path=landmarks_path,
                          aam_path=aam_path, decoded_dir=decoded_dir, textures=textures)
    make = functools.partial(spec.make, **model_settings(model, variance_kept, settings, feats.meta))
    splits = _splits_of(feats.numbers, session_dir, study_seed, session_id, n_splits, validation_fraction)
    m = make()
    # the validation shortcut's state (EigenNail, PLS: the Gram matrix) also serves the fit on all images
    state = m.prepare(feats.x, feats.forces) if hasattr(m, "prepare") and hasattr(m, "fit_predict") else None
    result = validate(m, feats.x, feats.forces, splits, progress=progress, desc=f"validate {model}", state=state)
    table = result.to_frame().drop(columns="image_index")
    table.insert(0, "image", feats.numbers)
    if context is None:
        context = ImageContext.read(registration_path, forces_path, session_dir, aam_path or frame_aam_path)
    figures = interval_figures(m, feats.x, feats.forces, feats.numbers, result, state, study_seed, session_id,
                               IntervalSettings.from_config(intervals), context)
    for k, v in figures.columns.items():
        table[k] = v
    if state is not None and hasattr(m, "fit_prepared"):
        fitted = m.fit_prepared(state, feats.x, feats.forces)
    else:
        fitted = make().fit(feats.x, feats.forces)
    monitor = monitor_meta(context, feats.numbers, figures.placement_predictions, study_seed, session_id) \
        if spec.features != "fixed_crop" else {}
    fitted.save(model_path, meta=feats.meta | {"session": session_id, "registry_name": model} | figures.meta
                | monitor)
    summary = {"model": model, "variant": registration, **result.summary(), **figures.summary,
               "n_features": int(feats.x.shape[1]), **fitted_summary(fitted)}
    if "n_projected" in feats.meta:
        summary["n_projected"] = feats.meta["n_projected"]
    write_parquet(out_path, table, summary=summary)
    log.info("%s (%s, %s): %s", spec.label, session_id, registration, summary)
    return summary


@dataclass(frozen=True)
class IntervalSettings:
    """How the conformal intervals are made (``analysis.intervals``; :mod:`fingernail.evaluation.intervals`).

    ``difficulty_power`` 0 (the default) gives every image the same scale: normalising by the
    AAM's texture residual (γ 0.5, 1, 2) kept the coverage and widened the intervals on the
    mini study (docs/analysis.md), so the lab's own measure, the width, chose 0.
    """

    alpha: float = ALPHA
    difficulty_power: float = 0.0
    mondrian_bins: int = N_BINS
    placement_folds: int = 9

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any] | None) -> "IntervalSettings":
        return cls(**dict(cfg or {}))


@dataclass(frozen=True)
class IntervalFigures:
    """A model's intervals on one registration: per-image table columns, summary figures and
    the model-file meta of both calibrations."""

    columns: dict[str, np.ndarray]
    summary: dict[str, float]
    meta: dict[str, Any]
    placement_predictions: np.ndarray | None = None


@dataclass(frozen=True)
class ImageContext:
    """What a registration's intervals and monitor read besides the features, per image, read
    once for all its models (:meth:`read`): the texture residual, the trajectory and its grid
    region, the AAM parameters, and the AAM modes' standard deviations."""

    table: pd.DataFrame
    sd_shape: np.ndarray | None = None
    sd_texture: np.ndarray | None = None
    source: str = ""

    @classmethod
    def read(cls, registration_path: str | None = None, forces_path: str | None = None,
             session_dir: str | None = None, aam_path: str | None = None) -> "ImageContext":
        """From the registration table (``residual``, ``b_s``, ``b_g``), the forces table
        (``trajectory``), the session (its ``region_order``) and the registration's AAM."""
        parts = []
        if registration_path:
            reg = pd.read_parquet(registration_path)
            keep = [c for c in ("residual", "b_s", "b_g") if c in reg]
            parts.append(reg.set_index(reg["image"].astype(np.int64))[keep])
        if forces_path:
            forces = pd.read_parquet(forces_path, columns=["image", "trajectory"])
            t = forces.set_index(forces["image"].astype(np.int64))[["trajectory"]]
            if session_dir:
                order = read_session(session_dir).region_order
                t = t.assign(region=_trajectory_regions(t["trajectory"].to_numpy(), order))
            parts.append(t)
        table = pd.concat(parts, axis=1) if parts else pd.DataFrame(index=pd.Index([], dtype=np.int64))
        sd_shape = sd_texture = None
        if aam_path and "b_s" in table:
            aam = AAM.load(aam_path)
            sd_shape, sd_texture = np.sqrt(aam.shape.variances), np.sqrt(aam.levels[0].texture.variances)
        return cls(table, sd_shape, sd_texture, registration_path or forces_path or "")

    def column(self, name: str, numbers: np.ndarray) -> np.ndarray | None:
        """``name`` for the images ``numbers`` (None if not known)."""
        if name not in self.table:
            return None
        pos = self.table.index.get_indexer(np.asarray(numbers, np.int64))
        if (pos < 0).any():
            raise DataError(self.source, f"lacks {int((pos < 0).sum())} image(s) the model was validated on")
        return self.table[name].to_numpy()[pos]


def _trajectory_regions(trajectory: np.ndarray, region_order: str | None) -> np.ndarray | None:
    """Per image, the grid region its trajectory visits (``region_order``: one digit per
    trajectory 1, 2, …, :attr:`fingernail.io.session.Session.region_order`)."""
    if not region_order:
        return None
    t = np.asarray(trajectory, np.int64)
    if t.min() < 1 or t.max() > len(region_order):
        raise ValueError(f"trajectories {t.min()}–{t.max()} outside the region order's {len(region_order)}")
    return np.array([int(c) for c in region_order])[t - 1]


def interval_figures(model: Any, x: np.ndarray, f: np.ndarray, numbers: np.ndarray, result: Any,
                     state: object | None, study_seed: int, session_id: str, settings: IntervalSettings,
                     context: ImageContext) -> IntervalFigures:
    """Conformal intervals of a validated model, from the splits' held-out errors (``images``)
    and, when the images' trajectories are known (``context``), from folds of whole
    trajectories (``placements``: the model refitted ``placement_folds`` times; with their grid
    regions known, no fold holds out every visit of a region).

    The difficulty is the registration's texture residual (the prior methods and the oracle
    have none). Per calibration the figures are
    the held-out coverage and mean half-width per axis and of the 3-D ball
    (:func:`fingernail.evaluation.intervals.held_out_coverage`); the placements' folds also
    give the error on placements the model has not seen (``placements_rms_*``).
    """
    residual = context.column("residual", numbers)
    if residual is not None:
        residual = residual.astype(np.float64)
        residual = residual if np.isfinite(residual).any() else None
    opts = dict(residual=residual, difficulty_power=settings.difficulty_power, n_bins=settings.mondrian_bins,
                alpha=settings.alpha)
    errors = {"images": result.split_errors}
    summary: dict[str, float] = {}
    trajectory = context.column("trajectory", numbers)
    if trajectory is not None and np.unique(trajectory).size >= 2 and settings.placement_folds >= 2:
        folds = trajectory_folds(trajectory, settings.placement_folds,
                                 derive_rng(study_seed, session_id, "placement_folds"),
                                 region=context.column("region", numbers))
        by_placement = validate(model, x, f, folds, progress=False, state=state)
        errors["placements"] = by_placement.split_errors
        summary |= {f"placements_{k}": v for k, v in by_placement.summary().items() if k != "n_never_held_out"}
    columns: dict[str, np.ndarray] = {}
    meta: dict[str, Any] = {}
    for kind, e in errors.items():
        cov = held_out_coverage(e, f, **opts)
        columns |= cov.columns(kind)
        summary |= cov.summary(kind)
        meta |= calibrate(e, f, kind, **opts).to_meta()
    placed = None
    if "placements" in errors:   # each image is held out by exactly one fold
        placed = np.nanmean(errors["placements"], axis=0) + f
    return IntervalFigures(columns, summary, meta, placed)


def monitor_meta(context: ImageContext, numbers: np.ndarray, force_pred: np.ndarray | None, study_seed: int,
                 session_id: str) -> dict[str, Any]:
    """The re-placement monitor of a model on an AAM registration, as model-file meta
    (:func:`fingernail.evaluation.monitor.calibrate_monitor`): the registration's shape and
    texture parameters, the AAM's mode SDs and the model's predictions on placements it had not
    seen. Empty where one of them is missing (prior methods, the oracle, no trajectories)."""
    trajectory = context.column("trajectory", numbers)
    b_s, b_g = context.column("b_s", numbers), context.column("b_g", numbers)
    if force_pred is None or trajectory is None or b_s is None or b_g is None or context.sd_shape is None:
        return {}
    try:
        monitor = calibrate_monitor(np.stack(b_s), np.stack(b_g), context.sd_shape, context.sd_texture, force_pred,
                                    trajectory, derive_rng(study_seed, session_id, "monitor"))
    except (ValueError, np.linalg.LinAlgError) as exc:
        # too few images or trajectories for the monitor: the model still predicts, unwatched
        log.warning("%s: no re-placement monitor for this model (%s)", session_id, exc)
        return {}
    return monitor.to_meta()


def validate_models(outputs: Mapping[str, tuple[str, str]], registration: str, textures_path: str,
                    study_seed: int, session_id: str, *, textures: Mapping[str, np.ndarray] | None = None,
                    **options: Any) -> dict[str, dict[str, Any]]:
    """Every model of one registration validated in turn (the validation step of rule
    evaluate_registration).

    One job per data set and registration instead of one per model: a job's start-up (≈ 1 s of
    imports) and the textures' read (≈ 0.25 GB at the default scale) are paid once, and the
    models are validated in turn exactly as :func:`validate_model` validates each alone.

    Parameters
    ----------
    outputs
        Per model name, ``(validation_path, model_path)``; the models run in this order.
    registration, textures_path, study_seed, session_id
        As :func:`validate_model`.
    textures
        The textures artefact already in memory, else read from ``textures_path`` once.
    **options
        The remaining keyword arguments of :func:`validate_model`, the same for every model
        (what the intervals and the monitor read besides the features is read once here,
        :class:`ImageContext`).

    Returns
    -------
    dict
        Per model, its validation summary.
    """
    tex = textures if textures is not None else load_textures(textures_path)
    if "context" not in options:
        aam = options.get("aam_path") or options.get("frame_aam_path")
        options["context"] = ImageContext.read(options.get("registration_path"), options.get("forces_path"),
                                               options.get("session_dir"), aam)
    return {m: validate_model(m, registration, textures_path, out, model_path, study_seed, session_id,
                              textures=tex, **options)
            for m, (out, model_path) in outputs.items()}


def evaluate_registration(registration: str, *, session_dir: str, registration_path: str,
                                   frame_aam_path: str, forces_path: str, textures_path: str | None,
                                   regerror_path: str,
                                   outputs: Mapping[str, tuple[str, str]], study_seed: int, session_id: str,
                                   truth_dir: str | None, kernel: Mapping[str, float] | None = None,
                                   standard_registration_path: str | None = None, aam_path: str | None = None,
                                   interpolation: str = "linear", decoded_dir: str | None = None,
                                   **validation: Any) -> dict[str, Any]:
    """Rule evaluate_registration: a registration's textures, its registration error and its
    models' validation in one job.

    The chain every registration runs (:func:`fingernail.workflow.register.extract_textures`,
    :func:`compute_registration_error`, :func:`validate_models`), with the textures sampled
    once and kept in memory between the steps instead of written and read back by three jobs
    (one start-up instead of three or more, one read of the images); the textures are still
    written to ``textures_path`` for the rules that read them later (the standard
    registration's timing, reduction, maps and diagnostics; the oracle's in those diagnostics).
    Results are those of the three steps run apart.

    Parameters
    ----------
    registration
        The registration's name.
    session_dir, registration_path, frame_aam_path, forces_path, textures_path
        What :func:`~fingernail.workflow.register.extract_textures` reads and writes (the frame
        AAM: :func:`fingernail.vocab.frame_variant`); ``textures_path`` None: the textures stay
        in memory (the compared AAM variants': no later rule reads them, and writing them was
        ≈ 0.8 s of each job).
    regerror_path, truth_dir, kernel, standard_registration_path, aam_path, interpolation
        What :func:`compute_registration_error` writes and needs (``aam_path``: the variant's
        own AAM, for the error the dissertation's way and the AAM-parameter models).
    outputs, study_seed, session_id, **validation
        What :func:`validate_models` writes and needs (``registration_path``, ``session_dir``,
        ``forces_path``, ``aam_path`` and ``decoded_dir`` are passed on; ``landmarks_path`` for
        fixed crops and the models' ``settings`` go in ``validation``).

    Returns
    -------
    dict
        ``regerror``: the registration error's summary; ``validation``: per model, its summary;
        ``textures``: the textures artefact sampled (for a later step of the same job).
    """
    from fingernail.workflow.register import extract_textures

    tex = extract_textures(session_dir, registration_path, frame_aam_path, forces_path, textures_path, registration,
                           decoded_dir=decoded_dir)
    # what messages name the textures by when they are not written
    textures_path = textures_path or f"the textures of {registration_path}"
    regerror = compute_registration_error(textures_path, registration_path, regerror_path, truth_dir,
                                          **(kernel or {}), registration=registration,
                                          standard_registration_path=standard_registration_path,
                                          session_dir=session_dir if standard_registration_path else None,
                                          aam_path=aam_path if standard_registration_path else None,
                                          interpolation=interpolation, decoded_dir=decoded_dir, textures=tex)
    summaries = validate_models(outputs, registration, textures_path, study_seed, session_id, textures=tex,
                                registration_path=registration_path, session_dir=session_dir, aam_path=aam_path,
                                frame_aam_path=frame_aam_path,
                                forces_path=forces_path, decoded_dir=decoded_dir, **validation)
    return {"regerror": regerror, "validation": summaries, "textures": tex}


def validate_reduced(textures_path: str, out_path: str, study_seed: int, session_id: str,
                     removed_fractions: list[float], *, session_dir: str | None = None, n_splits: int = 100,
                     validation_fraction: float = 0.25, variance_kept: float = 0.99,
                     progress: bool = True) -> pd.DataFrame:
    """Rule validate_reduced: EigenNail on the full and on randomly reduced data sets (§4.5.2.2).

    One row per size (``removed_fraction`` 0 is the full set): ``n_images`` and the RMS
    figures over that subset's own 100 splits. The Gram matrix of all images is computed
    once; each subset's validation uses its block. With ``session_dir`` the table names the
    data set's calibration ``grid``.
    """
    spec = get_model("eigennail")
    feats = load_features(spec, "", textures_path)
    model = spec.make(variance_kept=variance_kept)
    gram = model.prepare(feats.x)
    rows = []
    for fraction, keep in reduced_subsets(len(feats.x), removed_fractions, study_seed, session_id).items():
        if fraction == 0:   # the validation's own splits, so that this row equals validate_model's
            splits = _splits_of(feats.numbers, session_dir, study_seed, session_id, n_splits, validation_fraction)
        else:
            splits = dataset_splits(study_seed, session_id, keep.size, n_splits, validation_fraction,
                                    tag=f"validation_splits/reduced/{fraction_label(fraction)}")
        res = validate(model, feats.x[keep], feats.forces[keep], splits, progress=progress,
                       desc=f"reduced {fraction:.2f}", state=gram[np.ix_(keep, keep)])
        rows.append({"removed_fraction": fraction, "n_images": int(keep.size), **res.summary()})
    return _write_per_size(out_path, rows, session_id, session_dir, "size reduction")


def _write_per_size(out_path: str, rows: list[dict[str, Any]], session_id: str, session_dir: str | None,
                    what: str) -> pd.DataFrame:
    """A per-size table of one data set, with its calibration ``grid`` when the session is given."""
    table = pd.DataFrame(rows)
    if session_dir:
        table.insert(0, "grid", read_session(session_dir).grid)
    write_parquet(out_path, table, summary={"session": session_id})
    log.info("%s %s:\n%s", session_id, what, table.to_string())
    return table


def compute_observability(textures_path: str, out_path: str, study_seed: int, session_id: str,
                          removed_fractions: list[float], matrix: str = "eigennail_design",
                          session_dir: str | None = None, variance_kept: float = VARIANCE_KEPT) -> pd.DataFrame:
    """Rule compute_observability: O1–O4 and the condition number (eqs 4.6–4.9) of the data
    set's calibration matrix (``matrix``, :mod:`fingernail.evaluation.observability`), full and
    reduced (the same subsets as :func:`validate_reduced`). Every row also carries the other
    reading's condition number (``<reading>_condition_number``), so both are in each table;
    with ``session_dir`` the table names the data set's calibration ``grid``."""
    if matrix not in MATRICES:
        raise ValueError(f"observability matrix must be one of {MATRICES}, got {matrix!r}")
    feats = load_features(get_model("eigennail"), "", textures_path)
    forces = feats.forces
    subsets = reduced_subsets(len(forces), removed_fractions, study_seed, session_id)
    model = EigenNail(variance_kept=variance_kept)
    gram = model.prepare(feats.x)
    unit = 1.0 / float(feats.meta.get("intensity_full_scale", 255.0))   # intensities on 0–1, as fig. 4.5
    rows = []
    for fraction, keep in subsets.items():
        values = {"eigennail_design": observability_indices(
                      eigennail_design_matrix(model.training_coordinates(gram, keep) * unit)),
                  "force_design": grid_observability(forces[keep], "force_design")}
        if matrix == "force_design_scaled":
            values["force_design_scaled"] = grid_observability(forces[keep], matrix)
        row = {"removed_fraction": fraction, "n_images": int(keep.size), "matrix": matrix, **values[matrix]}
        row.update({f"{name}_condition_number": v["condition_number"] for name, v in values.items() if name != matrix})
        rows.append(row)
    return _write_per_size(out_path, rows, session_id, session_dir, "observability")


def timed_rows(numbers: np.ndarray, n_images: int, study_seed: int, session_id: str,
               session_images: int | None = None) -> np.ndarray:
    """Rows of the ``numbers`` to time: the same seeded images of the session for every
    registration (so the variants' times are compared image for image, as §3.7's 100 images),
    those a registration set aside replaced by others it kept. ``session_images``: the
    session's image count (numbers 1 … n; default the largest number given)."""
    numbers = np.asarray(numbers, np.int64)
    if numbers.size == 0:
        return np.zeros(0, np.int64)
    # a seeded order of every image number of the session; the first n this registration kept
    order = derive_rng(study_seed, session_id, "timing").permutation(int(session_images or numbers.max()) + 1)
    chosen = order[np.isin(order, numbers)][:n_images]
    return np.flatnonzero(np.isin(numbers, chosen))


def time_models(model_paths: Mapping[str, str], textures_path: str | None, out_path: str, study_seed: int,
                session_id: str, registration: str, *, registration_path: str | None = None,
                aam_path: str | None = None, session_dir: str | None = None, n_images: int = 100,
                with_registration: bool = True, max_search_pixels: int | None = FitParams().max_pixels,
                textures: Mapping[str, np.ndarray] | None = None) -> pd.DataFrame:
    """Rule time_models: per-image prediction time of every saved model (§3.7), one core.

    The same ``n_images`` random images (seeded, :func:`timed_rows`) for every model and
    registration; each predicted alone from
    its features (registered pixels, AAM parameters, or the fixed crop cut from the frame
    with the box stored in the model file). With ``with_registration``, also the AAM search of
    each image from the previous image's registered landmarks (the tracking the registration
    does), reported as the row ``model = "registration"``, and per registered-image model the
    registration + prediction time of the same images (``with_registration_ms_*``).
    ``textures``: the textures artefact already in memory (rule evaluate_compared_variant times
    its chain in the job that sampled them; ``textures_path`` then only names it, or is None).
    """
    tex = textures if textures is not None else load_textures(textures_path)
    numbers = np.asarray(tex["image"], np.int64)
    session = read_session(session_dir) if session_dir else None
    rows_idx = timed_rows(numbers, n_images, study_seed, session_id, session.n_images if session else None)
    reg = pd.read_parquet(registration_path) if registration_path else None
    out = []
    reg_time = None
    if with_registration:
        if aam_path is None or session is None or reg is None:
            raise ValueError("registration timing needs the AAM, the session and the registration table")
        aam = AAM.load(aam_path)
        lms = np.stack(landmark_points(reg, "landmarks"))
        order = {int(k): i for i, k in enumerate(reg["image"])}
        pos = np.array([order[int(k)] for k in numbers[rows_idx]])
        images = read_images(session, numbers[rows_idx].tolist())
        starts = lms[np.maximum(pos - 1, 0)]          # the previous image's result, as in tracking
        reg_time = time_each(lambda i: fit(aam, images[i], starts[i], FitParams(max_pixels=max_search_pixels)), range(len(pos)))
        out.append({"model": "registration", "variant": registration, "features": "image", "n_features": aam.n_pixels,
                    **reg_time.row("predict")})
    pixels: dict[str, np.ndarray] = {}   # the timed images' registered pixels, per channel
    for name, path in model_paths.items():
        spec = get_model(name)
        model, meta = load_fitted_model(path)
        if spec.features == "registered":
            if spec.channel not in pixels:
                pixels[spec.channel] = registered_pixels(tex, spec.channel)[rows_idx]
            x = pixels[spec.channel]
        elif spec.features == "aam_parameters":
            x = load_features(spec, registration, textures_path, registration_path=registration_path,
                              aam_path=aam_path, textures=tex).x[rows_idx]
        else:
            if session is None:
                raise ValueError(f"timing {name!r} needs the session's images")
            x0, y0, x1, y1 = (int(v) for v in meta["crop_box"])
            x = crop_pixels(np.stack(read_images(session, numbers[rows_idx].tolist())), CropBox(x0, y0, x1, y1),
                            channel=spec.channel, block=int(meta["crop_block"]))
            if x.shape[1] != int(meta["n_features"]):
                raise ValueError(f"{path}: the crop gives {x.shape[1]} pixels, the model has {meta['n_features']}")
        t = time_predictions(model.predict, x, range(len(rows_idx)))
        row = {"model": name, "variant": registration, "features": spec.features, "n_features": x.shape[1],
               **t.row("predict")}
        if reg_time is not None and spec.features != "fixed_crop":
            # registration + prediction of the same images, image by image
            med, lo, hi = median_ci((reg_time.seconds + t.seconds) * 1e3)
            row.update(with_registration_ms_median=med, with_registration_ms_ci_low=lo,
                       with_registration_ms_ci_high=hi)
        out.append(row)
    table = pd.DataFrame(out)
    write_parquet(out_path, table, summary={"session": session_id, "variant": registration})
    log.info("%s %s timing:\n%s", session_id, registration, table.to_string())
    return table


def draw_contributions(model_paths: Mapping[str, str], aam_path: str, out_path: str, session_id: str,
                       registration: str) -> None:
    """Rule draw_contributions: the contribution maps of EigenNail, the LSM and the Texture
    Parameters Model (those configured) in the mean shape (eq. 4.10, figs 4.15–4.20)."""
    # matplotlib only here: the module's other rules (the many validation jobs) start faster
    from fingernail.study.contributions import figure_contributions, texture_model_maps

    aam = AAM.load(aam_path)
    rows = []
    for name, path in model_paths.items():
        model, meta = load_fitted_model(path)
        if name == "eigennail":
            rows.append(("EigenNail", model.maps() | {"mean": model.mean}, "mean pixels ḡ"))
        elif name == "lsm":
            rows.append((f"Linearized Sigmoid\n({model.n_kept} of {model.keep.size} pixels kept)", model.maps(),
                         "pixel offset d"))
        elif name == "texture_params":
            rows.append(("Texture Parameters", texture_model_maps(aam, model.coef, "green"),
                         "mean texture (normalised)"))
    figure_contributions(aam, rows, out_path, title=f"{session_id} {registration}: contribution of each pixel to force")
