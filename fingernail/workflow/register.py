"""Rule functions of ``rules/register.smk``: training images, their clicks, landmarks, the AAM,
the registration of every image (by the AAM, a prior method, a conversion or the oracle) and
the registered textures."""

from __future__ import annotations

import logging
from collections import Counter
from contextlib import contextmanager
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.aam import AAM, AAMParams
from fingernail.aam.model import read_params
from fingernail.aam import build_aam as build_appearance_model
from fingernail.io import DataError, Session, read_images, read_session
from fingernail.io.decoded import image_reader, image_sequence
from fingernail.io.atomic import write_parquet
from fingernail.io.forces import read_forces
from fingernail.landmarks.sources import (AnnotationSource, AnnotationsNeeded, read_used_annotations,
                                         write_needed, write_used_annotations)
from fingernail.progress import progress as progress_bar
from fingernail.landmarks.table import finger_segments, landmark_points, smooth_landmarks_table
from fingernail.io.stereo import read_stereo_pair
from fingernail.registration.convert import convert_landmarks, oracle_from_truth
from fingernail.registration.marks3d import MarksParams, detect_marks, failed_marks_table, register_marks, triangulate
from fingernail.registration.sequential import REGISTRATION_SETTINGS, RegistrationParams, frame_reason, register_dataset
from fingernail.registration.prior import (TUNED_METHODS, TUNING_GRID, PriorParams, register_prior, template_index,
                                          tune_prior)
from fingernail.registration.textures import sample_textures, textures_artefact, write_textures
from fingernail.registration import training as training_selection
from fingernail.seeds import derive_rng
from fingernail import vocab
from fingernail.vocab import FORCE_COLUMNS, Variant, frame_variant

log = logging.getLogger("fingernail")


def select_training(forces_path: str, out_path: str, study_seed: int, session_id: str,
                           core_shear_N: float = 0.5) -> pd.DataFrame:
    """Rule select_training (§3.4.1): force-space groups and one random image per group."""
    forces = read_forces(forces_path)
    rng = derive_rng(study_seed, session_id, "select_training")
    table = training_selection.select_training(forces[list(FORCE_COLUMNS)].to_numpy(), rng,
                                               core_shear_N=core_shear_N)
    table.insert(0, "image", forces["image"].to_numpy()[table["image_index"].to_numpy()])
    write_parquet(out_path, table)
    chosen = table.loc[table["chosen"]]
    log.info("%s: %d training images from %d groups: %s", session_id, len(chosen), table["group"].nunique(),
             ", ".join(f"{k:06d}.png" for k in chosen["image"]))
    return table


@contextmanager
def recording_needed(results_dir: Path, rule: str):
    """On :class:`AnnotationsNeeded`, record its images in ``annotations_needed.json`` of the
    data set (``fingernail-annotate``'s default list) before the error stops the rule."""
    try:
        yield
    except AnnotationsNeeded as exc:
        path = write_needed(results_dir, exc.images, rule)
        log.error("the images to annotate are listed in %s; fingernail-annotate %s opens them", path,
                  Path(exc.path).parent)
        raise


def annotate_training(session_dir: str, training_path: str, truth_dir: str | None, out_dir: str,
                             allow_simulated: bool, study_seed: int) -> dict[str, str]:
    """Rule annotate_training: the clicks of every training image, with their source.

    The training images are the chosen ones of ``training.parquet`` (an image whose finger is not
    in view replaced by its group's nearest that is) and every other image the session's own
    annotations click.

    Raises :class:`fingernail.landmarks.sources.AnnotationsNeeded` listing every image that
    needs annotating when clicks are missing and the simulated annotator is not allowed.
    """
    src = AnnotationSource.for_session(session_dir, truth_dir, allow_simulated, study_seed)
    training = pd.read_parquet(training_path)
    numbers = [training_selection.in_view_member(training, int(k), src.in_view, src.session.image_path)
               for k in training.loc[training["chosen"], "image"].astype(int)]
    # every other image the session's annotator clicked trains the model too (an image added by
    # an earlier run's refinement, or a registration corrected by hand)
    extra = [k for k in src.clicked() if k not in numbers]
    if extra:
        log.info("%d more hand-clicked image(s) of the session join the training set: %s", len(extra),
                 ", ".join(f"{k:06d}.png" for k in extra))
    numbers += extra
    with recording_needed(Path(training_path).parent, "annotate_training"):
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


