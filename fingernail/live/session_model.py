"""The model an adaptive calibration session refits between blocks: its own uncertainty in force.

The ``committee`` design of :mod:`fingernail.acquisition.adaptive` chooses targets where the
current model is least sure. What the model is, block by block:

1. After the first block, its training images — one per force-space group of the forces it
   measured (§3.4.1) — are clicked during the rest (in a lab on the annotation page, in a
   simulated session by its simulated annotator), and the standard AAM (``75_rgb``) is built
   on them (§3.4.3–3.4.6). It stays the session's AAM. (If fewer than three can be clicked,
   the next block's images are added and the build is tried again.)
2. After every block, the block's images are registered, each searched from the previous
   one (:func:`~fingernail.registration.sequential.fit_from_previous`, as the workflow and
   live prediction register), and their green textures kept (the images are not).
3. A committee of ``committee_size`` EigenNails (eq. 4.3–4.4) is fitted on bootstrap
   resamples of every registered image; an image's *disagreement* is the RMS distance of
   the predictions of the members that left it out from their mean [N] (out of bag).
4. Targets have no image yet, so the disagreement is carried to a candidate force ``c`` by a
   Gaussian kernel in force (Nadaraya–Watson, bandwidth ``bandwidth_N``): the disagreement of
   the recorded images near ``c``. A candidate far from every recorded force (kernel weight
   below ``1e-3`` of one image's) counts as uncertain as the most uncertain image.

Images that did not register (not converged, or the fit leaves the frame) train nothing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from fingernail.io.annotations import Annotation
from fingernail.io.errors import DataError
from fingernail.vocab import STANDARD_VARIANT

log = logging.getLogger("fingernail")


@dataclass(frozen=True)
class CommitteeParams:
    """Settings of :class:`SessionModel` (see the module docstring)."""

    committee_size: int = 8
    bandwidth_N: float = 0.5
    channel: str = "green"

    def __post_init__(self) -> None:
        if self.committee_size < 2 or self.bandwidth_N <= 0:
            raise ValueError("committee_size must be ≥ 2 and bandwidth_N > 0")


def kernel_uncertainty(candidates: np.ndarray, forces: np.ndarray, disagreement: np.ndarray,
                       bandwidth_N: float) -> np.ndarray:
    """Disagreement at ``candidates`` ``(m, 3)``: the Gaussian-kernel mean of the recorded
    images' ``disagreement`` ``(n,)`` at ``forces`` ``(n, 3)``; where no recorded force is near
    (total weight < 1e-3), the largest disagreement."""
    c = np.asarray(candidates, np.float64)
    f = np.asarray(forces, np.float64)
    d = np.asarray(disagreement, np.float64)
    if not len(f):
        return np.ones(len(c))
    w = np.exp(-np.sum((c[:, None, :] - f[None, :, :]) ** 2, axis=2) / (2 * bandwidth_N ** 2))
    total = w.sum(axis=1)
    u = (w @ d) / np.maximum(total, 1e-300)
    return np.where(total < 1e-3, d.max(), u)


def committee_disagreement(x: np.ndarray, f: np.ndarray, size: int, rng: np.random.Generator) -> np.ndarray:
    """RMS distance [N] of ``size`` bootstrap EigenNails' predictions from their mean, per row of ``x``.

    Out of bag: an image is judged by the members whose resample left it out (a member that
    was fitted on an image agrees with the others there too easily); an image fewer than two
    members left out is judged by every member."""
    from fingernail.models.eigennail import EigenNail

    n = len(x)
    samples = [rng.integers(0, n, n) for _ in range(size)]
    preds = np.stack([EigenNail().fit(x[idx], f[idx]).predict(x) for idx in samples])    # (size, n, 3)
    out_of_bag = np.ones((size, n), bool)
    for b, idx in enumerate(samples):
        out_of_bag[b, idx] = False
    use = np.where(out_of_bag.sum(axis=0) >= 2, out_of_bag, True)[:, :, None]
    mean = np.sum(preds * use, axis=0) / use.sum(axis=0)
    return np.sqrt(np.sum(np.sum((preds - mean) ** 2, axis=2) * use[:, :, 0], axis=0) / use[:, :, 0].sum(axis=0))


class SessionModel:
    """The session's AAM, its registered textures and the committee's disagreement.

    Parameters
    ----------
    annotate
        ``annotate(number)``: the clicks of image ``number`` (1-based, capture order), or
        :meth:`Annotation.not_in_view <fingernail.io.annotations.Annotation.not_in_view>`.
    params
        :class:`CommitteeParams`.
    rng
        Draws the training images among their groups, the bootstrap resamples and the
        automatic initialisation's interface.
    """

    def __init__(self, annotate: Callable[[int], Annotation], params: CommitteeParams,
                 rng: np.random.Generator) -> None:
        from fingernail.registration.sequential import RegistrationParams

        self.annotate, self.params, self.rng = annotate, params, rng
        self.registration = RegistrationParams()
        self.aam = None
        self.textures: list[np.ndarray | None] = []       # per recorded image, None if it did not register
        self.forces = np.zeros((0, 3))
        self.training: list[int] = []                     # image numbers the AAM was built on
        self._previous = None
        self._previous_view = None
        self._residuals: list[float] = []
        self._disagreement: np.ndarray | None = None       # the committee's, until the next update
        self._pending: list[np.ndarray] = []              # images recorded before the AAM exists
        self._pending_forces = np.zeros((0, 3))

    @property
    def n_recorded(self) -> int:
        """Images taken so far (registered or not, or waiting for the AAM)."""
        return len(self.textures) + len(self._pending)

    @property
    def n_registered(self) -> int:
        return sum(t is not None for t in self.textures)

    def update(self, images: Sequence[np.ndarray], forces: np.ndarray) -> None:
        """Take the next recorded images (capture order, after those already taken) and their
        measured forces ``(n, 3)``: build the AAM on the first call, register the images."""
        forces = np.asarray(forces, np.float64).reshape(-1, 3)
        if len(images) != len(forces):
            raise ValueError(f"{len(images)} images for {len(forces)} forces")
        self._disagreement = None
        if self.aam is None:
            # until an AAM is built, every image recorded waits for it (a failed build is tried
            # again with the next block's images added)
            self._pending += list(images)
            self._pending_forces = np.vstack([self._pending_forces, forces])
            if not self._pending:
                raise RuntimeError("no image recorded yet to build the session's AAM on")
            self.aam = self._build(self._pending, self._pending_forces)
            images, forces = self._pending, self._pending_forces
            self._pending, self._pending_forces = [], np.zeros((0, 3))
        self.textures += [self._register(image) for image in images]
        self.forces = np.vstack([self.forces, forces])

    def _build(self, images: Sequence[np.ndarray], forces: np.ndarray):
        """The session's AAM from the training images among every image recorded so far
        (numbered from 1, as the session writes them)."""
        from fingernail.aam import build_aam
        from fingernail.landmarks.table import finger_segments, landmark_points, smooth_landmarks_table
        from fingernail.registration.training import in_view_member, select_training

        table = select_training(forces, self.rng)
        training = pd.DataFrame({"image": 1 + table["image_index"].to_numpy(np.int64),
                                 "group": table["group"].to_numpy(), "chosen": table["chosen"].to_numpy(bool)})
        tried: dict[int, Annotation | None] = {}

        def clickable(number: int) -> bool:
            """Whether the image can be clicked with its finger wholly in view (clicked once)."""
            if number not in tried:
                try:
                    tried[number] = self.annotate(number)
                except (ValueError, DataError) as exc:
                    log.warning("training image %06d.png could not be clicked (%s)", number, exc)
                    tried[number] = None
            return tried[number] is not None and tried[number].in_view

        clicks: dict[int, Annotation] = {}
        for chosen in training[training["chosen"]].sort_values("group", kind="stable")["image"]:
            try:
                number = in_view_member(training, int(chosen), clickable, lambda k: Path(f"{k:06d}.png"),
                                        why="the image could not be clicked with its finger in view",
                                        remedy="the group is left out of the session's AAM")
            except DataError as exc:          # no image of the group can be clicked: the others go on
                log.warning("%s", exc)
                continue
            clicks[number] = tried[number]
        if len(clicks) < 3:
            raise RuntimeError(f"only {len(clicks)} of the {len(images)} recorded images' training images could "
                               "be clicked: an AAM needs at least 3")
        landmarks = smooth_landmarks_table(clicks, STANDARD_VARIANT.points)
        self.training = sorted(clicks)
        imgs = [images[k - 1] for k in landmarks["image"].astype(int)]
        return build_aam(imgs, landmark_points(landmarks), channel=STANDARD_VARIANT.channel,
                         params=self.registration.aam, n_finger=int(landmarks["n_finger"].iloc[0]),
                         finger_segments=finger_segments(landmarks))

    def _register(self, image: np.ndarray) -> np.ndarray | None:
        from fingernail.aam.texture import to_channels
        from fingernail.registration.sequential import fit_from_previous, frame_reason, motion_since

        p = self.registration
        typical = float(np.median(self._residuals)) if self._residuals else float("nan")
        view, motion = motion_since(self._previous_view, image, p)
        result, _ = fit_from_previous(self.aam, image, self._previous, typical, p, self.rng, motion)
        h, w = image.shape[:2]
        if not result.converged or frame_reason(result.landmarks, (w, h), p.frame_tolerance_px):
            return None
        self._previous, self._previous_view = result, view
        self._residuals.append(float(result.residual))
        frame = self.aam.levels[0].frame
        return frame.sample(to_channels(image, self.params.channel), result.landmarks).ravel().astype(np.float32)

    def disagreement(self) -> np.ndarray:
        """The committee's disagreement [N] on every registered image (fitted once per update)."""
        if self._disagreement is None:
            if self.n_registered < 4:
                raise RuntimeError(f"the session model has {self.n_registered} registered images: too few "
                                   "for a committee")
            x = np.stack([t for t in self.textures if t is not None])
            self._disagreement = committee_disagreement(x, self.registered_forces(), self.params.committee_size,
                                                        self.rng)
        return self._disagreement

    def registered_forces(self) -> np.ndarray:
        """Measured forces ``(n, 3)`` of the registered images."""
        return self.forces[np.array([t is not None for t in self.textures], bool)]

    def uncertainty(self, candidates: np.ndarray) -> np.ndarray:
        """The committee's disagreement carried to candidate forces ``(m, 3)`` [N] (module docstring, 3–4)."""
        return kernel_uncertainty(candidates, self.registered_forces(), self.disagreement(), self.params.bandwidth_N)
