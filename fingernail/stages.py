"""One function per analysis rule: read the rule's inputs, call the library, write outputs.

The Snakemake scripts under ``scripts/`` only unpack ``snakemake.input/output/params`` and
call these, so every stage can also be run (and tested) without Snakemake.
"""

from __future__ import annotations

import json
import logging
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from fingernail.annotate import AnnotationSource, annotation_file
from fingernail.io import Session, read_annotation, read_image, read_session, write_annotation
from fingernail.io.atomic import write_csv, write_json, write_npz, write_parquet
from fingernail.io.errors import DataError
from fingernail.seeds import derive_rng

log = logging.getLogger("fingernail")

FORCE_COLUMNS = ["fx_N", "fy_N", "fz_N"]


# ----------------------------------------------------------------------------- variants

@dataclass(frozen=True)
class Variant:
    """``{points}_{channel}``, e.g. ``75_rgb`` (the standard model)."""

    points: str
    channel: str

    @classmethod
    def parse(cls, text: str) -> "Variant":
        from fingernail.aam import CHANNELS
        from fingernail.contours import POINT_VARIANTS

        points, sep, channel = text.partition("_")
        if not sep or points not in POINT_VARIANTS or channel not in CHANNELS:
            raise ValueError(f"variant must be {{points}}_{{channel}} with points in {POINT_VARIANTS} "
                             f"and channel in {CHANNELS}, got {text!r}")
        return cls(points, channel)

    def __str__(self) -> str:
        return f"{self.points}_{self.channel}"


# ----------------------------------------------------------------------------- helpers

def load_images(session: Session, numbers: Sequence[int], workers: int = 2) -> list[np.ndarray]:
    """Read images ``numbers`` of ``session`` (PNG decoding in threads)."""
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        return list(pool.map(lambda k: read_image(session.image_path(int(k))), numbers))


def read_forces(path: str | os.PathLike[str]) -> pd.DataFrame:
    """``forces.parquet`` of the decode stage (image, fx_N, fy_N, fz_N, …)."""
    return pd.read_parquet(path)


def _landmarks_from_row(row: pd.Series) -> np.ndarray:
    return np.asarray(row["points"], np.float64).reshape(-1, 2)


# ----------------------------------------------------------------------------- stages

def select_training_stage(forces_path: str, out_path: str, study_seed: int, session_id: str,
                          core_shear_N: float = 0.5) -> pd.DataFrame:
    """Rule select_training (§3.4.1): force-space groups and one random image per group."""
    from fingernail.training import select_training

    forces = read_forces(forces_path)
    rng = derive_rng(study_seed, session_id, "select_training")
    table = select_training(forces[FORCE_COLUMNS].to_numpy(), rng, core_shear_N=core_shear_N)
    table.insert(0, "image", forces["image"].to_numpy()[table["image_index"].to_numpy()])
    write_parquet(out_path, table)
    return table


def annotation_source(session_dir: str, truth_dir: str | None, allow_simulated: bool,
                      study_seed: int) -> AnnotationSource:
    session = read_session(session_dir)
    tdir = Path(truth_dir) if truth_dir and Path(truth_dir).is_dir() else None
    return AnnotationSource(session, tdir, allow_simulated, study_seed)


def annotate_training_stage(session_dir: str, training_path: str, truth_dir: str | None,
                            out_dir: str, allow_simulated: bool, study_seed: int) -> dict[str, str]:
    """Rule annotate_training: the clicks of every training image, with their source.

    Raises :class:`fingernail.annotate.AnnotationsNeeded` listing every image that needs
    annotating when clicks are missing and the simulated annotator is not allowed.
    """
    src = annotation_source(session_dir, truth_dir, allow_simulated, study_seed)
    training = pd.read_parquet(training_path)
    numbers = training.loc[training["chosen"], "image"].astype(int).tolist()
    src.require(numbers)
    sources = {}
    out = Path(out_dir)
    for k in numbers:
        a, source = src.get(k)
        write_annotation(annotation_file(out, k), a)
        sources[a.image] = source
    write_json(out / "sources.json", sources)
    return sources


