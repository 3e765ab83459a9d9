"""Registering a whole data set with the AAM (dissertation §3.4.6, fig. 3.2).

Every image is searched in capture order, each search starting from the previous image's
result. The dissertation placed a manual pose on the first image and re-placed it by hand
after jumps; here the first image, and any image whose search from the previous result
looks like a jump, start from :func:`fingernail.aam.initialise` instead — no manual pose.

Images whose search does not converge are set aside. After the pass they are grouped, one
random member of each group is annotated and added to the training set, the models are
rebuilt and the set-aside images registered again; this repeats until none remain or
``max_passes`` is reached, and then fails loudly naming the images (§3.4.6).

Beyond the dissertation: an image whose finger is partly outside the frame cannot be
registered (there are no pixels where part of the model lies), and it must not take the
data set down with it. An image whose registered shape reaches more than
``frame_tolerance_px`` beyond the image, converged or not, is *set aside* for good
(:func:`frame_reason` says which edge and how far): it is never picked for annotation, it is
kept in the registration table with ``set_aside = True`` and its reason, and the textures,
models and statistics leave it out and count it. No image is ever dropped silently.
"""

from __future__ import annotations

import functools
import logging
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import cv2
import numpy as np
import pandas as pd

from fingernail.aam import AAM, AAMParams, FitParams, FitResult, InitParams, fit, initialise
from fingernail.aam.search import SearchImage
from fingernail.progress import progress as progress_bar
from fingernail.registration.training import group_images

log = logging.getLogger("fingernail")

START_AUTO = "auto"
START_PREVIOUS = "previous"
EDGES = ("left", "top", "right", "bottom")


def frame_reason(landmarks: np.ndarray, size: tuple[int, int], tolerance_px: float = 1.0) -> str:
    """Why one shape ``(L, 2)`` is outside the frame (``""`` if it is not), e.g. ``"finger
    outside the frame: 9 of 75 landmarks beyond the top edge (up to 14.2 px)"``."""
    lm = np.asarray(landmarks, float)
    w, h = size
    beyond = np.stack([-lm[:, 0], -lm[:, 1], lm[:, 0] - (w - 1), lm[:, 1] - (h - 1)], axis=1)   # (L, 4)
    parts = []
    for e, name in enumerate(EDGES):
        out = beyond[:, e] > tolerance_px
        if out.any():
            parts.append(f"{int(out.sum())} of {len(lm)} landmarks beyond the {name} edge "
                         f"(up to {beyond[out, e].max():.1f} px)")
    return "finger outside the frame: " + "; ".join(parts) if parts else ""


class RegistrationFailed(RuntimeError):
    """Images still unregistered after the last refinement pass."""

    def __init__(self, images: Sequence[int | str], passes: int, where: str = "") -> None:
        self.images = list(images)
        shown = ", ".join(str(i) for i in self.images[:30]) + (" …" if len(self.images) > 30 else "")
        super().__init__(
            f"{where + ': ' if where else ''}{len(self.images)} image(s) did not converge after "
            f"{passes} registration pass(es): {shown}. Annotate one of them (see annotations/) or "
            "raise registration.max_passes."
        )


