"""Rule functions of ``rules/register.smk``: training images, their clicks, landmarks, the AAM,
the registration of every image and the registered textures."""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Mapping

import numpy as np
import pandas as pd

from fingernail.aam import AAM, build_aam
from fingernail.io import Session, read_images, read_session
from fingernail.io.atomic import write_parquet
from fingernail.io.forces import read_forces
from fingernail.landmarks.sources import AnnotationSource, read_used_annotations, write_used_annotations
from fingernail.landmarks.table import finger_segments, landmark_points, smooth_landmarks_table
from fingernail.registration.dataset import RegistrationParams, register_dataset
from fingernail.registration.textures import sample_textures, write_textures
from fingernail.registration.training import select_training
from fingernail.seeds import derive_rng
from fingernail.vocab import FORCE_COLUMNS, Variant

log = logging.getLogger("fingernail")


def select_training_images(forces_path: str, out_path: str, study_seed: int, session_id: str,
                           core_shear_N: float = 0.5) -> pd.DataFrame:
    """Rule select_training (§3.4.1): force-space groups and one random image per group."""
    forces = read_forces(forces_path)
    rng = derive_rng(study_seed, session_id, "select_training")
    table = select_training(forces[list(FORCE_COLUMNS)].to_numpy(), rng, core_shear_N=core_shear_N)
    table.insert(0, "image", forces["image"].to_numpy()[table["image_index"].to_numpy()])
    write_parquet(out_path, table)
    chosen = table.loc[table["chosen"]]
    log.info("%s: %d training images from %d groups: %s", session_id, len(chosen), table["group"].nunique(),
             ", ".join(f"{k:06d}.png" for k in chosen["image"]))
    return table


def annotate_training_images(session_dir: str, training_path: str, truth_dir: str | None, out_dir: str,
                             allow_simulated: bool, study_seed: int) -> dict[str, str]:
    """Rule annotate_training: the clicks of every training image, with their source.

    Raises :class:`fingernail.landmarks.sources.AnnotationsNeeded` listing every image that
    needs annotating when clicks are missing and the simulated annotator is not allowed.
    """
    src = AnnotationSource.for_session(session_dir, truth_dir, allow_simulated, study_seed)
    training = pd.read_parquet(training_path)
    numbers = training.loc[training["chosen"], "image"].astype(int).tolist()
    src.require(numbers)
    sources = write_used_annotations(out_dir, {k: src.get(k) for k in numbers})
    log.info("annotations of %d training images; sources: %s", len(sources), dict(Counter(sources.values())))
    return sources


def smooth_contours(annotations_dir: str, variant: str, out_path: str, interpolation: str = "linear",
                    snap_radius_px: float = 0.0, session_dir: str | None = None) -> pd.DataFrame:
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
        images = dict(zip(numbers, read_images(read_session(session_dir), numbers)))
    table = smooth_landmarks_table(annotations, v.points, interpolation, images, snap_radius_px)
    write_parquet(out_path, table)
    log.info("%d training images smoothed to %s landmarks (%s interpolation)", len(table), variant, interpolation)
    if snap_radius_px > 0:
        log.info("snapped to edges within %.1f px: RMS move per image %s px", snap_radius_px,
                 ", ".join(f"{v:.2f}" for v in table["snap_rms_px"]))
    return table


def _build(session: Session, landmarks: pd.DataFrame, channel: str,
           images: Mapping[int, np.ndarray] | None = None) -> AAM:
    """The AAM of the landmarks table's images (read from the session unless given)."""
    numbers = landmarks["image"].astype(int).tolist()
    imgs = [images[k] for k in numbers] if images is not None else read_images(session, numbers)
    return build_aam(imgs, landmark_points(landmarks), channel=channel,
                     n_finger=int(landmarks["n_finger"].iloc[0]), finger_segments=finger_segments(landmarks))