def read_used_annotations(directory: str | os.PathLike[str]) -> dict[int, Any]:
    """The annotations artefact of annotate_training, keyed by image number."""
    d = Path(directory)
    sources_path = d / "sources.json"
    if not sources_path.is_file():
        raise DataError(sources_path, "annotations artefact has no sources.json")
    sources = json.loads(sources_path.read_text())
    return {int(Path(name).stem): read_annotation(d / (Path(name).stem + ".json")) for name in sources}


def smooth_landmarks_table(annotations: dict[int, Any], points: str,
                           interpolation: str = "linear", images: dict[int, np.ndarray] | None = None,
                           snap_radius_px: float = 0.0) -> pd.DataFrame:
    """Landmarks of annotated images as a table (one row per image).

    ``interpolation`` is passed to :func:`fingernail.contours.smooth_landmarks`
    (``linear`` = the dissertation's B.1–B.5). With ``snap_radius_px > 0`` each landmark is
    then snapped onto the image edge (:mod:`fingernail.edge_snap`; ``images`` by number are
    required) and the row records ``snap_rms_px``, the RMS distance moved.
    """
    from fingernail.contours import ContourError, smooth_landmarks
    from fingernail.edge_snap import SnapParams, snap_landmarks

    snap = SnapParams(radius_px=float(snap_radius_px))
    if snap.enabled and images is None:
        raise ValueError("snapping landmarks to edges needs the annotated images")
    rows = []
    for number, a in sorted(annotations.items()):
        try:
            lm = smooth_landmarks(a.finger, a.nail, points, interpolation=interpolation)
        except ContourError as exc:
            raise DataError(a.image, f"clicked contours cannot be smoothed: {exc}") from None
        pts, moved = lm.points, np.zeros(len(lm.points))
        if snap.enabled:
            pts, moved = snap_landmarks(images[int(number)], lm.points, lm.n_finger, snap, lm.finger_segments)
        rows.append({"image": int(number), "points": pts.ravel().tolist(), "n_finger": lm.n_finger,
                     "n_nail": lm.n_nail, "variant": lm.variant,
                     "finger_segments": [list(s) for s in lm.finger_segments],
                     "snap_rms_px": float(np.sqrt(np.mean(moved ** 2)))})
    return pd.DataFrame(rows)


def smooth_contours_stage(annotations_dir: str, variant: str, out_path: str,
                          interpolation: str = "linear", snap_radius_px: float = 0.0,
                          session_dir: str | None = None) -> pd.DataFrame:
    """Rule smooth_contours: clicked contours -> smoothed landmarks of ``variant``.

    Snapping to edges (``snap_radius_px > 0``) reads the annotated images from ``session_dir``.
    """
    v = Variant.parse(variant)
    annotations = read_used_annotations(annotations_dir)
    images = None
    if snap_radius_px > 0:
        if session_dir is None:
            raise ValueError("snap_radius_px > 0 needs session_dir to read the annotated images")
        numbers = sorted(int(k) for k in annotations)
        images = dict(zip(numbers, load_images(read_session(session_dir), numbers)))
    table = smooth_landmarks_table(annotations, v.points, interpolation, images, snap_radius_px)
    write_parquet(out_path, table)
    return table


def _build(session: Session, landmarks: pd.DataFrame, channel: str, images: dict[int, np.ndarray] | None = None):
    from fingernail.aam import build_aam

    numbers = landmarks["image"].astype(int).tolist()
    imgs = [images[k] for k in numbers] if images is not None else load_images(session, numbers)
    segs = tuple(tuple(s) for s in landmarks["finger_segments"].iloc[0])
    return build_aam(imgs, [_landmarks_from_row(r) for _, r in landmarks.iterrows()], channel=channel,
                     n_finger=int(landmarks["n_finger"].iloc[0]), finger_segments=segs)


