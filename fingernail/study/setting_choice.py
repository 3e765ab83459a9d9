"""Choosing registration settings by measures a lab has, and checking the choice against truth.

A lab without ground truth can still compare settings of its registration on its own data
sets: by the kernel registration error (eqs 3.8–3.9: how far each registered image is from
its force neighbours) and by the cross-validated force error of EigenNail (§4.5.1.2). For
each setting, :func:`evaluate_setting` registers a data set once per value, everything else
at the base configuration, and scores each value by both; where the session is simulated it
also scores the landmark error against the true contours. :func:`choice_table` then gives,
per setting, the value each criterion chooses and how well the lab's criteria rank the values
as truth does (Kendall's τ per data set), so that a setting is kept only where a measure the
lab has supports it.

All registrations of a data set are scored in one reference frame (the base configuration's
AAM), so the kernel errors and the force errors of different values compare pixel for pixel.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from fingernail.aam import AAM
from fingernail.aam import build_aam as build_appearance_model
from fingernail.aam.texture import to_channels
from fingernail.landmarks.table import finger_segments, landmark_points, smooth_landmarks_table
from fingernail.registration.error import landmark_error_vs_truth_dir, registration_error
from fingernail.registration.sequential import RegistrationParams, register_dataset

CRITERIA = ("kernel_error", "eigennail_rms_N")
"""What a lab has: the data set's kernel registration error and EigenNail's validation RMS."""
TRUTH_CRITERION = "landmark_median_px"
"""What only a simulation has: the median over images of the landmarks' RMS distance from the
true contours."""


@dataclass(frozen=True)
class RegistrationSettings:
    """The settings of one registration: how the clicks become landmarks, and the search.

    Attributes
    ----------
    interpolation, snap_radius_px
        ``analysis.smoothing`` (:func:`fingernail.landmarks.table.smooth_landmarks_table`).
    registration
        ``analysis.registration`` (:class:`~fingernail.registration.sequential.RegistrationParams`).
    """

    interpolation: str = "linear"
    snap_radius_px: float = 0.0
    registration: RegistrationParams = field(default_factory=RegistrationParams)

    def with_value(self, setting: str, value: Any) -> "RegistrationSettings":
        """These settings with one changed: ``interpolation``, ``snap_radius_px`` or a key of
        ``analysis.registration`` (:attr:`RegistrationParams.CONFIG_KEYS`)."""
        if setting in ("interpolation", "snap_radius_px"):
            return replace(self, **{setting: value})
        if setting == "max_search_pixels":
            return replace(self, registration=replace(self.registration, fit=replace(self.registration.fit,
                                                                                   max_pixels=value)))
        if setting in RegistrationParams.CONFIG_KEYS:
            return replace(self, registration=replace(self.registration, **{setting: value}))
        raise ValueError(f"unknown setting {setting!r}")


@dataclass
class DataSet:
    """What registering one data set needs, loaded once for every value tried.

    Attributes
    ----------
    name
        ``S01/index_white``.
    images, numbers, forces
        Every image (capture order), its number and its measured force ``(n, 3)``.
    annotations
        The training images' annotations by number (the data set's annotations artefact).
    annotate
        ``annotate(number) -> Annotation`` for images added during registration (the
        session's own clicks or its simulated annotator), or None (then no image is added).
    annotatable
        ``annotatable(number)``: whether that image can be annotated (its finger in view).
    splits
        The data set's validation splits over ``numbers`` (boolean ``(n_splits, n)``).
    rng
        ``rng()`` -> a new generator of the registration's choices (the workflow's stream).
    truth_dir
        The session's truth (simulated sessions: the landmark error against it), else None.
    oracle
        The oracle's landmarks per image ``(n, 75, 2)`` (simulated sessions), else None.
    """

    name: str
    images: Sequence[np.ndarray]
    numbers: np.ndarray
    forces: np.ndarray
    annotations: Mapping[int, Any]
    annotate: Callable[[int], Any] | None
    annotatable: Callable[[int], bool]
    splits: np.ndarray
    rng: Callable[[], np.random.Generator] = lambda: np.random.default_rng(0)
    truth_dir: str | None = None
    oracle: np.ndarray | None = None


@dataclass(frozen=True)
class Registered:
    """One registration of a data set, scored."""

    landmarks: np.ndarray
    n_training: int
    kernel_error: float
    eigennail_rms_N: float
    landmark_median_px: float = float("nan")
    landmark_p90_px: float = float("nan")
    seconds: float = 0.0


def register_with(data: DataSet, settings: RegistrationSettings, points: str = "75",
                  channel: str = "rgb") -> tuple[np.ndarray, int, AAM]:
    """Register every image of ``data`` with ``settings``, as the workflow does: landmarks from
    the training clicks, the AAM, the sequential search with its refinement (§3.4.6 and, when
    configured, the kernel rounds). Returns the landmarks ``(n, p, 2)``, the training count
    and the data set's model."""
    index_of = {int(k): i for i, k in enumerate(data.numbers)}
    by_number = {int(k): data.images[index_of[int(k)]] for k in data.annotations}

    def table_of(annotations: Mapping[int, Any], images: Mapping[int, np.ndarray]) -> pd.DataFrame:
        return smooth_landmarks_table(annotations, points, settings.interpolation, images, settings.snap_radius_px)

    tables = [table_of(data.annotations, by_number)]

    def build(train: list[int]) -> AAM:
        t = pd.concat(tables, ignore_index=True)
        t = t.set_index("image").loc[[int(data.numbers[i]) for i in train]].reset_index()
        return build_appearance_model([data.images[i] for i in train], landmark_points(t), channel=channel,
                                      params=settings.registration.aam,
                                      n_finger=int(t["n_finger"].iloc[0]), finger_segments=finger_segments(t))

    def annotate(i: int) -> None:
        if data.annotate is None:
            raise ValueError(f"{data.name}: image {int(data.numbers[i])} would join the training set, but no "
                             "annotator is given")
        k = int(data.numbers[i])
        tables.append(table_of({k: data.annotate(k)}, {k: data.images[i]}))

    training = [index_of[int(k)] for k in tables[0]["image"]]
    result = register_dataset(data.images, data.forces, training, build, annotate, settings.registration,
                              data.rng(), progress=False, where=data.name,
                              annotatable=lambda i: data.annotatable(int(data.numbers[i])))
    lm = np.stack([np.asarray(f.result.landmarks, np.float64) for f in result.fits])
    return lm, len(result.training), result.model