@dataclass(frozen=True)
class RegistrationParams:
    """Settings of the data-set registration.

    Attributes
    ----------
    fit
        Search settings for every image.
    jump_factor
        A search from the previous result whose residual exceeds ``jump_factor`` × the
        median residual of the images registered so far (or that does not converge)
        counts as a jump: the image is searched again from the automatic initialisation
        and the better of the two results is kept.
    jump_shift_px
        Beyond the dissertation: a converged search whose residual rose is a jump only if the
        image itself moved since the image of the last good fit (:func:`image_motion`: its
        translation by phase correlation at least this many pixels, or a correlation peak
        under :data:`STILL_RESPONSE`, which a turn or a change of scale gives). A large force
        change raises the residual too (the colours change), and then the finger is still where
        the previous result put it, so the initialisation would only find the same place
        again. None: every such search counts as a jump.
    max_passes
        Registration passes in all, the first included (the dissertation needed at most 2).
    frame_tolerance_px
        A registered shape reaching further than this beyond the image sets its image aside
        (the finger is partly outside the frame).
    group_method
        How set-aside images are grouped before one per group joins the training set
        (:func:`fingernail.registration.training.group_images`): ``"all"`` = one group, the literal
        reading of §3.4.6 (one image added per pass); ``"force"`` = force-space groups.
    kernel_rounds
        Beyond the dissertation: after the passes above, rounds of adding training images
        where the registration is worst by a measure a lab has, the kernel registration error
        (eqs 3.8–3.9, :func:`fingernail.registration.error.registration_error`). Each round
        annotates ``kernel_images`` images of highest kernel error (the worst of each
        force-space group, the groups in order of their worst), rebuilds the model and
        registers every image again; the round is kept only if the data set's kernel error
        falls, else the registration before it stands and the rounds end. 0 = §3.4.6 as written.
    kernel_images
        Training images added per kernel round.
    annotation_refinement_rounds, annotation_refinement_weight, annotation_refinement_folds
        Beyond the dissertation: groupwise refinement of the training landmarks before every
        model is built (:mod:`fingernail.aam.refinement`: each round moves each training
        image's landmarks ``weight`` of the way to its fit by the model of the other training
        images — every other image (``folds`` None, leave one out) or the other folds').
        0 rounds = the clicks as they are, as §3.4 builds the model.
    """

    fit: FitParams = field(default_factory=FitParams)
    jump_factor: float = 1.5
    jump_shift_px: float | None = None
    max_passes: int = 3
    frame_tolerance_px: float = 1.0
    group_method: str = "all"
    kernel_rounds: int = 0
    kernel_images: int = 6
    annotation_refinement_rounds: int = 0
    annotation_refinement_weight: float = 0.5
    annotation_refinement_folds: int | None = None

    CONFIG_KEYS: ClassVar[tuple[str, ...]] = ("max_passes", "jump_factor", "jump_shift_px", "frame_tolerance_px", "group_method", "max_search_pixels",
                   "kernel_rounds", "kernel_images", "annotation_refinement_rounds",
                   "annotation_refinement_weight", "annotation_refinement_folds")
    """The keys of the workflow's ``analysis.registration`` (``max_search_pixels`` is the search's
    :attr:`FitParams.max_pixels`); their schema defaults are this class's (tested)."""

    @classmethod
    def from_config(cls, settings: "Mapping[str, Any] | RegistrationParams | None") -> "RegistrationParams":
        """The settings of a configuration's ``analysis.registration`` (missing keys: defaults)."""
        if isinstance(settings, RegistrationParams):
            return settings
        s = dict(settings or {})
        unknown = set(s) - set(cls.CONFIG_KEYS)
        if unknown:
            raise ValueError(f"unknown registration settings {sorted(unknown)}; expected {cls.CONFIG_KEYS}")
        fit_params = FitParams(max_pixels=s.pop("max_search_pixels")) if "max_search_pixels" in s else FitParams()
        return cls(fit=fit_params, **s)

    def to_config(self) -> dict[str, Any]:
        """These settings as a configuration's ``analysis.registration``.

        Returns
        -------
        dict
            Every key of :attr:`CONFIG_KEYS`; :meth:`from_config` of it gives these settings back.

        Raises
        ------
        ValueError
            :attr:`fit` differs from the search's defaults in more than its lattice
            (``max_search_pixels``), which a configuration cannot say.
        """
        if self.fit != FitParams(max_pixels=self.fit.max_pixels):
            raise ValueError(f"a configuration holds only the search's max_search_pixels, not {self.fit}")
        out = {k: getattr(self, k) for k in self.CONFIG_KEYS if k != "max_search_pixels"}
        return out | {"max_search_pixels": self.fit.max_pixels}

    def __post_init__(self) -> None:
        if self.kernel_rounds < 0 or self.kernel_images < 1:
            raise ValueError(f"kernel_rounds must be >= 0 and kernel_images >= 1, got {self.kernel_rounds} and "
                             f"{self.kernel_images}")
        if self.jump_shift_px is not None and self.jump_shift_px < 0:
            raise ValueError(f"jump_shift_px must be >= 0 or None, got {self.jump_shift_px}")
        _ = self.aam   # AAMParams refuses bad refinement settings here

    AAM_KEYS: ClassVar[tuple[str, ...]] = ("annotation_refinement_rounds", "annotation_refinement_weight",
                                           "annotation_refinement_folds")
    """The keys of ``analysis.registration`` that say how a model is built (:attr:`aam`); the
    others only search with it."""

    @classmethod
    def aam_settings(cls, settings: "Mapping[str, Any]") -> dict[str, Any]:
        """Of a configuration's ``analysis.registration``, the settings of how a model is built
        and only those (rule build_aam's params: changing the search does not rebuild models)."""
        return {k: settings[k] for k in cls.AAM_KEYS if k in settings}

    @property
    def aam(self) -> AAMParams:
        """How every model of the registration is built (its training landmarks' refinement)."""
        return AAMParams(refine_rounds=self.annotation_refinement_rounds,
                         refine_weight=self.annotation_refinement_weight,
                         refine_folds=self.annotation_refinement_folds)