def build_aam_stage(session_dir: str, landmarks_path: str, variant: str, out_path: str):
    """Rule build_aam: shape, texture, appearance and search models from the training images."""
    session = read_session(session_dir)
    model = _build(session, pd.read_parquet(landmarks_path), Variant.parse(variant).channel)
    model.save(out_path)
    return model


def register_stage(session_dir: str, forces_path: str, landmarks_path: str, aam_path: str,
                   truth_dir: str | None, out_path: str, variant: str, study_seed: int,
                   allow_simulated: bool, max_passes: int = 3, jump_factor: float = 1.5,
                   group_method: str = "all", interpolation: str = "linear",
                   snap_radius_px: float = 0.0, progress: bool = True) -> pd.DataFrame:
    """Rule register: every image in capture order, with the refinement loop of §3.4.6."""
    from fingernail.aam import AAM
    from fingernail.registration import RegistrationParams, register_dataset

    session = read_session(session_dir)
    v = Variant.parse(variant)
    forces = read_forces(forces_path)
    numbers = forces["image"].astype(int).tolist()
    images = load_images(session, numbers)
    landmarks = pd.read_parquet(landmarks_path)
    index_of = {k: i for i, k in enumerate(numbers)}
    initial = AAM.load(aam_path)
    src = annotation_source(session_dir, truth_dir, allow_simulated, study_seed)
    extra: list[pd.DataFrame] = []
    by_number = dict(zip(numbers, images))

    def annotate(index: int) -> None:
        a, source = src.get(numbers[index])
        log.info("refinement: image %s annotated (%s) and added to the training set", a.image, source)
        extra.append(smooth_landmarks_table({numbers[index]: a}, v.points, interpolation,
                                            {numbers[index]: images[index]}, snap_radius_px))

    def build(train: list[int]):
        if not extra:
            return initial
        return _build(session, pd.concat([landmarks, *extra], ignore_index=True), v.channel, by_number)

    training = [index_of[int(k)] for k in landmarks["image"]]
    params = RegistrationParams(max_passes=max_passes, jump_factor=jump_factor, group_method=group_method)
    rng = derive_rng(study_seed, str(session.id), "register", variant)
    result = register_dataset(images, forces[FORCE_COLUMNS].to_numpy(), training, build, annotate, params,
                              rng, progress=progress, where=f"{session.id} {variant}",
                              names=[session.image_path(k).name for k in numbers])
    table = result.to_frame(numbers)
    table.insert(1, "n_finger", result.model.n_finger)
    n_added = len(result.added)
    if n_added:
        log.info("%d image(s) joined the training set during refinement: %s", n_added,
                 ", ".join(session.image_path(numbers[i]).name for i in sorted(result.added)))
    log.info("%s %s: %d images registered in %d pass(es); %d from automatic initialisation",
             session.id, variant, len(table), int(table["registration_pass"].max()),
             int((table["start"] == "auto").sum()))
    write_parquet(out_path, table)
    return table


def extract_textures_stage(session_dir: str, registration_path: str, aam_path: str, forces_path: str,
                           out_path: str) -> None:
    """Rule extract_textures: registered pixels (images × pixels per channel) + forces.

    Textures are warped to the mean shape of ``aam/{variant}.npz`` (raw intensities, not
    photometrically normalised) and stored as float16 — ample for 0–255 intensities.
    """
    from fingernail.aam import AAM, sample_texture

    session = read_session(session_dir)
    model = AAM.load(aam_path)
    reg = pd.read_parquet(registration_path)
    forces = read_forces(forces_path).set_index("image").loc[reg["image"]]
    numbers = reg["image"].astype(int).tolist()
    n_pts = model.n_landmarks
    x = np.empty((len(numbers), model.n_pixels * model.texture_shape(0)[2]), np.float16)
    for chunk in range(0, len(numbers), 64):
        ks = numbers[chunk:chunk + 64]
        for j, img in enumerate(load_images(session, ks)):
            lm = np.asarray(reg["landmarks"].iloc[chunk + j], np.float64).reshape(n_pts, 2)
            x[chunk + j] = sample_texture(model, img, lm)
    write_npz(out_path, compressed=False, textures=x, image=np.asarray(numbers, np.int64),
              forces=forces[FORCE_COLUMNS].to_numpy(np.float64), channel=np.array(model.channel),
              n_pixels=np.array(model.n_pixels), texture_shape=np.array(model.texture_shape(0)))