def build_model(session_dir: str, landmarks_path: str, variant: str, out_path: str) -> AAM:
    """Rule build_aam: shape, texture, appearance and search models from the training images."""
    landmarks = pd.read_parquet(landmarks_path)
    model = _build(read_session(session_dir), landmarks, Variant.parse(variant).channel)
    model.save(out_path)
    log.info("%s AAM: %d landmarks, %d pixels per channel, %d training images", variant, model.n_landmarks,
             model.n_pixels, len(landmarks))
    return model


def register_images(session_dir: str, forces_path: str, landmarks_path: str, aam_path: str,
                    truth_dir: str | None, out_path: str, variant: str, study_seed: int,
                    allow_simulated: bool, max_passes: int = 3, jump_factor: float = 1.5,
                    group_method: str = "all", interpolation: str = "linear",
                    snap_radius_px: float = 0.0, progress: bool = True) -> pd.DataFrame:
    """Rule register: every image in capture order, with the refinement loop of §3.4.6."""
    session = read_session(session_dir)
    v = Variant.parse(variant)
    forces = read_forces(forces_path)
    numbers = forces["image"].astype(int).tolist()
    images = read_images(session, numbers)
    landmarks = pd.read_parquet(landmarks_path)
    index_of = {k: i for i, k in enumerate(numbers)}
    initial = AAM.load(aam_path)
    src = AnnotationSource.for_session(session_dir, truth_dir, allow_simulated, study_seed)
    extra: list[pd.DataFrame] = []
    by_number = dict(zip(numbers, images))

    def annotate(index: int) -> None:
        a, source = src.get(numbers[index])
        log.info("refinement: image %s annotated (%s) and added to the training set", a.image, source)
        extra.append(smooth_landmarks_table({numbers[index]: a}, v.points, interpolation,
                                            {numbers[index]: images[index]}, snap_radius_px))

    def build(train: list[int]) -> AAM:
        if not extra:
            return initial
        return _build(session, pd.concat([landmarks, *extra], ignore_index=True), v.channel, by_number)

    training = [index_of[int(k)] for k in landmarks["image"]]
    params = RegistrationParams(max_passes=max_passes, jump_factor=jump_factor, group_method=group_method)
    rng = derive_rng(study_seed, str(session.id), "register", variant)
    result = register_dataset(images, forces[list(FORCE_COLUMNS)].to_numpy(), training, build, annotate, params,
                              rng, progress=progress, where=f"{session.id} {variant}",
                              names=[session.image_path(k).name for k in numbers])
    table = result.to_frame(numbers)
    table.insert(1, "n_finger", result.model.n_finger)
    if result.added:
        log.info("%d image(s) joined the training set during refinement: %s", len(result.added),
                 ", ".join(session.image_path(numbers[i]).name for i in sorted(result.added)))
    log.info("%s %s: %d images registered in %d pass(es); %d from automatic initialisation",
             session.id, variant, len(table), int(table["registration_pass"].max()),
             int((table["start"] == "auto").sum()))
    write_parquet(out_path, table)
    return table


def extract_textures(session_dir: str, registration_path: str, aam_path: str, forces_path: str,
                     out_path: str) -> None:
    """Rule extract_textures: registered pixels (images × pixels per channel) + forces."""
    session = read_session(session_dir)
    model = AAM.load(aam_path)
    reg = pd.read_parquet(registration_path)
    forces = read_forces(forces_path).set_index("image").loc[reg["image"]]
    numbers = reg["image"].astype(int).tolist()
    landmarks = np.stack(landmark_points(reg, "landmarks"))
    x = sample_textures(model, lambda ks: read_images(session, ks), numbers, landmarks)
    write_textures(out_path, x, numbers, forces[list(FORCE_COLUMNS)].to_numpy(np.float64), model)
    log.info("%s: textures of %d images, %d pixels each, written to %s", session.id, len(numbers), x.shape[1],
             out_path)
