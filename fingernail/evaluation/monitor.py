"""A warning when the calibration stops holding: a change monitor on each frame's placement
signature, compared with the same session's earlier frames at the same force (beyond the
dissertation).

Re-placing the finger is the largest source of force error (the sensitivity study), and it
shows in the images without any force sensor: a roll about the finger's axis moves the nail
sideways over the finger's outline (the AAM's shape parameters ``b_s``), a new contact point
moves the blanching pattern (its texture parameters ``b_g``). The force changes the same
parameters too, and how it changes them depends on the placement.

Signature
    ``z`` = the first ``texture_modes`` texture parameters (and ``shape_modes`` shape
    parameters), each over its mode's standard deviation, minus what a quadratic function of
    the predicted force explains (least squares on the calibration images with their
    out-of-sample predictions). By default the first eight texture modes and no shape mode
    (docs/analysis.md).
Statistic
    Each frame is compared with the frames of the same session at least ``window`` frames
    earlier whose *predicted force is close to its own*: ``d_t = z_t − Σ_s K_ts z_s / Σ_s K_ts``,
    ``K`` a Gaussian of σ = ``kernel_width_N`` in predicted force; a frame whose kernel weight
    sums to less than ``min_matches`` (no earlier frame at its force) is skipped. Matching the
    force cancels what the force does to the signature at *this* session's placement — which
    differs from the calibration's quadratic from one grid region to the next, and made a
    steady session's signature swing between trajectories as much as a re-placement steps it
    (the earlier statistic, adjacent windows without matching: docs/analysis.md). A re-placement
    is what matching leaves: after it every frame differs from the earlier frames at its force.
    After each matched frame, ``D = d̄ᵀ V⁻¹ d̄``, ``d̄`` the mean ``d`` of the last ``window``
    matched frames.
Threshold
    Chosen on the calibration alone, by block bootstrap: streams of ``stream_length`` frames
    made of whole calibration trajectories in random order, each minus its own mean, with their
    predicted forces (one placement throughout, each trajectory straying as its frames do).
    ``V`` is the covariance of ``d̄`` over those streams (shrunk toward its diagonal), the
    threshold the ``1 − false_alarm`` quantile of the largest ``D`` a stream reaches. The
    calibration's trajectories are each a placement of their own, so frames matched across
    them differ by more than one placement's frames do: the null is a strict one.
Alarm
    The first frame after the session's first ``warmup`` frames whose ``D`` exceeds the
    threshold; the placement change is placed at the first frame of the window that raised it.
    The alarm stays raised. The warm-up (100 frames, about three trajectories) was chosen on
    played visits: steady sessions of one simulated person raised alarms right after their
    first trajectory (frame 66) that the calibration's bootstrap does not show, and a warm-up of
    100 frames removed them there and on that person's new visits, while two other people's
    visits raised no alarm that early (docs/analysis.md). The threshold is the bootstrap's over
    whole streams, so the warm-up can only lower the false-alarm rate. The monitor is blind until
    the session has come back to forces it has shown before (every trajectory starts from the
    same light touch, so within a few trajectories).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

log = logging.getLogger("fingernail")

TEXTURE_MODES = 8
SHAPE_MODES = 0
WINDOW = 25
KERNEL_WIDTH_N = 0.6
MIN_MATCHES = 3.0
FALSE_ALARM = 0.05
WARMUP = 100
STREAM_LENGTH = 1000
SHRINKAGE = 0.1
BLOCK = 512
"""Frames whose matches are weighed at a time (bounds the ``block × n`` kernel matrix)."""


def force_terms(force: np.ndarray) -> np.ndarray:
    """``(n, 10)`` regressors of the quadratic force model: 1, Fx, Fy, Fz and their products."""
    f = np.atleast_2d(np.asarray(force, np.float64))
    x, y, z = f[:, 0], f[:, 1], f[:, 2]
    return np.column_stack([np.ones(len(f)), x, y, z, x * x, y * y, z * z, x * y, x * z, y * z])


def parameter_rows(b_s: np.ndarray, b_g: np.ndarray, sd_s: np.ndarray, sd_g: np.ndarray, shape_modes: int,
                   texture_modes: int) -> np.ndarray:
    """``(n, ≤ shape_modes + texture_modes)`` the first shape and texture parameters over their modes' SDs."""
    bs, bg = np.atleast_2d(b_s), np.atleast_2d(b_g)
    ks, kg = min(shape_modes, bs.shape[1], sd_s.size), min(texture_modes, bg.shape[1], sd_g.size)
    return np.hstack([bs[:, :ks] / sd_s[:ks], bg[:, :kg] / sd_g[:kg]])