def load_textures(path: str | os.PathLike[str], channel: str | None = None) -> dict[str, np.ndarray]:
    """Read a textures NPZ; ``channel="green"`` picks the green block of an RGB texture."""
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    if channel is not None:
        d["textures"] = select_channel(d["textures"], str(d["channel"]), int(d["n_pixels"]), channel)
    return d


def select_channel(x: np.ndarray, stored: str, n_pixels: int, wanted: str) -> np.ndarray:
    """The ``wanted`` channel block of textures stored with channel layout ``stored``."""
    if stored == wanted:
        return x
    if stored == "rgb" and wanted in ("red", "green", "blue"):
        k = ("red", "green", "blue").index(wanted)
        return x[:, k * n_pixels:(k + 1) * n_pixels]
    if stored == "rgb" and wanted == "gray":
        return x.reshape(len(x), 3, n_pixels).astype(np.float32).mean(axis=1)
    raise ValueError(f"cannot take the {wanted} channel from {stored} textures")


def registration_error_stage(textures_path: str, registration_path: str, out_path: str,
                             truth_dir: str | None, kernel_width_N: float = 0.25,
                             cutoff_N: float = 0.5) -> dict[str, float]:
    """Rule registration_error (eqs 3.8–3.9), plus landmark error vs truth when simulated."""
    from fingernail.regerror import landmark_error_vs_truth, registration_error

    tex = load_textures(textures_path)
    reg = pd.read_parquet(registration_path)
    err = registration_error(tex["textures"].astype(np.float32), tex["forces"],
                             kernel_width_N=kernel_width_N, cutoff_N=cutoff_N)
    table = err.to_frame().drop(columns="image_index")
    table.insert(0, "image", tex["image"])
    summary: dict[str, float] = {"regerror_rms": err.dataset_rms, "regerror_mean_rms": err.mean_rms,
                                 "regerror_n_isolated": err.n_isolated}
    if truth_dir and Path(truth_dir).is_dir():
        from fingernail.io.truth import read_truth

        truth, contours = read_truth(truth_dir)
        pos = pd.Index(contours["image"]).get_indexer(tex["image"])
        if (pos < 0).any():
            raise DataError(Path(truth_dir) / "contours.npz", "truth lacks some registered images")
        n_finger = int(_n_finger(reg))
        lm = np.stack([np.asarray(v, np.float64).reshape(-1, 2) for v in reg["landmarks"]])
        rms = landmark_error_vs_truth(lm, n_finger, contours["finger"][pos], contours["nail"][pos])
        table["landmark_rms_px"] = rms
        summary.update(landmark_rms_median_px=float(np.nanmedian(rms)), landmark_rms_max_px=float(np.nanmax(rms)))
    write_parquet(out_path, table, summary=summary)
    return summary


def _n_finger(reg: pd.DataFrame) -> int:
    if "n_finger" in reg.columns:
        return int(reg["n_finger"].iloc[0])
    raise DataError(None, "registration table lacks n_finger")


def _validation_table(result, numbers: np.ndarray, prefix: str) -> tuple[pd.DataFrame, dict[str, float]]:
    table = result.to_frame().drop(columns="image_index")
    table.insert(0, "image", numbers)
    summary = {f"{prefix}_{k}": v for k, v in result.summary().items()}
    return table, summary