REGISTRATION_SETTINGS = "registration_settings"
"""The key of a registration table's summary (:func:`fingernail.io.atomic.write_parquet`) that
holds the settings it was registered with (:meth:`RegistrationParams.to_config`)."""


def read_registration_settings(path: str | os.PathLike[str]) -> RegistrationParams | None:
    """The settings a registration table was registered with.

    Parameters
    ----------
    path
        A registration table, ``results/{subject}/{finger}_{led}/registration/{variant}.parquet``.

    Returns
    -------
    RegistrationParams or None
        None if the table does not record them (written before they were kept).

    Raises
    ------
    DataError
        The table cannot be read, or records settings this version does not know.
    """
    from fingernail.io.atomic import read_parquet_summary
    from fingernail.io.errors import DataError, unreadable

    try:
        summary = read_parquet_summary(path)
    except (OSError, ValueError) as e:    # pyarrow's errors derive from these
        raise unreadable(path, "the registration table cannot be read", e) from None
    settings = summary.get(REGISTRATION_SETTINGS)
    if settings is None:
        return None
    try:
        return RegistrationParams.from_config(settings)
    except (TypeError, ValueError) as e:
        raise DataError(path, f"records registration settings this version cannot use: {e}") from e


@dataclass
class ImageFit:
    """The registration of one image."""

    index: int
    result: FitResult
    start: str
    registration_pass: int


SHIFT_SCALE = 0.25
"""Images are compared for :func:`image_motion` at a quarter of their size (a few hundred µs)."""
STILL_RESPONSE = 0.9
"""Phase correlation's peak (1 for a pure translation) below which an image counts as moved
whatever its shift: a 10° turn or a 10 % change of scale gives ≈ 0.65–0.8 and a small shift;
between a default data set's consecutive images it is under 0.9 for 1–3 % of them."""


@dataclass(frozen=True)
class ImageMotion:
    """How an image moved since another: the translation [px] and phase correlation's peak."""

    shift_px: float
    response: float

    def moved(self, min_shift_px: float) -> bool:
        """Whether the finger may have moved: shifted at least ``min_shift_px`` or not a pure shift."""
        return self.shift_px >= min_shift_px or self.response < STILL_RESPONSE


def shift_view(image: np.ndarray) -> np.ndarray:
    """The grey, quarter-size float32 view of an image that :func:`image_motion` compares."""
    g = np.asarray(image)
    if g.ndim == 3:
        g = cv2.cvtColor(np.ascontiguousarray(g[..., :3]), cv2.COLOR_RGB2GRAY)
    small = cv2.resize(g, None, fx=SHIFT_SCALE, fy=SHIFT_SCALE, interpolation=cv2.INTER_AREA)
    return small.astype(np.float32)


@functools.lru_cache(maxsize=8)
def _hann(shape: tuple[int, int]) -> np.ndarray:
    return cv2.createHanningWindow(shape[::-1], cv2.CV_32F)


def motion_since(previous_view: np.ndarray | None, image: np.ndarray, params: "RegistrationParams"
                 ) -> tuple[np.ndarray | None, ImageMotion | None]:
    """The view of ``image`` and how it moved since ``previous_view`` (the image of the last good
    fit; None: no motion known), or (None, None) when ``params`` has no image-motion jump rule."""
    if params.jump_shift_px is None:
        return None, None
    view = shift_view(image)
    return view, (image_motion(previous_view, view) if previous_view is not None else None)