def force_kernel(f_query: np.ndarray, f_ref: np.ndarray, kernel_width_N: float) -> np.ndarray:
    """``(q, r)`` Gaussian weights of σ = ``kernel_width_N`` between query and reference forces
    ``(q, 3)``, ``(r, 3)`` (the force match of the module docstring)."""
    r2 = np.square(f_query[:, None, :] - f_ref[None, :, :]).sum(axis=2)
    return np.exp(r2 * (-0.5 / kernel_width_N ** 2))


def matched_differences(z: np.ndarray, force: np.ndarray, kernel_width_N: float, gap: int,
                        min_matches: float) -> np.ndarray:
    """``d`` ``(n, p)``: each frame's signature minus the kernel-weighted mean of the frames at
    least ``gap`` frames earlier at a close predicted force (module docstring); NaN where the
    weights sum to less than ``min_matches``.

    The force kernel is computed ``BLOCK`` frames at a time (the calibration's bootstrap reads
    its streams' weights from the calibration's own kernel instead,
    :func:`fingernail.evaluation.monitor_kernels.stream_matched_differences`). A frame without a finite signature or force (a model that leaves an image unpredicted) is
    left out, as if it had not been seen: its ``d`` is NaN and it counts toward no gap.
    """
    z = np.asarray(z, np.float64)
    f = np.asarray(force, np.float64)
    finite = np.isfinite(z).all(axis=1) & np.isfinite(f).all(axis=1)
    if not finite.all():
        out = np.full(z.shape, np.nan)
        out[finite] = matched_differences(z[finite], f[finite], kernel_width_N, gap, min_matches)
        return out
    n = len(z)
    d = np.full(z.shape, np.nan)
    for a in range(gap, n, BLOCK):
        b = min(a + BLOCK, n)
        m = b - gap                                              # frames any row of the block may match
        w = force_kernel(f[a:b], f[:m], kernel_width_N)
        w = np.tril(w, k=a - gap)                                # row t keeps the frames s ≤ t − gap
        sw = w.sum(axis=1)
        ok = sw >= min_matches
        if ok.any():
            with np.errstate(invalid="ignore", divide="ignore"):
                mean = (w @ z[:m]) / sw[:, None]
            d[a:b][ok] = z[a:b][ok] - mean[ok]
    return d


def window_means(d: np.ndarray, window: int) -> np.ndarray:
    """``d̄`` ``(n, p)``: at each matched frame (finite ``d``), the mean ``d`` of the last ``window``
    matched frames, itself included; NaN at unmatched frames and until ``window`` have matched."""
    out = np.full(d.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(d).all(axis=1))
    if idx.size < window:
        return out
    c = np.concatenate([np.zeros((1, d.shape[1])), np.cumsum(d[idx], axis=0)])
    out[idx[window - 1:]] = (c[window:] - c[:-window]) / window
    return out


def quadratic_form(dbar: np.ndarray, precision: np.ndarray) -> np.ndarray:
    """``d̄ᵀ V⁻¹ d̄`` per row (NaN rows stay NaN)."""
    return ((dbar @ precision) * dbar).sum(axis=-1)