def validate_stage(x: np.ndarray, forces: np.ndarray, numbers: np.ndarray, out_path: str, study_seed: int,
                   session_id: str, key: str, prefix: str, n_splits: int = 100,
                   validation_fraction: float = 0.25, variance_kept: float = 0.99,
                   progress: bool = True) -> dict[str, float]:
    """EigenNail Magnitude Model validated over repeated random splits (§4.5.1.2)."""
    from fingernail.models.eigennail import EigenNailFactory
    from fingernail.validation import repeated_random_splits, validate

    # the same splits for every model of a data set, so models are compared on equal terms
    rng = derive_rng(study_seed, session_id, "validation_splits")
    splits = repeated_random_splits(len(x), n_splits, validation_fraction, rng)
    result = validate(EigenNailFactory(variance_kept=variance_kept), x, forces, splits,
                      progress=progress, desc=f"validate {key}")
    table, summary = _validation_table(result, numbers, prefix)
    write_parquet(out_path, table, summary=summary)
    return summary


def validate_eigennail_stage(textures_path: str, out_path: str, study_seed: int, session_id: str,
                             **kw: Any) -> dict[str, float]:
    """Rule validate_eigennail: EigenNail on the registered green-channel pixels (eq. 4.3)."""
    tex = load_textures(textures_path, channel="green")
    return validate_stage(tex["textures"].astype(np.float32), tex["forces"], tex["image"], out_path,
                          study_seed, session_id, "eigennail", "eigennail", **kw)


def validate_crop_baseline_stage(session_dir: str, forces_path: str, landmarks_path: str, textures_path: str,
                                 out_path: str, study_seed: int, session_id: str, **kw: Any) -> dict[str, float]:
    """Rule validate_baseline: EigenNail on fixed, unregistered crops of the same images.

    The crop is the bounding box of the training images' landmarks (the finger region as
    annotated), identical for every image, downsampled to about as many pixels as the
    registered textures — the comparison registration is for.
    """
    from fingernail.baseline import crop_pixels, fixed_crop_box

    session = read_session(session_dir)
    forces = read_forces(forces_path)
    lms = pd.read_parquet(landmarks_path)
    pts = np.concatenate([_landmarks_from_row(r) for _, r in lms.iterrows()])
    numbers = forces["image"].astype(int).to_numpy()
    w, h = session.image_size
    box = fixed_crop_box(pts, (h, w, 3))
    with np.load(textures_path) as z:
        target = int(z["n_pixels"])
    x = np.concatenate([crop_pixels(load_images(session, numbers[i:i + 64]), box, channel="green",
                                    target_pixels=target) for i in range(0, len(numbers), 64)])
    return validate_stage(x.astype(np.float32), forces[FORCE_COLUMNS].to_numpy(), numbers, out_path,
                          study_seed, session_id, "fixed crop", "baseline", **kw)


def summarize_stage(session_ids: Sequence[str], registration: Sequence[str], regerror: Sequence[str],
                    eigennail: Sequence[str], baseline: Sequence[str], out_parquet: str, out_csv: str,
                    out_figure: str) -> pd.DataFrame:
    """Rule summarize: the study table (one row per data set) and the fig. 3.22-style figure."""
    from fingernail.figures import figure_force_rms
    from fingernail.io.atomic import read_parquet_summary
    from fingernail.io.paths import SessionId
    from fingernail.study import summarize

    rows = []
    for sid, reg_p, err_p, en_p, bl_p in zip(session_ids, registration, regerror, eigennail, baseline):
        s = SessionId.parse(sid)
        reg = pd.read_parquet(reg_p, columns=["image", "converged", "registration_pass", "training"])
        row: dict[str, Any] = {"subject": s.subject, "finger": s.finger, "led": s.led,
                               "n_images": len(reg), "n_registered": int(reg["converged"].sum()),
                               "n_training": int(reg["training"].sum()),
                               "passes": int(reg["registration_pass"].max())}
        for p in (err_p, en_p, bl_p):
            row.update(read_parquet_summary(p))
        if "eigennail_rms_overall_N" in row and "baseline_rms_overall_N" in row:
            row["baseline_minus_registered_N"] = row["baseline_rms_overall_N"] - row["eigennail_rms_overall_N"]
        rows.append(row)
    table = summarize(rows)
    write_parquet(out_parquet, table)
    write_csv(out_csv, table)
    figure_force_rms(table, out_figure)
    return table
