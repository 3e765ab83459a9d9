"""Rule functions of ``rules/evaluate.smk``: registration error and validated force prediction."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.evaluation.validation import repeated_random_splits, validate
from fingernail.io import read_images, read_session
from fingernail.io.atomic import write_parquet
from fingernail.io.forces import read_forces
from fingernail.landmarks.table import landmark_points
from fingernail.models import get_model
from fingernail.models.features import fixed_crop_features, registered_pixels
from fingernail.registration.error import landmark_error_vs_truth_dir, registration_error
from fingernail.registration.textures import load_textures
from fingernail.seeds import derive_rng
from fingernail.vocab import FORCE_COLUMNS

log = logging.getLogger("fingernail")


def compute_registration_error(textures_path: str, registration_path: str, out_path: str, truth_dir: str | None,
                               kernel_width_N: float = 0.25, cutoff_N: float = 0.5) -> dict[str, float]:
    """Rule registration_error (eqs 3.8–3.9), plus landmark error vs truth when simulated."""
    tex = load_textures(textures_path)
    err = registration_error(tex["textures"].astype(np.float32), tex["forces"],
                             kernel_width_N=kernel_width_N, cutoff_N=cutoff_N)
    table = err.to_frame().drop(columns="image_index")
    table.insert(0, "image", tex["image"])
    summary: dict[str, float] = {"regerror_rms": err.dataset_rms, "regerror_mean_rms": err.mean_rms,
                                 "regerror_n_isolated": err.n_isolated}
    if truth_dir and Path(truth_dir).is_dir():
        reg = pd.read_parquet(registration_path, columns=["image", "landmarks", "n_finger"])
        rms = landmark_error_vs_truth_dir(reg["image"], np.stack(landmark_points(reg, "landmarks")),
                                          int(reg["n_finger"].iloc[0]), truth_dir)
        table["landmark_rms_px"] = rms
        summary.update(landmark_rms_median_px=float(np.nanmedian(rms)), landmark_rms_max_px=float(np.nanmax(rms)))
    write_parquet(out_path, table, summary=summary)
    log.info("registration error: %s", summary)
    return summary


def validate_model(model: str, textures_path: str, out_path: str, study_seed: int, session_id: str, *,
                   session_dir: str | None = None, forces_path: str | None = None,
                   landmarks_path: str | None = None, n_splits: int = 100, validation_fraction: float = 0.25,
                   variance_kept: float = 0.99, progress: bool = True) -> dict[str, float]:
    """Rule validate: the registered ``model`` over repeated random splits (§4.5.1.2).

    Every model of a data set is validated on the same splits (seeded by the session), so
    models are compared on equal terms. Features by the model's registry entry
    (:data:`fingernail.models.MODELS`): ``registered`` reads the variant's textures;
    ``fixed_crop`` crops the session's images (``session_dir``, ``forces_path``) around the
    training landmarks (``landmarks_path``), with as many pixels as the textures have.
    The summary keys (kept in the Parquet metadata) are prefixed with the model name.
    """
    spec = get_model(model)
    if spec.features == "registered":
        tex = load_textures(textures_path)
        x, forces, numbers = registered_pixels(tex, spec.channel), tex["forces"], tex["image"]
    else:
        if session_dir is None or forces_path is None or landmarks_path is None:
            raise ValueError(f"model {model!r} crops the images: session_dir, forces_path and landmarks_path are needed")
        session = read_session(session_dir)
        table = read_forces(forces_path)
        numbers = table["image"].astype(int).to_numpy()
        with np.load(textures_path) as z:
            n_pixels = int(z["n_pixels"])
        x = fixed_crop_features(lambda ks: read_images(session, ks), numbers, session.image_size,
                                np.concatenate(landmark_points(pd.read_parquet(landmarks_path))), n_pixels,
                                spec.channel)
        forces = table[list(FORCE_COLUMNS)].to_numpy()
    rng = derive_rng(study_seed, session_id, "validation_splits")
    splits = repeated_random_splits(len(x), n_splits, validation_fraction, rng)
    result = validate(spec.make(variance_kept=variance_kept), x, forces, splits, progress=progress,
                      desc=f"validate {model}")
    table = result.to_frame().drop(columns="image_index")
    table.insert(0, "image", numbers)
    summary = {f"{model}_{k}": v for k, v in result.summary().items()}
    write_parquet(out_path, table, summary=summary)
    log.info("%s (%s): %s", spec.label, session_id, summary)
    return summary