def _build(session: Session, landmarks: pd.DataFrame, channel: str, images: Mapping[int, np.ndarray] | None,
           params: AAMParams) -> AAM:
    """The AAM of the landmarks table's images (read from the session unless given), built with
    ``params`` (the refinement of its training clicks among them)."""
    numbers = landmarks["image"].astype(int).tolist()
    imgs = [images[k] for k in numbers] if images is not None else read_images(session, numbers)
    return build_appearance_model(imgs, landmark_points(landmarks), channel=channel, params=params,
                                  n_finger=int(landmarks["n_finger"].iloc[0]),
                                  finger_segments=finger_segments(landmarks))


def build_aam(session_dir: str, landmarks_path: str, variant: str, out_path: str,
              registration: Mapping | RegistrationParams | None = None) -> AAM:
    """Rule build_aam: shape, texture, appearance and search models from the training images.

    ``registration``: the configuration's ``analysis.registration`` (or part of it; only how
    a model is built, :attr:`RegistrationParams.aam`, is used)."""
    landmarks = pd.read_parquet(landmarks_path)
    params = RegistrationParams.from_config(registration).aam
    model = _build(read_session(session_dir), landmarks, Variant.parse(variant).channel, None, params)
    model.save(out_path)
    log.info("%s AAM: %d landmarks, %d pixels per channel, %d training images", variant, model.n_landmarks,
             model.n_pixels, len(landmarks))
    return model


def refined_aam(session_dir: str, landmarks_path: str, refined_landmarks_path: str, variant: str,
                aam_path: str) -> AAM | None:
    """The AAM the refinement loop of rule register_images rebuilt (§3.4.6), from the training
    landmarks it wrote (``landmarks/refined/{variant}.parquet``) with the build settings of the
    initial model ``aam_path`` (as that loop does); None when no image joined (the initial AAM
    of ``landmarks_path`` is then the only one)."""
    initial = pd.read_parquet(landmarks_path)
    refined = pd.read_parquet(refined_landmarks_path)
    if set(refined["image"].astype(int)) == set(initial["image"].astype(int)):
        return None
    return _build(read_session(session_dir), refined, Variant.parse(variant).channel, None, read_params(aam_path))


def register_images(session_dir: str, forces_path: str, landmarks_path: str, aam_path: str,
                    truth_dir: str | None, out_path: str, variant: str, study_seed: int,
                    allow_simulated: bool, registration: Mapping | RegistrationParams | None = None,
                    interpolation: str = "linear", snap_radius_px: float = 0.0, progress: bool = True,
                    decoded_dir: str | None = None, refined_landmarks_path: str | None = None) -> pd.DataFrame:
    """Rule register: every image in capture order, with the refinement loop of §3.4.6.

    ``registration``: the configuration's ``analysis.registration`` (or the
    :class:`~fingernail.registration.sequential.RegistrationParams` themselves; None = their
    defaults). ``interpolation`` and ``snap_radius_px`` smooth the clicks of images added to the
    training set, as rule smooth_contours does. ``truth_dir``: a simulated session's truth, for
    its simulated annotator only. ``decoded_dir``: the session's decoded copy
    (:mod:`fingernail.io.decoded`, made if missing), else (or without disk space for it) the PNGs.
    ``refined_landmarks_path``: where to write the training landmarks of the model the last
    pass searched with (the initial ones plus those the refinement added; :func:`refined_aam`
    rebuilds that model from them — a table of a few kB where the model is tens of MB)."""
    session = read_session(session_dir)
    v = Variant.parse(variant)
    forces = read_forces(forces_path)
    numbers = forces["image"].astype(int).tolist()
    params = RegistrationParams.from_config(registration)
    # from PNGs, the search starts on the first image decoded; the rest decode while it runs
    with image_sequence(session, numbers, decoded_dir) as images:
        landmarks = pd.read_parquet(landmarks_path)
        index_of = {k: i for i, k in enumerate(numbers)}
        initial = AAM.load(aam_path)
        src = AnnotationSource.for_session(session_dir, truth_dir, allow_simulated, study_seed)
        extra: list[pd.DataFrame] = []
        by_number = _ImagesByNumber(images, index_of)

        def annotate(index: int) -> None:
            a, source = src.get(numbers[index])
            if not a.in_view:   # only images not known to be out of view are picked
                raise DataError(session.image_path(numbers[index]), "its annotation says the finger is not wholly "
                                "in view, so it cannot join the training set")
            log.info("refinement: image %s annotated (%s) and added to the training set", a.image, source)
            extra.append(smooth_landmarks_table({numbers[index]: a}, v.points, interpolation,
                                                {numbers[index]: images[index]}, snap_radius_px))

        def build(train: list[int]) -> AAM:
            if not extra:
                return initial
            return _build(session, pd.concat([landmarks, *extra], ignore_index=True), v.channel, by_number,
                          initial.params)

        training = [index_of[int(k)] for k in landmarks["image"]]
        rng = derive_rng(study_seed, str(session.id), "register", variant)
        with recording_needed(Path(forces_path).parent, f"register_images ({variant}, refinement §3.4.6)"):
            result = register_dataset(images, forces[list(FORCE_COLUMNS)].to_numpy(), training, build, annotate,
                                      params, rng, progress=progress, where=f"{session.id} {variant}",
                                      names=[session.image_path(k).name for k in numbers],
                                      annotatable=lambda i: src.in_view(numbers[i]))
        table = result.to_frame(numbers)
        table.insert(1, "n_finger", result.model.n_finger)
        if result.added:
            log.info("%d image(s) joined the training set during refinement: %s", len(result.added),
                     ", ".join(session.image_path(numbers[i]).name for i in sorted(result.added)))
        log.info("%s %s: %d images registered in %d pass(es); %d from automatic initialisation",
                 session.id, variant, len(table) - len(result.set_aside), int(table["registration_pass"].max()),
                 int((table["start"] == "auto").sum()))
        log_set_aside(table, f"{session.id} {variant}")
        if refined_landmarks_path is not None:
            used = {numbers[i] for i in result.training}
            refined = pd.concat([landmarks, *extra], ignore_index=True)
            write_parquet(refined_landmarks_path, refined[refined["image"].astype(int).isin(used)])
        # the settings travel with the registration: live prediction registers new frames so
        write_parquet(out_path, table, summary={REGISTRATION_SETTINGS: params.to_config()})
        return table