@dataclass(frozen=True)
class PlacementMonitor:
    """What the monitor needs from the calibration (module docstring).

    Attributes
    ----------
    sd_shape, sd_texture
        The AAM modes' standard deviations (the signature's scale).
    coef
        ``(10, p)`` the quadratic force model of the signature.
    precision
        ``(p, p)`` ``V⁻¹``: the inverse covariance of a window's mean matched difference at one placement.
    threshold
        The statistic's alarm level.
    shape_modes, texture_modes, window, kernel_width_N, min_matches, false_alarm, stream_length
        The settings it was calibrated with.
    warmup
        Frames at the start of a session (counted from 0, every frame) that raise no alarm.
    """

    sd_shape: np.ndarray
    sd_texture: np.ndarray
    coef: np.ndarray
    precision: np.ndarray
    threshold: float
    shape_modes: int = SHAPE_MODES
    texture_modes: int = TEXTURE_MODES
    window: int = WINDOW
    kernel_width_N: float = KERNEL_WIDTH_N
    min_matches: float = MIN_MATCHES
    false_alarm: float = FALSE_ALARM
    stream_length: int = STREAM_LENGTH
    warmup: int = WARMUP

    def signature(self, b_s: np.ndarray, b_g: np.ndarray, force_pred: np.ndarray) -> np.ndarray:
        """``(n, p)`` signatures of frames with AAM parameters ``b_s``, ``b_g`` and predicted forces."""
        rows = parameter_rows(b_s, b_g, self.sd_shape, self.sd_texture, self.shape_modes, self.texture_modes)
        return rows - force_terms(force_pred) @ self.coef

    def differences(self, z: np.ndarray, force_pred: np.ndarray) -> np.ndarray:
        """Each frame's matched difference ``d`` (:func:`matched_differences`; NaN without a match)."""
        return matched_differences(z, force_pred, self.kernel_width_N, self.window, self.min_matches)

    def statistic(self, z: np.ndarray, force_pred: np.ndarray) -> np.ndarray:
        """``D`` after every frame of a stream of signatures and their predicted forces (NaN at
        frames without a match and until ``window`` frames have matched)."""
        return quadratic_form(window_means(self.differences(z, force_pred), self.window), self.precision)

    def alarm(self, z: np.ndarray, force_pred: np.ndarray) -> tuple[int | None, int | None]:
        """The first frame (0-based) after the warm-up whose ``D`` exceeds the threshold and the
        placement change it locates (the first matched frame of its window); ``(None, None)``
        without an alarm."""
        d = self.differences(z, force_pred)
        stat = quadratic_form(window_means(d, self.window), self.precision)
        above = np.flatnonzero(stat > self.threshold)
        above = above[above >= self.warmup]
        if not above.size:
            return None, None
        k = int(above[0])
        matched = np.flatnonzero(np.isfinite(d[: k + 1]).all(axis=1))
        return k, int(matched[-self.window])

    def to_meta(self) -> dict[str, Any]:
        """The monitor as model-file meta entries (``monitor_…``)."""
        return {"monitor_sd_shape": self.sd_shape, "monitor_sd_texture": self.sd_texture,
                "monitor_coef": self.coef, "monitor_precision": self.precision,
                "monitor_threshold": self.threshold, "monitor_shape_modes": self.shape_modes,
                "monitor_texture_modes": self.texture_modes, "monitor_window": self.window,
                "monitor_kernel_width_N": self.kernel_width_N, "monitor_min_matches": self.min_matches,
                "monitor_false_alarm": self.false_alarm, "monitor_stream_length": self.stream_length,
                "monitor_warmup": self.warmup}

    @classmethod
    def from_meta(cls, meta: Mapping[str, Any]) -> "PlacementMonitor | None":
        """The monitor stored in a model file's meta, or None if it has none (or only one of the
        earlier adjacent-window statistic, which this code does not run: a warning says so). A file
        written before the warm-up existed gets today's (:data:`WARMUP`): it needs no calibration."""
        if "monitor_coef" not in meta:
            return None
        if "monitor_kernel_width_N" not in meta:
            log.warning("this model file's re-placement monitor uses the earlier adjacent-window statistic; "
                        "frames go unwatched until the model is fitted again (rerun evaluate_registration)")
            return None
        return cls(sd_shape=np.atleast_1d(np.asarray(meta["monitor_sd_shape"], float)),
                   sd_texture=np.atleast_1d(np.asarray(meta["monitor_sd_texture"], float)),
                   coef=np.atleast_2d(np.asarray(meta["monitor_coef"], float)),
                   precision=np.atleast_2d(np.asarray(meta["monitor_precision"], float)),
                   threshold=float(meta["monitor_threshold"]), shape_modes=int(meta["monitor_shape_modes"]),
                   texture_modes=int(meta["monitor_texture_modes"]), window=int(meta["monitor_window"]),
                   kernel_width_N=float(meta["monitor_kernel_width_N"]),
                   min_matches=float(meta["monitor_min_matches"]),
                   false_alarm=float(meta["monitor_false_alarm"]),
                   stream_length=int(meta["monitor_stream_length"]),
                   warmup=int(meta.get("monitor_warmup", WARMUP)))


