"""A warning when the calibration stops holding: a change monitor on each frame's placement
signature (beyond the dissertation).

Re-placing the finger is the largest source of force error (the sensitivity study), and it
shows in the images without any force sensor: a roll about the finger's axis moves the nail
sideways over the finger's outline (the AAM's shape parameters ``b_s``), a new contact point
moves the blanching pattern (its texture parameters ``b_g``). The force changes the same
parameters, but in a way the calibration has measured.

Signature
    ``z`` = the first ``texture_modes`` texture parameters (and ``shape_modes`` shape
    parameters), each over its mode's standard deviation, minus what a quadratic function of
    the predicted force explains (least squares on the calibration images with their
    out-of-sample predictions, so that the force error a new frame brings is part of the fit's
    residual). By default the first eight texture modes and no shape mode, chosen on 23 simulated
    visits of S01/index_white re-placed half way and 23 steady (docs/analysis.md): the shape
    modes raised the statistic of steady sessions where the force jumped between trajectories;
    fewer texture modes missed more re-placements.
Statistic
    After each frame, ``D = (m_w − m_0)ᵀ V⁻¹ (m_w − m_0)`` compares the mean signature of the
    last ``window`` (``w``) frames with that of the ``baseline`` (``R``) frames before them: a
    re-placement is a step, the slow drift of a session (perfusion, the restraint's settling)
    is not, and adjacent windows tell them apart. ``V = Σ_w (1/w + 1/R) + 2 Σ_r`` is
    what that difference varies by at one placement: ``Σ_w`` the signature's covariance within
    a trajectory of the calibration (each trajectory is one placement), ``Σ_r`` the covariance of
    the grid regions' mean signatures (the two windows may lie in different regions: what the
    force model leaves of the force's effect), both shrunk toward their diagonals.
Threshold
    Chosen on the calibration alone, by block bootstrap: streams of ``stream_length`` frames
    made of whole calibration trajectories in random order, each minus its own mean (the
    trajectories' own correlation kept) plus a fresh draw of ``N(0, Σ_r)`` (one placement
    throughout, grid regions changing and each trajectory straying as its frames do); the threshold is the ``1 − false_alarm`` quantile of
    the largest ``D`` such a stream reaches.
Alarm
    The first frame whose ``D`` exceeds the threshold; the placement change is placed at the
    first frame of the window that raised it. The alarm stays raised.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

TEXTURE_MODES = 8
SHAPE_MODES = 0
BASELINE = 25
WINDOW = 25
FALSE_ALARM = 0.05
STREAM_LENGTH = 1000
SHRINKAGE = 0.1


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


def window_statistic(z: np.ndarray, baseline: int, window: int, precision: np.ndarray) -> np.ndarray:
    """``D`` after every frame of a stream of signatures ``z`` ``(…, n, p)`` (NaN until both
    windows are full), for one stream or a stack of them; ``precision`` is ``V⁻¹``. Vectorised
    over the frames: cumulative sums give each window's mean."""
    n = z.shape[-2]
    out = np.full(z.shape[:-1], np.nan)
    if n < baseline + window:
        return out
    c = np.cumsum(z, axis=-2)
    c = np.concatenate([np.zeros_like(c[..., :1, :]), c], axis=-2)
    m = n + 1 - baseline - window                            # windows per stream
    ends, starts, first = c[..., baseline + window:, :], c[..., baseline:baseline + m, :], c[..., :m, :]
    d = (ends - starts) / window - (starts - first) / baseline
    out[..., baseline + window - 1:] = ((d @ precision) * d).sum(axis=-1)
    return out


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
        ``(p, p)`` ``V⁻¹``: the inverse covariance of the two windows' mean difference at one placement.
    threshold
        The statistic's alarm level.
    shape_modes, texture_modes, baseline, window, false_alarm, stream_length
        The settings it was calibrated with.
    """

    sd_shape: np.ndarray
    sd_texture: np.ndarray
    coef: np.ndarray
    precision: np.ndarray
    threshold: float
    shape_modes: int = SHAPE_MODES
    texture_modes: int = TEXTURE_MODES
    baseline: int = BASELINE
    window: int = WINDOW
    false_alarm: float = FALSE_ALARM
    stream_length: int = STREAM_LENGTH

    def signature(self, b_s: np.ndarray, b_g: np.ndarray, force_pred: np.ndarray) -> np.ndarray:
        """``(n, p)`` signatures of frames with AAM parameters ``b_s``, ``b_g`` and predicted forces."""
        rows = parameter_rows(b_s, b_g, self.sd_shape, self.sd_texture, self.shape_modes, self.texture_modes)
        return rows - force_terms(force_pred) @ self.coef

    def statistic(self, z: np.ndarray) -> np.ndarray:
        """``D`` after every frame of a stream of signatures (:func:`window_statistic`)."""
        return window_statistic(z, self.baseline, self.window, self.precision)

    def alarm(self, z: np.ndarray) -> tuple[int | None, int | None]:
        """The first frame (0-based) whose ``D`` exceeds the threshold and the placement
        change it locates (the window's first frame); ``(None, None)`` without an alarm."""
        d = self.statistic(z)
        above = np.flatnonzero(d > self.threshold)
        if not above.size:
            return None, None
        k = int(above[0])
        return k, k - self.window + 1

    def to_meta(self) -> dict[str, Any]:
        """The monitor as model-file meta entries (``monitor_…``)."""
        return {"monitor_sd_shape": self.sd_shape, "monitor_sd_texture": self.sd_texture,
                "monitor_coef": self.coef, "monitor_precision": self.precision,
                "monitor_threshold": self.threshold, "monitor_shape_modes": self.shape_modes,
                "monitor_texture_modes": self.texture_modes,
                "monitor_baseline": self.baseline, "monitor_window": self.window,
                "monitor_false_alarm": self.false_alarm, "monitor_stream_length": self.stream_length}

    @classmethod
    def from_meta(cls, meta: Mapping[str, Any]) -> "PlacementMonitor | None":
        """The monitor stored in a model file's meta, or None if it has none."""
        if "monitor_coef" not in meta:
            return None
        return cls(sd_shape=np.atleast_1d(np.asarray(meta["monitor_sd_shape"], float)),
                   sd_texture=np.atleast_1d(np.asarray(meta["monitor_sd_texture"], float)),
                   coef=np.atleast_2d(np.asarray(meta["monitor_coef"], float)),
                   precision=np.atleast_2d(np.asarray(meta["monitor_precision"], float)),
                   threshold=float(meta["monitor_threshold"]), shape_modes=int(meta["monitor_shape_modes"]),
                   texture_modes=int(meta["monitor_texture_modes"]),
                   baseline=int(meta["monitor_baseline"]), window=int(meta["monitor_window"]),
                   false_alarm=float(meta["monitor_false_alarm"]),
                   stream_length=int(meta["monitor_stream_length"]))


def _null_maxima(segments: list[np.ndarray], length: int, rng: np.random.Generator, region_cov: np.ndarray,
                 baseline: int, window: int, precision: np.ndarray, n_streams: int) -> np.ndarray:
    """The largest ``D`` of each of ``n_streams`` null streams: whole demeaned trajectories in
    random order (with replacement) up to ``length`` frames, each moved by a fresh draw of the
    regions' spread ``N(0, Σ_r)`` (a few regions' own means would repeat the same few differences
    in every stream and set too low a threshold).

    Every stream at once: each draws segments until it holds ``length`` frames, frame ``j`` of
    a stream is found in its segments' cumulative lengths by one search over all streams, and
    :func:`window_statistic` runs on the stack of streams (≈ 26 MB for 400 streams of 1000 frames
    of 8 modes). A stream's segments are drawn independently, so drawing more than it needs
    changes nothing of its distribution."""
    lens = np.array([len(s) for s in segments])
    flat = np.vstack(segments)
    first = np.concatenate([[0], np.cumsum(lens)[:-1]])
    chol = np.linalg.cholesky(region_cov + 1e-12 * np.eye(region_cov.shape[0]))
    # segments enough to fill nearly every stream at the mean length, more while one falls short
    n_draw = int(np.ceil(1.2 * length / lens.mean())) + 4
    pick = rng.integers(len(segments), size=(n_streams, n_draw))
    while lens[pick].sum(axis=1).min() < length:
        pick = np.hstack([pick, rng.integers(len(segments), size=(n_streams, n_draw))])
    n_draw = pick.shape[1]
    shift = rng.standard_normal((n_streams, n_draw, flat.shape[1])) @ chol.T
    seg_end = np.cumsum(lens[pick], axis=1)                  # (streams, draws), each row ≥ length
    span = int(seg_end[:, -1].max()) + 1                     # rows laid end to end stay sorted
    offset = np.arange(n_streams)[:, None] * span
    frame = np.arange(length)[None, :]
    k = np.searchsorted((seg_end + offset).ravel(), (frame + offset).ravel(), side="right").reshape(n_streams, length)
    k -= np.arange(n_streams)[:, None] * n_draw
    s = np.arange(n_streams)[:, None]
    seg = pick[s, k]
    rows = first[seg] + frame - (seg_end[s, k] - lens[seg])
    z = flat[rows] + shift[s, k]                              # (streams, length, modes)
    if length < baseline + window:
        return np.full(n_streams, np.nan)
    return np.nanmax(window_statistic(z, baseline, window, precision), axis=1)


def _shrunk(cov: np.ndarray, shrinkage: float) -> np.ndarray:
    """``cov`` moved by ``shrinkage`` toward its diagonal (invertible with few trajectories)."""
    cov = np.atleast_2d(cov)
    return (1 - shrinkage) * cov + shrinkage * np.diag(np.diag(cov))


def _psd(a: np.ndarray) -> np.ndarray:
    """The nearest positive semi-definite matrix (negative eigenvalues set to zero)."""
    a = (a + a.T) / 2
    w, v = np.linalg.eigh(a)
    return (v * np.clip(w, 0, None)) @ v.T


def _region_spread(means: Mapping[Any, np.ndarray], region_of: Mapping[Any, Any], shrinkage: float) -> np.ndarray:
    """``Σ_r``: how the grid regions' mean signatures differ, by the method of moments of a
    one-way random-effects model. A region's mean over its ``k`` visits also carries
    ``1/k`` of the visits' spread (their placements), which a stream at one placement does not
    have: ``Σ_r = cov(region means) − mean(1/k) · (spread of visits within a region)``,
    negative directions set to zero. Regions visited once count toward the first term only."""
    regions = sorted(set(region_of.values()))
    p = next(iter(means.values())).size
    if len(regions) < 2:
        return np.zeros((p, p))
    region_means, visits, spread, dof = [], [], np.zeros((p, p)), 0
    for r in regions:
        m = np.array([means[lab] for lab in means if region_of[lab] == r])
        region_means.append(m.mean(axis=0))
        visits.append(len(m))
        if len(m) > 1:
            spread += np.cov(m, rowvar=False) * (len(m) - 1)
            dof += len(m) - 1
    between = np.cov(np.array(region_means), rowvar=False)
    if dof:
        between = between - np.mean(1.0 / np.array(visits)) * spread / dof
    return _shrunk(_psd(np.atleast_2d(between)), shrinkage)


def _slow_spread(within: list[np.ndarray]) -> np.ndarray:
    """What a trajectory's mean signature strays by at one placement through the frames' own
    slow correlation: a quarter of the covariance of each trajectory's first-half minus
    second-half means (the difference of two half means varies by four times a whole mean's
    deviation when the frames are correlated over a few frames)."""
    halves = [seg[: len(seg) // 2].mean(axis=0) - seg[len(seg) // 2:].mean(axis=0) for seg in within if len(seg) >= 4]
    if len(halves) < 2:
        return np.zeros((within[0].shape[1],) * 2)
    d = np.array(halves)
    return (d.T @ d) / len(d) / 4.0


def calibrate_monitor(b_s: np.ndarray, b_g: np.ndarray, sd_shape: np.ndarray, sd_texture: np.ndarray,
                      force_pred: np.ndarray, trajectory: np.ndarray, rng: np.random.Generator, *,
                      shape_modes: int = SHAPE_MODES, texture_modes: int = TEXTURE_MODES, baseline: int = BASELINE, window: int = WINDOW,
                      false_alarm: float = FALSE_ALARM, stream_length: int = STREAM_LENGTH,
                      n_bootstrap: int = 400, shrinkage: float = SHRINKAGE,
                      region: np.ndarray | None = None) -> PlacementMonitor:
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
    region
        ``(n,)`` the grid region of each image's trajectory (None: every trajectory its own region,
        so that the null keeps the trajectories' own means — a monitor blind to small changes).
    """
    rows = parameter_rows(b_s, b_g, np.asarray(sd_shape, float), np.asarray(sd_texture, float), shape_modes,
                          texture_modes)
    terms = force_terms(force_pred)
    ok = np.isfinite(rows).all(axis=1) & np.isfinite(terms).all(axis=1)
    if ok.sum() < terms.shape[1] + 2:
        raise ValueError(f"need at least {terms.shape[1] + 2} calibration images with parameters and "
                         f"predictions, got {int(ok.sum())}")
    coef, *_ = np.linalg.lstsq(terms[ok], rows[ok], rcond=None)
    z = rows - terms @ coef
    t = np.asarray(trajectory)
    g = np.asarray(region) if region is not None else t
    labels = [lab for lab in np.unique(t[ok]) if (ok & (t == lab)).sum() >= 2]
    if len(labels) < 2:
        raise ValueError("need at least two trajectories of two or more images to calibrate the monitor")
    within = []
    means = {lab: z[ok & (t == lab)].mean(axis=0) for lab in labels}
    region_of = {lab: g[ok & (t == lab)][0] for lab in labels}
    for lab in labels:
        seg = z[ok & (t == lab)]
        # minus its own mean, rescaled for the degree of freedom the mean takes
        within.append((seg - means[lab]) * np.sqrt(len(seg) / (len(seg) - 1)))
    cov_w = _shrunk(np.cov(np.vstack(within), rowvar=False), shrinkage)
    cov_r = _region_spread(means, region_of, shrinkage) + _slow_spread(within)
    precision = np.linalg.inv(cov_w * (1.0 / window + 1.0 / baseline) + 2.0 * cov_r)
    maxima = _null_maxima(within, stream_length, rng, cov_r, baseline, window, precision, n_bootstrap)
    threshold = float(np.quantile(maxima, 1 - false_alarm))
    return PlacementMonitor(np.asarray(sd_shape, float)[:shape_modes], np.asarray(sd_texture, float)[:texture_modes],
                            coef, precision, threshold, shape_modes, texture_modes, baseline, window, false_alarm,
                            stream_length)


class StreamMonitor:
    """The monitor frame by frame, for live prediction: :meth:`update` with each good frame."""

    def __init__(self, monitor: PlacementMonitor) -> None:
        self.monitor = monitor
        self._frames: deque[tuple[int, np.ndarray]] = deque(maxlen=monitor.baseline + monitor.window)
        self.alarm_frame: int | None = None
        self.change_frame: int | None = None

    def update(self, frame: int, b_s: np.ndarray, b_g: np.ndarray, force_pred: np.ndarray) -> float:
        """Add good frame number ``frame``; returns its statistic ``D`` (NaN while the windows fill)."""
        m = self.monitor
        z = m.signature(np.asarray(b_s)[None], np.asarray(b_g)[None], np.asarray(force_pred)[None])[0]
        self._frames.append((frame, z))
        if len(self._frames) < self._frames.maxlen:
            return float("nan")
        zs = np.stack([v for _, v in self._frames])
        d = zs[m.baseline:].mean(axis=0) - zs[:m.baseline].mean(axis=0)
        stat = float(d @ m.precision @ d)
        if self.alarm_frame is None and stat > m.threshold:
            self.alarm_frame, self.change_frame = frame, self._frames[m.baseline][0]
        return stat

    @property
    def alarmed(self) -> bool:
        return self.alarm_frame is not None