class _ImagesByNumber(Mapping):
    """Images by image number, each waited for only when asked for."""

    def __init__(self, images: Sequence[np.ndarray], index_of: dict[int, int]) -> None:
        self._images, self._index_of = images, index_of

    def __getitem__(self, k: int) -> np.ndarray:
        return self._images[self._index_of[int(k)]]

    def __iter__(self):
        return iter(self._index_of)

    def __len__(self) -> int:
        return len(self._index_of)


def log_set_aside(table: pd.DataFrame, what: str) -> None:
    """Name every image a registration set aside, with its reason (a warning: never silent)."""
    aside = table.loc[table["set_aside"]]
    if len(aside):
        log.warning("%s: %d of %d image(s) set aside, left out of textures, models and statistics:\n%s", what,
                    len(aside), len(table), "\n".join(f"  {int(k):06d}.png: {r}"
                                                       for k, r in zip(aside["image"], aside["set_aside_reason"])))


def frame_check(table: pd.DataFrame, frame_size: tuple[int, int] | None, tolerance_px: float = 1.0,
                inherited: pd.DataFrame | None = None) -> pd.DataFrame:
    """``table`` with ``set_aside`` / ``set_aside_reason``: images whose landmarks leave the
    ``frame_size`` image (:func:`fingernail.registration.sequential.frame_reason`), and those
    set aside in ``inherited`` (the registration this one was derived from)."""
    reasons = [""] * len(table)
    if frame_size is not None:
        reasons = [frame_reason(lm, frame_size, tolerance_px) for lm in landmark_points(table, "landmarks")]
    if inherited is not None and "set_aside" in inherited:
        before = dict(zip(inherited["image"].astype(int), inherited["set_aside_reason"].where(inherited["set_aside"], "")))
        reasons = [r or before.get(int(k), "") for k, r in zip(table["image"], reasons)]
    out = table.copy()
    out["set_aside"] = [bool(r) for r in reasons]
    out["set_aside_reason"] = reasons
    return out


def frame_size_of(session: Session) -> tuple[int, int]:
    """The session's image size ``(width, height)`` (its camera AOI)."""
    return int(session.camera["aoi"][2]), int(session.camera["aoi"][3])