def _shrunk(cov: np.ndarray, shrinkage: float) -> np.ndarray:
    """``cov`` moved by ``shrinkage`` toward its diagonal (invertible with few trajectories)."""
    cov = np.atleast_2d(cov)
    return (1 - shrinkage) * cov + shrinkage * np.diag(np.diag(cov))


def _null_streams(n_segments_frames: np.ndarray, length: int, rng: np.random.Generator,
                  n_streams: int) -> list[np.ndarray]:
    """Per null stream, the calibration rows it is made of: whole trajectories (``n_segments_frames``
    their lengths, laid end to end in the calibration's row order) drawn in random order with
    replacement until ``length`` frames, cut there."""
    lens = np.asarray(n_segments_frames)
    first = np.concatenate([[0], np.cumsum(lens)[:-1]])
    streams = []
    for _ in range(n_streams):
        pick = rng.integers(len(lens), size=int(np.ceil(2 * length / lens.mean())) + 4)
        while lens[pick].sum() < length:
            pick = np.concatenate([pick, rng.integers(len(lens), size=len(pick))])
        # the picked trajectories' rows end to end: each frame's row is its trajectory's first
        # row plus its place within it
        n_rows = lens[pick]
        ends = np.cumsum(n_rows)
        rows = np.repeat(first[pick] - (ends - n_rows), n_rows) + np.arange(ends[-1])
        streams.append(rows[:length])
    return streams


def calibrate_monitor(b_s: np.ndarray, b_g: np.ndarray, sd_shape: np.ndarray, sd_texture: np.ndarray,
                      force_pred: np.ndarray, trajectory: np.ndarray, rng: np.random.Generator, *,
                      shape_modes: int = SHAPE_MODES, texture_modes: int = TEXTURE_MODES, window: int = WINDOW,
                      kernel_width_N: float = KERNEL_WIDTH_N, min_matches: float = MIN_MATCHES,
                      false_alarm: float = FALSE_ALARM, stream_length: int = STREAM_LENGTH,
                      n_bootstrap: int = 200, shrinkage: float = SHRINKAGE,
                      warmup: int = WARMUP) -> PlacementMonitor:
    """The monitor of a calibration session (module docstring).

    Parameters
    ----------
    b_s, b_g
        ``(n, ·)`` the calibration images' AAM shape and texture parameters (their registration).
    sd_shape, sd_texture
        The AAM modes' standard deviations.
    force_pred
        ``(n, 3)`` out-of-sample predicted forces of those images (e.g. from folds of whole
        trajectories), so that the signature's force model sees a new frame's force error.
    trajectory
        ``(n,)`` each image's trajectory (one placement each), in capture order within each.
    rng
        For the bootstrap.
    n_bootstrap
        Null streams drawn (each ≈ 1 ms: its frames' weights read from the calibration's
        kernel, :mod:`fingernail.evaluation.monitor_kernels`).
    warmup
        Frames at a session's start that raise no alarm (the threshold does not depend on it).
    """
    rows = parameter_rows(b_s, b_g, np.asarray(sd_shape, float), np.asarray(sd_texture, float), shape_modes,
                          texture_modes)
    force = np.asarray(force_pred, np.float64)
    terms = force_terms(force)
    ok = np.isfinite(rows).all(axis=1) & np.isfinite(terms).all(axis=1)
    if ok.sum() < terms.shape[1] + 2:
        raise ValueError(f"need at least {terms.shape[1] + 2} calibration images with parameters and "
                         f"predictions, got {int(ok.sum())}")
    coef, *_ = np.linalg.lstsq(terms[ok], rows[ok], rcond=None)
    z = rows - terms @ coef
    t = np.asarray(trajectory)
    labels = [lab for lab in np.unique(t[ok]) if (ok & (t == lab)).sum() >= 2]
    if len(labels) < 2:
        raise ValueError("need at least two trajectories of two or more images to calibrate the monitor")
    segments, forces = [], []
    for lab in labels:
        seg = z[ok & (t == lab)]
        # minus its own mean (one placement), rescaled for the degree of freedom the mean takes
        segments.append((seg - seg.mean(axis=0)) * np.sqrt(len(seg) / (len(seg) - 1)))
        forces.append(force[ok & (t == lab)])
    flat_z, flat_f = np.vstack(segments), np.vstack(forces)
    from fingernail.evaluation.monitor_kernels import stream_matched_differences  # numba: only when calibrating

    kernel = force_kernel(flat_f, flat_f, kernel_width_N)          # every pair of calibration frames, once
    flat_z = np.ascontiguousarray(flat_z, np.float64)
    dbars = []
    for rows_k in _null_streams(np.array([len(s) for s in segments]), stream_length, rng, n_bootstrap):
        # matched_differences of the stream, its weights read from the calibration's kernel
        d = stream_matched_differences(kernel, rows_k.astype(np.int64), flat_z, int(window), float(min_matches))
        dbars.append(window_means(d, window))
    pooled = np.vstack([b[np.isfinite(b).all(axis=1)] for b in dbars])
    if len(pooled) < 2 * pooled.shape[1]:
        raise ValueError("too few calibration frames match earlier ones at their force to calibrate the monitor "
                         f"(window means: {len(pooled)})")
    precision = np.linalg.inv(_shrunk(np.cov(pooled, rowvar=False), shrinkage))
    maxima = [np.nanmax(q) if np.isfinite(q := quadratic_form(b, precision)).any() else 0.0 for b in dbars]
    threshold = float(np.quantile(maxima, 1 - false_alarm))
    return PlacementMonitor(np.asarray(sd_shape, float)[:shape_modes], np.asarray(sd_texture, float)[:texture_modes],
                            coef, precision, threshold, shape_modes, texture_modes, window, kernel_width_N,
                            min_matches, false_alarm, stream_length, warmup)