def green_textures(images: Sequence[np.ndarray], landmarks: np.ndarray, frame) -> np.ndarray:
    """Green textures ``(n, pixels)`` of ``images`` sampled at ``landmarks`` in ``frame``, rounded
    to float16 as the workflow stores textures (what EigenNail is validated on)."""
    green = np.stack([frame.sample(to_channels(img, "green"), lm).ravel() for img, lm in zip(images, landmarks)])
    return green.astype(np.float16).astype(np.float32)


def workflow_registration(run_dir: str, data: DataSet, variant: str = "75_rgb") -> tuple[np.ndarray, AAM]:
    """A run's registration of ``data`` by ``variant`` (landmarks ``(n, p, 2)`` in ``data.numbers``'
    order) and that variant's model, whose full-resolution frame scores every registration."""
    from pathlib import Path

    res = Path(run_dir) / "results" / data.name
    table = pd.read_parquet(res / "registration" / f"{variant}.parquet").set_index("image").loc[data.numbers]
    return np.stack(landmark_points(table.reset_index(), "landmarks")), AAM.load(res / "aam" / f"{variant}.npz")


def score(data: DataSet, landmarks: np.ndarray, frame, n_finger: int, variance_kept: float = 0.99,
          n_training: int = 0, seconds: float = 0.0) -> Registered:
    """Kernel registration error (RGB) and EigenNail's validation RMS (green) of registered
    ``landmarks``, both sampled in ``frame`` (the common reference frame); with truth, the
    landmark error against the true contours."""
    from fingernail.models import get_model
    from fingernail.evaluation.validation import validate

    rgb = np.stack([frame.sample(img, lm).T.ravel() for img, lm in zip(data.images, landmarks)]).astype(np.float32)
    full = 65535.0 if np.asarray(data.images[0]).dtype == np.uint16 else 255.0
    kernel = registration_error(rgb, data.forces, intensity_max=full).dataset_rms
    green = green_textures(data.images, landmarks, frame)
    model = get_model("eigennail").make(variance_kept=variance_kept)
    rms = validate(model, green, data.forces, data.splits, progress=False,
                   state=model.prepare(green, data.forces)).overall
    med = p90 = float("nan")
    if data.truth_dir is not None:
        e = landmark_error_vs_truth_dir(data.numbers, landmarks, n_finger, data.truth_dir)
        med, p90 = float(np.median(e)), float(np.percentile(e, 90))
    return Registered(landmarks, n_training, float(kernel), float(rms), med, p90, seconds)