def method_table(numbers: Sequence[int], landmarks: np.ndarray, n_finger: int, method: str,
                 converged: np.ndarray | None = None, training: Sequence[int] = (),
                 extra: pd.DataFrame | None = None) -> pd.DataFrame:
    """A registration table for a registration without an AAM search: the columns every
    consumer reads (``image, n_finger, landmarks, converged, start, registration_pass,
    training, added_after_pass, set_aside, set_aside_reason``; none set aside) plus the
    method's own (``extra``, row for row)."""
    n = len(numbers)
    table = pd.DataFrame({
        "image": np.asarray(numbers, np.int64), "n_finger": int(n_finger),
        "landmarks": [np.asarray(v, np.float64).ravel().tolist() for v in landmarks],
        "converged": np.ones(n, bool) if converged is None else np.asarray(converged, bool),
        "start": method, "registration_pass": 1,
        "training": np.isin(np.asarray(numbers), np.asarray(list(training), np.int64)),
        "added_after_pass": 0, "set_aside": False, "set_aside_reason": ""})
    if extra is not None:
        table = pd.concat([table, extra.drop(columns=[c for c in extra if c in table]).reset_index(drop=True)],
                          axis=1)
    return table


TUNING_IMAGES = 24
"""Images of a data set, evenly spread over the session, its feature methods are tuned on."""


def prior_template(forces_path: str, landmarks_path: str) -> tuple[list[int], int, np.ndarray, pd.DataFrame]:
    """The prior methods' template: the data set's image numbers, the index of the annotated
    training image nearest zero force, its standard landmarks ``(p, 2)`` and the landmarks table."""
    forces = read_forces(forces_path)
    numbers = forces["image"].astype(int).tolist()
    landmarks = pd.read_parquet(landmarks_path)
    index_of = {k: i for i, k in enumerate(numbers)}
    annotated = [int(k) for k in landmarks["image"]]
    t = template_index(forces[list(FORCE_COLUMNS)].to_numpy(), [index_of[k] for k in annotated])
    return numbers, t, landmark_points(landmarks)[annotated.index(numbers[t])], landmarks


def _failed_images(table: pd.DataFrame) -> str:
    """'; N failed, kept with the template's pose …' for the log (empty if none failed)."""
    failed = table.loc[~table["converged"], "image"]
    if not len(failed):
        return ""
    shown = ", ".join(f"{k:06d}.png" for k in failed[:20]) + (" …" if len(failed) > 20 else "")
    return f"; {len(failed)} failed, kept with the template's pose and flagged converged = False: {shown}"