def image_motion(previous_view: np.ndarray, view: np.ndarray) -> ImageMotion:
    """How the image content moved between two :func:`shift_view` views: the translation in
    full-size pixels and the correlation peak (phase correlation with a Hann window)."""
    (dx, dy), response = cv2.phaseCorrelate(previous_view, view, _hann(view.shape))
    return ImageMotion(float(np.hypot(dx, dy) / SHIFT_SCALE), float(response))


def fit_from_previous(model: AAM, image: np.ndarray, previous: FitResult | None, typical: float,
                      params: RegistrationParams, rng: np.random.Generator,
                      motion: ImageMotion | None = None) -> tuple[FitResult, bool]:
    """One image of a sequence: searched from the previous image's result; when that search does
    not converge or its residual jumps above ``params.jump_factor`` × ``typical`` (the running
    median residual; NaN = none yet), searched again from the automatic initialisation, and
    the better of the two kept. Without a previous result, from the automatic initialisation.
    ``motion``: how the image moved since the image ``previous`` was fitted on
    (:func:`image_motion`); with ``params.jump_shift_px`` set, a converged search of an image
    that did not move is kept.

    Returns the fit and whether it came from the automatic initialisation. The workflow's
    registration and live prediction (:mod:`fingernail.live.tracker`) both register this way.
    """
    init = InitParams(fit_params=params.fit)
    if previous is not None:
        r = fit(model, image, previous.landmarks, params.fit)
        if r.converged and (not np.isfinite(typical) or r.residual <= params.jump_factor * typical):
            return r, False
        if (r.converged and params.jump_shift_px is not None and motion is not None
                and not motion.moved(params.jump_shift_px)):
            return r, False
        a = initialise(model, SearchImage(image), rng=rng, params=init)
        return (a, True) if a.residual < r.residual else (r, False)
    return initialise(model, image, rng=rng, params=init), True


def register_sequence(
    model: AAM,
    images: Sequence[np.ndarray],
    indices: Sequence[int],
    params: RegistrationParams,
    rng: np.random.Generator,
    registration_pass: int = 1,
    starts: dict[int, FitResult] | None = None,
    progress: bool = True,
) -> dict[int, ImageFit]:
    """Search ``images[i]`` for ``i`` in ``indices`` (in that order), each from the last.

    Parameters
    ----------
    starts
        Earlier converged results by image index: an image whose immediate predecessor in
        capture order is here starts from it (used when re-registering set-aside images).
    """
    out: dict[int, ImageFit] = {}
    residuals: list[float] = []
    previous: FitResult | None = None
    last_index = None
    starts = starts or {}
    previous_view = None      # the image ``previous`` was fitted on, as image_shift_px compares it
    for i in progress_bar(indices, desc=f"register pass {registration_pass}", unit="img", disable=not progress):
        if last_index is None or i != last_index + 1:
            previous = starts.get(i - 1)
            previous_view = shift_view(images[i - 1]) if previous is not None and params.jump_shift_px is not None else None
        typical = float(np.median(residuals)) if residuals else np.nan
        image = images[i]
        view, motion = motion_since(previous_view, image, params)
        result, reinitialised = fit_from_previous(model, image, previous, typical, params, rng, motion)
        out[i] = ImageFit(i, result, START_AUTO if reinitialised else START_PREVIOUS, registration_pass)
        if result.converged:
            residuals.append(result.residual)
            previous, previous_view = result, view
        # after a failure the next image still starts from the last good result
        last_index = i
    return out