def evaluate_setting(data: DataSet, base: RegistrationSettings, setting: str, values: Sequence[Any],
                     cache: dict | None = None) -> pd.DataFrame:
    """Register ``data`` once per value of ``setting`` (the rest at ``base``) and score each.

    ``cache`` (a dict kept across calls) holds the base registration and its frame, so that
    the base is registered once for all settings. One row per value: ``dataset, setting, value,
    is_base, n_training, kernel_error, eigennail_rms_N, landmark_median_px, landmark_p90_px,
    seconds``; with an oracle also ``oracle_eigennail_rms_N`` (the same frame).
    """
    cache = {} if cache is None else cache
    if "base" not in cache:
        t = time.perf_counter()
        lm, n_train, model = register_with(data, base)
        cache["frame"], cache["n_finger"] = model.levels[0].frame, model.n_finger
        cache["base"] = score(data, lm, cache["frame"], model.n_finger, n_training=n_train,
                              seconds=time.perf_counter() - t)
        if data.oracle is not None:
            cache["oracle"] = score(data, data.oracle, cache["frame"], model.n_finger)
    rows = []
    for value in values:
        settings = base.with_value(setting, value)
        if settings == base:
            r = cache["base"]
        else:
            t = time.perf_counter()
            lm, n_train, _ = register_with(data, settings)
            r = score(data, lm, cache["frame"], cache["n_finger"], n_training=n_train, seconds=time.perf_counter() - t)
        row = {"dataset": data.name, "setting": setting, "value": _label(value), "is_base": settings == base,
               "n_training": r.n_training, "kernel_error": r.kernel_error, "eigennail_rms_N": r.eigennail_rms_N,
               "landmark_median_px": r.landmark_median_px, "landmark_p90_px": r.landmark_p90_px,
               "seconds": r.seconds}
        if "oracle" in cache:
            row["oracle_eigennail_rms_N"] = cache["oracle"].eigennail_rms_N
        rows.append(row)
    return pd.DataFrame(rows)


def _label(value: Any) -> str:
    return "null" if value is None else f"{value:g}" if isinstance(value, float) else str(value)


def read_results(path: str | os.PathLike[str]) -> pd.DataFrame:
    """:func:`evaluate_setting` rows written as CSV, each value as its label (pandas reads the
    label ``"null"`` as NaN; it is the only label that can be)."""
    table = pd.read_csv(path, dtype={"value": str})
    return table.assign(value=table["value"].fillna("null"))


def kendall_tau(a: Sequence[float], b: Sequence[float]) -> float:
    """Kendall's τ-b of two scorings of the same items (NaN with fewer than two items or no
    comparable pair)."""
    from scipy.stats import kendalltau

    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 2:
        return float("nan")
    tau = kendalltau(a[ok], b[ok]).statistic
    return float(tau) if np.isfinite(tau) else float("nan")


COMBINED = "kernel_error+eigennail_rms_N"
"""The lab's combined criterion: per data set the mean of the value's ranks by the kernel error
and by EigenNail's validation RMS (a value must do well by both)."""