class StreamMonitor:
    """The monitor frame by frame, for live prediction: :meth:`update` with each good frame.

    It keeps every good frame's signature and predicted force (what later frames are matched
    against: ≈ 100 bytes a frame) and the last ``window`` matched differences."""

    def __init__(self, monitor: PlacementMonitor) -> None:
        self.monitor = monitor
        p = monitor.coef.shape[1]
        self._z = np.empty((1024, p))
        self._f = np.empty((1024, 3))
        self._n = 0
        self._recent: deque[tuple[int, np.ndarray]] = deque(maxlen=monitor.window)
        self.alarm_frame: int | None = None
        self.change_frame: int | None = None

    def _append(self, z: np.ndarray, f: np.ndarray) -> None:
        if self._n == len(self._z):                  # grow by doubling: appends stay O(1) on average
            self._z = np.concatenate([self._z, np.empty_like(self._z)])
            self._f = np.concatenate([self._f, np.empty_like(self._f)])
        self._z[self._n], self._f[self._n] = z, f
        self._n += 1

    def update(self, frame: int, b_s: np.ndarray, b_g: np.ndarray, force_pred: np.ndarray) -> float:
        """Add good frame number ``frame`` (the session's frame index from 0, lost frames
        counted: the warm-up is in it); returns its statistic ``D`` (NaN if it matches no
        earlier frame, or while fewer than ``window`` frames have matched)."""
        m = self.monitor
        f = np.asarray(force_pred, np.float64).reshape(3)
        z = m.signature(np.asarray(b_s)[None], np.asarray(b_g)[None], f[None])[0]
        if not (np.isfinite(z).all() and np.isfinite(f).all()):
            return float("nan")                      # unpredicted: not seen (as in the batch statistic)
        self._append(z, f)
        refs = self._n - m.window                    # frames at least `window` earlier
        if refs <= 0:
            return float("nan")
        w = force_kernel(f[None], self._f[:refs], m.kernel_width_N)[0]
        sw = w.sum()
        if sw < m.min_matches:
            return float("nan")
        self._recent.append((frame, z - (w @ self._z[:refs]) / sw))
        if len(self._recent) < m.window:
            return float("nan")
        dbar = np.mean([d for _, d in self._recent], axis=0)
        stat = float(dbar @ m.precision @ dbar)
        if self.alarm_frame is None and stat > m.threshold and frame >= m.warmup:
            self.alarm_frame, self.change_frame = frame, self._recent[0][0]
        return stat

    @property
    def alarmed(self) -> bool:
        return self.alarm_frame is not None