@dataclass
class DatasetRegistration:
    """Outcome of :func:`register_dataset`."""

    fits: list[ImageFit]
    training: list[int]
    added: dict[int, int]  # image index -> pass after which it joined the training set
    model: AAM
    set_aside: dict[int, str] = field(default_factory=dict)  # image index -> reason

    def to_frame(self, numbers: Sequence[int]) -> pd.DataFrame:
        """Per image: landmarks, pose, b_s, b_g, c, residual, iterations, converged, pass,
        ``set_aside`` and ``set_aside_reason``."""
        rows = []
        for f in self.fits:
            r = f.result
            rows.append({
                "image": int(numbers[f.index]),
                "landmarks": np.asarray(r.landmarks, np.float64).ravel().tolist(),
                "tx_px": r.pose.tx, "ty_px": r.pose.ty, "theta_rad": r.pose.theta, "scale": r.pose.scale,
                "b_s": np.asarray(r.b_s, np.float64).tolist(),
                "b_g": np.asarray(r.b_g, np.float64).tolist(),
                "c": np.asarray(r.c, np.float64).tolist(),
                "residual": float(r.residual),
                "iterations": list(r.iterations),
                "total_iterations": int(sum(r.iterations)),
                "converged": bool(r.converged),
                "start": f.start,
                "registration_pass": int(f.registration_pass),
                "training": f.index in self.training,
                "added_after_pass": int(self.added.get(f.index, 0)),
                "set_aside": f.index in self.set_aside,
                "set_aside_reason": self.set_aside.get(f.index, ""),
            })
        return pd.DataFrame(rows)


def register_dataset(
    images: Sequence[np.ndarray],
    forces: np.ndarray,
    training: Sequence[int],
    build: Callable[[list[int]], AAM],
    annotate: Callable[[int], None],
    params: RegistrationParams,
    rng: np.random.Generator,
    progress: bool = True,
    where: str = "",
    names: Sequence[str] | None = None,
    annotatable: Callable[[int], bool] | None = None,
) -> DatasetRegistration:
    """Register every image; refine the training set until all converge (§3.4.6).

    Parameters
    ----------
    images
        The data set in capture order.
    forces
        ``(n, 3)`` measured forces (for grouping set-aside images).
    training
        Indices of the initial training images (already annotated).
    build
        ``build(training_indices) -> AAM``; called once per pass.
    annotate
        ``annotate(index)`` makes the clicks of a newly chosen training image available to
        ``build`` (it raises if nobody can supply them).
    params, rng
        Settings and the generator for auto-initialisation and picking group members.
    where, names
        The data set and its image names, for the error message.
    annotatable
        ``annotatable(index)``: whether the annotator can click that image (its finger wholly
        in view); others are not picked. Default: every image whose fit stays in the frame.

    Raises
    ------
    RegistrationFailed
        If images remain unconverged after ``params.max_passes`` passes (images whose finger
        is outside the frame are set aside instead, see the module docstring).
    """
    n = len(images)
    shape = np.shape(images[0]) if n else ()
    size = (int(shape[1]), int(shape[0])) if len(shape) >= 2 else None
    train = list(training)
    added: dict[int, int] = {}
    model = build(train)
    fits = register_sequence(model, images, range(n), params, rng, 1, progress=progress)

    def outside() -> dict[int, str]:
        if size is None:
            return {}
        reasons = {i: frame_reason(f.result.landmarks, size, params.frame_tolerance_px) for i, f in fits.items()}
        return {i: r for i, r in reasons.items() if r}

    for p in range(2, params.max_passes + 1):
        off_frame = outside()
        pending = sorted(i for i, f in fits.items() if not f.result.converged or i in off_frame)
        if not pending:
            break
        # nobody can click a finger that is not in the image: only in-frame images are picked
        pickable = [i for i in pending if i not in off_frame and (annotatable is None or annotatable(i))]
        if not pickable:
            break   # the same model would search the same images again
        groups = group_images(forces, pickable, method=params.group_method)
        for g in np.unique(groups):
            members = np.asarray(pickable)[groups == g]
            members = members[~np.isin(members, train)]
            if members.size:
                pick = int(rng.choice(members))
                annotate(pick)
                train.append(pick)
                added[pick] = p - 1
        model = build(train)
        good = {i: f.result for i, f in fits.items() if f.result.converged}
        fits.update(register_sequence(model, images, pending, params, rng, p, starts=good, progress=progress))
    off_frame = outside()
    failed = sorted(i for i, f in fits.items() if not f.result.converged and i not in off_frame)
    if failed:
        raise RegistrationFailed([names[i] for i in failed] if names else failed, params.max_passes, where)
    if params.kernel_rounds:
        last_pass = max(f.registration_pass for f in fits.values())
        frame = model.levels[0].frame      # every round's textures in the same reference frame
        state = _KernelState(fits, train, dict(added), model, off_frame)
        for k in range(1, params.kernel_rounds + 1):
            state = _kernel_round(state, images, forces, frame, build, annotate, params, rng, last_pass + k,
                                  annotatable, progress, size)
            if state.stopped:
                break
        fits, train, added, model, off_frame = state.fits, state.training, state.added, state.model, state.off_frame
    return DatasetRegistration([fits[i] for i in range(n)], train, added, model, dict(sorted(off_frame.items())))