FAITHFUL = {"interpolation": "linear", "snap_radius_px": "0", "max_search_pixels": "null", "kernel_rounds": "0"}
"""The dissertation's value of each setting (§3.4.2, §3.4.6): where the lab's measures tie, the
choice falls back to it."""


def choice_table(results: pd.DataFrame, criteria: Sequence[str] = CRITERIA,
                 truth: str = TRUTH_CRITERION, faithful: Mapping[str, str] = FAITHFUL) -> pd.DataFrame:
    """Per setting and lab criterion: the value it chooses (lowest mean rank over the data
    sets; a tie goes to the dissertation's value, ``faithful``), the value truth chooses, the
    share of data sets where the two choose alike, and the mean Kendall τ between the
    criterion's ranking of the values and truth's (1 = the same order, 0 = unrelated); plus
    each value's mean of every criterion. With both lab criteria present, a row
    :data:`COMBINED` ranks each value by the mean of its two ranks."""
    rows = []
    for setting, sel in results.groupby("setting", sort=False):
        values = list(dict.fromkeys(sel["value"]))
        if len(values) < 2:
            continue
        by = {c: sel.pivot_table(index="dataset", columns="value", values=c, dropna=False).reindex(columns=values)
              for c in (*criteria, truth)
              if c in sel}
        has_truth = truth in by and by[truth].notna().any().any()
        ranks = {c: by[c].rank(axis=1) for c in criteria}
        if set(criteria) == set(CRITERIA):
            ranks[COMBINED] = sum(ranks[c] for c in CRITERIA) / len(CRITERIA)
        truth_ranks = by[truth].rank(axis=1) if has_truth else None
        for c, r in ranks.items():
            chosen = _lowest(r.mean(), faithful.get(str(setting)))
            row = {"setting": setting, "criterion": c, "values": " | ".join(values), "chosen": chosen,
                   "n_datasets": len(r),
                   **({f"mean[{v}]": float(by[c][v].mean()) for v in values} if c in by else {})}
            if truth_ranks is not None:
                row["chosen_by_truth"] = _lowest(truth_ranks.mean(), faithful.get(str(setting)))
                row["same_choice_share"] = float(np.mean(r.idxmin(axis=1) == by[truth].idxmin(axis=1)))
                taus = np.array([kendall_tau(r.loc[d], by[truth].loc[d]) for d in r.index])
                # NaN where every data set's order is a tie (a criterion that cannot tell the values apart)
                row["kendall_tau"] = float(np.nanmean(taus)) if np.isfinite(taus).any() else float("nan")
                row.update({f"truth[{v}]": float(by[truth][v].mean()) for v in values})
            rows.append(row)
    return pd.DataFrame(rows)


def _lowest(mean_ranks: pd.Series, faithful: str | None) -> str:
    """The value of lowest mean rank; among tied values the dissertation's, if it is one."""
    best = mean_ranks[np.isclose(mean_ranks, mean_ranks.min())]
    return faithful if faithful in best.index else str(best.index[0])