def register_prior_method(method: str, session_dir: str, forces_path: str, landmarks_path: str,
                             out_path: str, study_seed: int, params: Mapping | None = None,
                             progress: bool = True, frame_tolerance_px: float = 1.0,
                             decoded_dir: str | None = None) -> pd.DataFrame:
    """Rule register_prior_method (§3.2.1): every image by a method from before the AAM.

    The template is the annotated training image nearest zero force; its standard
    landmarks (``landmarks_path``) are carried to every image by the method's similarity.
    ``params``: ``analysis.prior_methods``; with ``tune`` (default) the feature methods'
    settings are first chosen for the data set (:func:`fingernail.registration.prior.tune_prior`).
    Images from the decoded copy ``decoded_dir`` (:mod:`fingernail.io.decoded`, made if missing)
    when given, else the PNGs.
    """
    session = read_session(session_dir)
    numbers, t, template_lm, landmarks = prior_template(forces_path, landmarks_path)
    full_scale = float(2 ** session.bits - 1)
    seeds = derive_rng(study_seed, str(session.id), "register", method).integers(0, 2 ** 31 - 1, len(numbers))
    read = image_reader(session, decoded_dir)
    prior_params = PriorParams(**(params or {}))
    template_image = read([numbers[t]])[0]
    if prior_params.tune and method in TUNED_METHODS:
        # as the dissertation did per data set, but by what needs no truth (registered share, inliers)
        sample = numbers[::max(1, len(numbers) // TUNING_IMAGES)][:TUNING_IMAGES]
        prior_params, trials = tune_prior(method, template_image, read(sample), prior_params, full_scale)
        log.info("%s %s: settings tuned on %d images (registered share, then median inliers):\n%s\nchosen: %s",
                 session.id, method, len(sample), trials.to_string(),
                 {k: getattr(prior_params, k) for k in TUNING_GRID})
    chunks = (read(numbers[c:c + 64]) for c in range(0, len(numbers), 64))
    with progress_bar(total=len(numbers), desc=f"register {method}", unit="img", disable=not progress) as bar:
        fits = register_prior(method, chunks, template_image, template_lm, seeds,
                              prior_params, full_scale, progress=bar.update)
    lm = np.stack(landmark_points(fits, "landmarks"))
    table = method_table(numbers, lm, int(landmarks["n_finger"].iloc[0]), method, fits["converged"].to_numpy(),
                         [numbers[t]], fits.drop(columns=["landmarks", "converged"]))
    table = frame_check(table, frame_size_of(session), frame_tolerance_px)
    log_set_aside(table, f"{session.id} {method}")
    log.info("%s %s: template %06d.png; %d of %d images registered%s", session.id, method, numbers[t],
             int(table["converged"].sum()), len(table), _failed_images(table))
    write_parquet(out_path, table)
    return table


def register_marks_3d(session_dir: str, forces_path: str, landmarks_path: str, out_path: str,
                      settings: Mapping | None = None, progress: bool = True, frame_tolerance_px: float = 1.0,
                      decoded_dir: str | None = None) -> pd.DataFrame:
    """Rule register_marks_3d (§3.2.1): every image by the 2-D-to-3-D registration.

    The finger's 3-D model comes from the session's stereo pair (:mod:`fingernail.io.stereo`);
    the template is the annotated training image nearest zero force, as for the other prior
    methods, and its standard landmarks are lifted onto the model through its own marks.
    ``settings``: ``analysis.marks_3d`` (:class:`~fingernail.registration.marks3d.MarksParams`).
    """
    session = read_session(session_dir)
    root = Path(session_dir).parent if Path(session_dir).name == "session.json" else Path(session_dir)
    first, second, calibration = read_stereo_pair(root, session.camera)
    numbers, t, template_lm, landmarks = prior_template(forces_path, landmarks_path)
    full_scale = float(2 ** session.bits - 1)
    params = MarksParams(**(settings or {}))
    read = image_reader(session, decoded_dir)
    try:
        model = triangulate(detect_marks(first, params, full_scale), detect_marks(second, params, full_scale),
                            calibration, params)
        log.info("%s marks_3d: %d marks in the stereo model, heights %.1f–%.1f px above the stereo axis",
                 session.id, len(model.points), model.points[:, 2].min(), model.points[:, 2].max())
        chunks = (read(numbers[c:c + 64]) for c in range(0, len(numbers), 64))
        with progress_bar(total=len(numbers), desc="register marks_3d", unit="img", disable=not progress) as bar:
            fits = register_marks(chunks, model, read([numbers[t]])[0], template_lm, params, full_scale,
                                  progress=bar.update)
    except ValueError as e:
        # the method fails on the whole data set (its marks were not found): every image keeps the
        # template's landmarks, flagged, as a prior method's failed image does
        log.warning("%s marks_3d: the data set cannot be registered (%s): every image keeps the template's "
                    "landmarks and is flagged converged = False", session.id, e)
        fits = failed_marks_table(len(numbers), template_lm)
    lm = np.stack(landmark_points(fits, "landmarks"))
    table = method_table(numbers, lm, int(landmarks["n_finger"].iloc[0]), vocab.MARKS_METHOD,
                         fits["converged"].to_numpy(), [numbers[t]], fits.drop(columns=["landmarks", "converged"]))
    table = frame_check(table, frame_size_of(session), frame_tolerance_px)
    log_set_aside(table, f"{session.id} {vocab.MARKS_METHOD}")
    residual = float(np.nanmedian(fits["residual_px"])) if fits["converged"].any() else float("nan")
    log.info("%s marks_3d: template %06d.png; %d of %d images registered (median %.0f marks fitted, residual "
             "median %.2f px)%s", session.id, numbers[t], int(table["converged"].sum()), len(table),
             float(np.median(fits["n_inliers"])), residual, _failed_images(table))
    write_parquet(out_path, table)
    return table


def convert_registration(registration_path: str, out_path: str, points: str = "sides",
                         interpolation: str = "linear", frame_size: tuple[int, int] | None = None,
                         frame_tolerance_px: float = 1.0) -> pd.DataFrame:
    """Rule convert_registration: the standard registration's contours converted to the
    ``points`` model with no registration of its own (Convert Sides, §3.7)."""
    reg = pd.read_parquet(registration_path)
    numbers = reg["image"].astype(int).tolist()
    lm, n_finger, _, ok = convert_landmarks(np.stack(landmark_points(reg, "landmarks")),
                                            int(reg["n_finger"].iloc[0]), points, interpolation,
                                            names=[f"{registration_path}: image {k}" for k in numbers],
                                            hold_failures=True)
    table = method_table(numbers, lm, n_finger, f"convert_{points}", reg["converged"].to_numpy() & ok,
                         reg.loc[reg["training"], "image"].astype(int).tolist(),
                         pd.DataFrame({"converted": ok}))
    table = frame_check(table, frame_size, frame_tolerance_px, inherited=reg)
    write_parquet(out_path, table)
    held = [k for k, good in zip(numbers, ok) if not good]
    log.info("%d registered images converted to the %s model (%s interpolation)%s", int(ok.sum()), points,
             interpolation, f"; {len(held)} could not be and hold the nearest converted image's landmarks, "
             f"flagged converged = False: {', '.join(f'{k:06d}.png' for k in held[:20])}" if held else "")
    return table


def register_oracle(forces_path: str, truth_dir: str, out_path: str, points: str = "75",
                    frame_size: tuple[int, int] | None = None, frame_tolerance_px: float = 1.0) -> pd.DataFrame:
    """Rule register_oracle: the true contours resampled like the standard landmarks (simulated
    only); images whose true contours leave the ``frame_size`` image are set aside."""
    numbers = read_forces(forces_path)["image"].astype(int).tolist()
    lm, n_finger, _ = oracle_from_truth(truth_dir, numbers, points)
    table = frame_check(method_table(numbers, lm, n_finger, "oracle"), frame_size, frame_tolerance_px)
    log_set_aside(table, "oracle")
    write_parquet(out_path, table)
    log.info("oracle: the true contours of %d images resampled to %s landmarks", len(table), points)
    return table


def extract_textures(session_dir: str, registration_path: str, aam_path: str, forces_path: str,
                     out_path: str | None, registration: str | None = None, decoded_dir: str | None = None,
                     channel: str = "rgb") -> dict[str, np.ndarray]:
    """The textures of rule evaluate_registration: registered RGB pixels (images × pixels per channel) + forces, in
    the frame (mean shape, triangulation) of ``aam_path``, the registration's frame AAM
    (``channel``: another channel choice, for a caller that needs only it).
    Images from the decoded copy ``decoded_dir`` (:mod:`fingernail.io.decoded`, made if missing)
    when given, else the PNGs. Returns the artefact's arrays (as
    :func:`fingernail.registration.textures.load_textures` would read them), written to
    ``out_path`` unless it is None (no later rule reads them)."""
    session = read_session(session_dir)
    model = AAM.load(aam_path)
    reg = pd.read_parquet(registration_path)
    aside = reg["set_aside"].to_numpy(bool) if "set_aside" in reg else np.zeros(len(reg), bool)
    if aside.any():
        log.info("%d image(s) set aside by the registration are left out: %s", int(aside.sum()),
                 ", ".join(f"{int(k):06d}.png" for k in reg.loc[aside, "image"]))
        reg = reg.loc[~aside]
    forces = read_forces(forces_path).set_index("image").loc[reg["image"]]
    numbers = reg["image"].astype(int).tolist()
    landmarks = np.stack(landmark_points(reg, "landmarks"))
    if landmarks.shape[1] != model.n_landmarks:
        want = f" ({frame_variant(registration)} frame)" if registration else ""
        raise DataError(registration_path, f"{landmarks.shape[1]} landmarks per image, but the frame AAM "
                        f"{aam_path}{want} has {model.n_landmarks}")
    x = sample_textures(model, image_reader(session, decoded_dir), numbers, landmarks, channel)
    f = forces[list(FORCE_COLUMNS)].to_numpy(np.float64)
    if out_path is None:
        log.info("%s: %s textures of %d images, %d pixels each", session.id, channel, len(numbers), x.shape[1])
        return textures_artefact(x, numbers, f, model, channel)
    arrays = write_textures(out_path, x, numbers, f, model, channel)
    log.info("%s: %s textures of %d images, %d pixels each, written to %s", session.id, channel, len(numbers),
             x.shape[1], out_path)
    return arrays