@dataclass
class _KernelState:
    """A registration of the data set during the kernel rounds, with its kernel error."""

    fits: dict[int, ImageFit]
    training: list[int]
    added: dict[int, int]
    model: AAM
    off_frame: dict[int, str]
    kernel_error: float | None = None
    per_image: np.ndarray | None = None
    stopped: bool = False


def kernel_errors(fits: dict[int, ImageFit], images: Sequence[np.ndarray], forces: np.ndarray, frame,
                  channel: str, off_frame: dict[int, str]) -> tuple[float, np.ndarray]:
    """The data set's kernel registration error (eqs 3.8–3.9) and each image's (NaN where
    set aside or without a force neighbour), textures sampled in ``frame`` in ``channel``."""
    from fingernail.aam.texture import to_channels
    from fingernail.registration.error import registration_error

    keep = [i for i in sorted(fits) if i not in off_frame]
    tex = np.stack([frame.sample(to_channels(images[i], channel), fits[i].result.landmarks).T.ravel()
                    for i in keep]).astype(np.float32)
    full = 255.0 if np.asarray(images[keep[0]]).dtype == np.uint8 else 65535.0
    err = registration_error(tex, np.asarray(forces, np.float64)[keep], intensity_max=full)
    per = np.full(len(images), np.nan)
    per[keep] = err.rms
    return err.dataset_rms, per


def _kernel_round(state: _KernelState, images: Sequence[np.ndarray], forces: np.ndarray, frame,
                  build: Callable[[list[int]], AAM], annotate: Callable[[int], None], params: RegistrationParams,
                  rng: np.random.Generator, registration_pass: int, annotatable: Callable[[int], bool] | None,
                  progress: bool, size: tuple[int, int] | None) -> _KernelState:
    """One kernel round (``RegistrationParams.kernel_rounds``): the new state if it lowers the
    data set's kernel error, else ``state`` marked stopped."""
    channel = state.model.channel
    if state.kernel_error is None:
        state.kernel_error, state.per_image = kernel_errors(state.fits, images, forces, frame, channel,
                                                            state.off_frame)
    per = state.per_image
    candidates = [i for i in range(len(images)) if np.isfinite(per[i]) and i not in state.training
                  and i not in state.off_frame and (annotatable is None or annotatable(i))]
    if not candidates:
        return _KernelState(**{**state.__dict__, "stopped": True})
    # the worst image of each force-space group, the groups in order of their worst
    groups = group_images(forces, candidates, method="force")
    worst = []
    for g in np.unique(groups):
        members = np.asarray(candidates)[groups == g]
        worst.append(int(members[np.argmax(per[members])]))
    picks = sorted(worst, key=lambda i: -per[i])[: params.kernel_images]
    for i in picks:
        annotate(i)
    train = state.training + picks
    model = build(train)
    fits = register_sequence(model, images, range(len(images)), params, rng, registration_pass, progress=progress)
    off_frame = {}
    if size is not None:
        off_frame = {i: r for i, f in fits.items()
                     if (r := frame_reason(f.result.landmarks, size, params.frame_tolerance_px))}
    failed = any(not f.result.converged and i not in off_frame for i, f in fits.items())
    error, per_new = kernel_errors(fits, images, forces, frame, channel, off_frame)
    log.info("kernel round (pass %d): %d image(s) added (%s); kernel registration error %.4f -> %.4f%s",
             registration_pass, len(picks), ", ".join(str(i) for i in picks), state.kernel_error, error,
             "" if error < state.kernel_error and not failed else ": not kept, the rounds end")
    if failed or not error < state.kernel_error:
        return _KernelState(**{**state.__dict__, "stopped": True})
    added = {**state.added, **{i: registration_pass - 1 for i in picks}}
    return _KernelState(fits, train, added, model, off_frame, error, per_new)