def held_out_agreement(choice_results: pd.DataFrame, check_results: Mapping[str, pd.DataFrame],
                       criteria: Sequence[str] = CRITERIA, truth: str = TRUTH_CRITERION) -> pd.DataFrame:
    """Per setting and lab criterion: the value the criterion chooses on the run the choice is
    made on, and on each check run (other seeds, not used to choose) the value truth chooses
    there, whether it is the chosen one, and the criterion's rank agreement with truth (mean
    Kendall τ over the check run's data sets).

    Parameters
    ----------
    choice_results
        :func:`evaluate_setting` rows of the run the choice is made on.
    check_results
        Check run name (e.g. ``"seed 1"``) -> its rows.

    Returns
    -------
    pandas.DataFrame
        ``setting, criterion, chosen, chosen_by_truth`` (on the choice run), then per check run
        ``lab[NAME]`` (the criterion's own choice there), ``truth[NAME]``, ``tau[NAME]``; then
        ``truth_agrees`` (check runs where truth chooses the criterion's value) and ``mean_tau``.
    """
    chosen = choice_table(choice_results, criteria, truth)
    checks = {name: choice_table(r, criteria, truth).set_index(["setting", "criterion"])
              for name, r in check_results.items()}
    rows = []
    for row in chosen.itertuples(index=False):
        out = {"setting": row.setting, "criterion": row.criterion, "values": row.values, "chosen": row.chosen,
               "chosen_by_truth": getattr(row, "chosen_by_truth", float("nan"))}
        agree, taus = 0, []
        for name, table in checks.items():
            key = (row.setting, row.criterion)
            if key not in table.index or "chosen_by_truth" not in table:
                out[f"lab[{name}]"], out[f"truth[{name}]"], out[f"tau[{name}]"] = "", "", float("nan")
                continue
            check = table.loc[key]
            out[f"lab[{name}]"], out[f"truth[{name}]"] = check["chosen"], check["chosen_by_truth"]
            out[f"tau[{name}]"] = float(check["kendall_tau"])
            agree += int(check["chosen_by_truth"] == row.chosen)
            taus.append(float(check["kendall_tau"]))
        out["truth_agrees"] = f"{agree}/{len(checks)}"
        out["mean_tau"] = float(np.nanmean(taus)) if np.isfinite(taus).any() else float("nan")
        rows.append(out)
    return pd.DataFrame(rows)


def load_dataset(run_dir: str, session_id: str, study_seed: int, variant: str = "75_rgb",
                 allow_simulated: bool = True, n_splits: int = 100, validation_fraction: float = 0.25) -> DataSet:
    """A data set of a workflow run (``data/raw`` and ``results/`` up to its training
    annotations; with the oracle's registration and truth where simulated), as
    :func:`evaluate_setting` needs it."""
    from pathlib import Path

    from fingernail.evaluation.validation import dataset_splits
    from fingernail.io import read_images, read_session
    from fingernail.io.forces import read_forces
    from fingernail.landmarks.sources import AnnotationSource, read_used_annotations
    from fingernail.seeds import derive_rng
    from fingernail.vocab import FORCE_COLUMNS

    run = Path(run_dir)
    raw, res, truth = run / "data" / "raw" / session_id, run / "results" / session_id, run / "data" / "truth" / session_id
    session = read_session(raw)
    forces = read_forces(res / "forces.parquet")
    numbers = forces["image"].astype(np.int64).to_numpy()
    source = AnnotationSource.for_session(raw, truth if truth.is_dir() else None, allow_simulated, study_seed)
    oracle_path = res / "registration" / "oracle.parquet"
    oracle = None
    if oracle_path.is_file():
        o = pd.read_parquet(oracle_path).set_index("image").loc[numbers].reset_index()
        oracle = np.stack(landmark_points(o, "landmarks"))
    return DataSet(
        name=session_id, images=read_images(session, numbers.tolist()), numbers=numbers,
        forces=forces[list(FORCE_COLUMNS)].to_numpy(np.float64),
        annotations=read_used_annotations(res / "annotations"),
        annotate=(lambda k: source.get(k)[0]) if source.can_simulate else None,
        annotatable=source.in_view,
        splits=dataset_splits(study_seed, session_id, len(numbers), n_splits, validation_fraction),
        rng=lambda: derive_rng(study_seed, session_id, "register", variant),
        truth_dir=str(truth) if truth.is_dir() else None, oracle=oracle)


def markdown_table(table: pd.DataFrame, digits: int = 4) -> str:
    """``table`` as a GitHub-flavoured Markdown table, numbers to ``digits`` significant digits."""
    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return "" if not np.isfinite(v) else f"{v:.{digits}g}"
        return str(v).replace("|", "/")
    head = "| " + " | ".join(map(str, table.columns)) + " |"
    rule = "|" + "|".join("---" for _ in table.columns) + "|"
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join([head, rule, *body]) + "\n"
