"""Rule functions of ``rules/calibration.smk``: which images to calibrate on
(:mod:`fingernail.evaluation.calibration_design`), per data set and across the study."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from fingernail.evaluation.calibration_design import (DesignSettings, compare_strategies, dataset_summary,
                                                      efficiency_table, smallest_reaching_budget)
from fingernail.io import DataError
from fingernail.io.atomic import read_parquet_summary, write_csv, write_parquet
from fingernail.models import get_model
from fingernail.models.features import load_features
from fingernail.progress import progress as progress_bar

log = logging.getLogger("fingernail")


def calibration_settings(analysis: Mapping[str, Any]) -> dict[str, Any]:
    """The strategies' settings from the configuration's ``analysis`` block (``calibration``),
    checked, as plain values for Snakemake's parameters (:func:`_checked_settings`)."""
    return _checked_settings(analysis, "calibration", DesignSettings)


def _checked_settings(analysis: Mapping[str, Any], key: str, cls: type) -> dict[str, Any]:
    """``analysis[key]`` with ``variance_kept`` from ``analysis.validation`` (EigenNail as the
    study validates it), checked by ``cls`` and given back as plain values."""
    cfg = dict(analysis.get(key, {}))
    if "variance_kept" in analysis.get("validation", {}):
        cfg["variance_kept"] = analysis["validation"]["variance_kept"]
    return cls.from_config(cfg).as_params()


def recording_minutes_per_image(log_path: str, n_images: int) -> float:
    """Minutes the rig records per image: the trajectories' durations in the session's log
    (``log.parquet``: each trajectory's last ``t_s``) over the images. The rests between
    placements are not counted."""
    t = pd.read_parquet(log_path, columns=["t_s", "trajectory"])
    if t.empty or n_images <= 0:
        raise DataError(log_path, "has no trajectories to time the session by")
    return float(t.groupby("trajectory")["t_s"].max().sum()) / 60.0 / n_images


def compare_calibration_strategies(session_dir: str, registration_path: str, frame_aam_path: str, forces_path: str,
                                   log_path: str, out_path: str, study_seed: int, session_id: str,
                                   settings: Mapping[str, Any] | None = None, decoded_dir: str | None = None,
                                   progress: bool = True) -> pd.DataFrame:
    """Rule compare_calibration_strategies: every strategy at every budget on one data set.

    EigenNail on the standard registration's green pixels (only they are sampled, and kept in
    memory: :func:`fingernail.workflow.register.extract_textures`), each image's placement its
    trajectory (``forces_path``). The table (:func:`compare_strategies`, plus each row's
    ``session_min``: its images' recording time, :func:`recording_minutes_per_image`) goes to
    ``out_path``; its metadata holds the settings and the data set's summary per strategy and budget.
    """
    from fingernail.workflow.register import extract_textures

    cfg = DesignSettings.from_config(dict(settings or {}))
    model = get_model("eigennail")
    tex = extract_textures(session_dir, registration_path, frame_aam_path, forces_path, None, "75_rgb",
                           decoded_dir=decoded_dir, channel=model.channel)      # only the channel EigenNail reads
    feats = load_features(model, "75_rgb", f"the textures of {registration_path}", textures=tex)
    forces = pd.read_parquet(forces_path, columns=["image", "trajectory"]).set_index("image")
    missing = ~np.isin(feats.numbers, forces.index.to_numpy())
    if missing.any():
        raise DataError(forces_path, f"lacks {int(missing.sum())} registered image(s), e.g. {feats.numbers[missing][:5]}")
    placement = forces.loc[feats.numbers, "trajectory"].to_numpy()
    with progress_bar(total=cfg.n_repeats, desc=f"calibration strategies {session_id}", disable=not progress) as bar:
        table = compare_strategies(feats.x, feats.forces, feats.numbers, placement, cfg, study_seed, session_id,
                                   progress=bar.update)
    per_image = recording_minutes_per_image(log_path, len(feats.numbers))
    table["session_min"] = table["n_images"] * per_image
    summary = dataset_summary(table)
    write_parquet(out_path, table, summary={"session": session_id, "minutes_per_image": per_image,
                                            "settings": cfg.as_params(), "per_budget": summary.to_dict("records")})
    log.info("%s calibration strategies (mean test RMS over %d repeats, N):\n%s", session_id, cfg.n_repeats,
             summary.pivot(index="budget", columns="strategy", values="rms_overall_N").round(4).to_string())
    return table


def per_dataset_table(paths: Sequence[str], session_ids: Sequence[str]) -> pd.DataFrame:
    """Every data set's :func:`dataset_summary` rows, with ``dataset``, ``subject``, ``finger``
    and ``led`` columns (from each file's session)."""
    if len(paths) != len(session_ids):
        raise ValueError(f"{len(paths)} strategy tables for {len(session_ids)} data sets")
    frames = []
    for path, sid in zip(paths, session_ids):
        meta = read_parquet_summary(path)
        if meta.get("session") != sid:
            raise DataError(path, f"holds data set {meta.get('session')!r}, expected {sid!r}")
        d = dataset_summary(pd.read_parquet(path))
        d["session_min"] = d["n_images"] * float(meta["minutes_per_image"])
        subject, dataset = sid.split("/")
        finger, led = dataset.split("_")
        frames.append(d.assign(dataset=sid, subject=subject, finger=finger, led=led))
    return pd.concat(frames, ignore_index=True)


def summarize_calibration(paths: Sequence[str], session_ids: Sequence[str], out: Mapping[str, str],
                          pooled_paths: Sequence[str] = (), preannotation_paths: Sequence[str] = ()) -> pd.DataFrame:
    """Rule summarize_calibration: across data sets, per strategy and budget, the error with
    its 95 % interval (:func:`efficiency_table`), the ANOVA/Tukey comparison of the strategies
    at each budget (blocked by data set), and the figure of error against images and minutes;
    with ``pooled_paths`` (:func:`compare_pooled_models`' tables) the pooled models against
    per-subject EigenNail at each image count, tested across subjects, and their figure; with
    ``preannotation_paths`` (:func:`preannotate_training`'s tables) the generic AAM's
    pre-annotation per data set (:func:`fingernail.evaluation.pooled.preannotation_summary`).

    ``out`` names the outputs: ``per_dataset``, ``efficiency``, ``efficiency_csv``, ``groups``,
    ``anova``, ``tukey``, ``figure`` (and ``pooled``, ``pooled_tests``, ``figure_pooled``,
    ``preannotation``).
    """
    from fingernail.study.figures import figure_calibration_efficiency
    from fingernail.study.stats import anova_tukey

    per = per_dataset_table(paths, session_ids)
    eff = efficiency_table(per)
    reach = smallest_reaching_budget(eff)
    write_parquet(out["per_dataset"], per)
    write_parquet(out["efficiency"], eff, summary={"smallest_reaching_budget": reach})
    write_csv(out["efficiency_csv"], eff)
    # the strategies compared at each budget on its own (equal image counts), blocked by data set
    strategies = [s for s in dict.fromkeys(per["strategy"]) if s != "full"]
    groups, anovas, tukeys = [], [], []
    for budget, d in per[per["strategy"].isin(strategies)].groupby("budget", sort=True):
        res = anova_tukey(d, "rms_overall_N", "strategy", levels=strategies)
        groups.append(res.groups.assign(budget=budget))
        anovas.append(res.anova.assign(budget=budget, design=res.design))
        tukeys.append(res.tukey.assign(budget=budget))
    write_csv(out["groups"], pd.concat(groups, ignore_index=True))
    write_csv(out["anova"], pd.concat(anovas, ignore_index=True))
    write_csv(out["tukey"], pd.concat(tukeys, ignore_index=True))
    figure_calibration_efficiency(eff, per, out["figure"])
    if pooled_paths:
        summarize_pooled(pooled_paths, out)
    if preannotation_paths:
        from fingernail.evaluation.pooled import preannotation_summary

        pre = preannotation_summary(pd.concat([pd.read_parquet(p) for p in preannotation_paths], ignore_index=True))
        write_csv(out["preannotation"], pre)
        log.info("generic AAM pre-annotation of the training images:\n%s", pre.round(3).to_string())
    log.info("calibration efficiency (%d data sets):\n%s\nsmallest budget reaching the full pool's error: %s",
             per["dataset"].nunique(), eff.round(4).to_string(), reach)
    return eff


# --- models that start from other people ------------------------------------------------------


def build_generic_frame(aam_paths: Sequence[str], session_ids: Sequence[str], out_path: str) -> dict[str, Any]:
    """Rule build_generic_frame: one finger's generic frame, the Procrustes mean of its data
    sets' standard AAM mean shapes (:func:`fingernail.evaluation.pooled.generic_shape`),
    triangulated as an AAM's (§3.4.4). Written with the data sets it was made from."""
    from fingernail.aam import AAM
    from fingernail.aam.warp import triangulate
    from fingernail.evaluation.pooled import generic_shape
    from fingernail.io.atomic import write_npz

    models = [AAM.load(p) for p in aam_paths]
    layouts = {(m.n_landmarks, m.n_finger, m.finger_segments) for m in models}
    if len(layouts) != 1:
        raise DataError(aam_paths[0], f"the data sets' AAMs have different point sets {sorted(layouts)}; a generic "
                        "frame needs the same landmarks in every data set")
    shape = generic_shape([m.mean_shape for m in models])
    n_finger, segments = models[0].n_finger, models[0].finger_segments
    triangles = triangulate(shape, n_finger, segments)
    write_npz(out_path, shape=shape, triangles=triangles, n_finger=np.array(n_finger),
              finger_segments=np.array(segments, np.int64).reshape(-1, 2), datasets=np.array(list(session_ids)))
    log.info("generic frame of %d data sets: %d landmarks, %d triangles", len(models), len(shape), len(triangles))
    return {"shape": shape, "triangles": triangles}


def load_generic_frame(path: str):
    """The :class:`fingernail.aam.warp.Frame` of a generic-frame file."""
    from fingernail.aam.warp import make_frame

    try:
        with np.load(path) as z:
            shape, triangles = z["shape"], z["triangles"]
    except (FileNotFoundError, KeyError) as exc:
        raise DataError(path, f"is not a generic frame ({exc})") from None
    return make_frame(shape, triangles)


def sample_generic_textures(session_dir: str, registration_path: str, forces_path: str, frame_path: str,
                            out_path: str, session_id: str, decoded_dir: str | None = None) -> dict[str, np.ndarray]:
    """Rule sample_generic_textures: a data set's green pixels in its finger's generic frame,
    sampled through the standard registration's landmarks (the images it set aside left out)."""
    from fingernail.io import read_session
    from fingernail.io.atomic import write_npz
    from fingernail.io.decoded import image_reader
    from fingernail.io.forces import read_forces
    from fingernail.landmarks.table import landmark_points
    from fingernail.registration.textures import sample_frame_textures
    from fingernail.vocab import FORCE_COLUMNS

    frame = load_generic_frame(frame_path)
    reg = pd.read_parquet(registration_path)
    if "set_aside" in reg:
        reg = reg.loc[~reg["set_aside"].to_numpy(bool)]
    numbers = reg["image"].astype(int).tolist()
    landmarks = np.stack(landmark_points(reg, "landmarks"))
    if landmarks.shape[1] != len(frame.shape):
        raise DataError(registration_path, f"{landmarks.shape[1]} landmarks per image, the generic frame "
                        f"{frame_path} has {len(frame.shape)}")
    table = read_forces(forces_path).set_index("image")
    missing = sorted(set(numbers) - set(table.index.astype(int)))
    if missing:
        raise DataError(forces_path, f"lacks {len(missing)} registered image(s), e.g. {missing[:5]}")
    forces = table.loc[numbers, list(FORCE_COLUMNS)].to_numpy(np.float64)
    x = sample_frame_textures(frame, image_reader(read_session(session_dir), decoded_dir), numbers, landmarks,
                              channel="green")
    arrays = {"textures": x, "image": np.asarray(numbers, np.int64), "forces": forces,
              "session": np.array(session_id)}
    write_npz(out_path, compressed=False, **arrays)
    log.info("%s: green pixels of %d images in the generic frame (%d pixels)", session_id, len(numbers), x.shape[1])
    return arrays


def pooled_settings(analysis: Mapping[str, Any]) -> dict[str, Any]:
    """The pooled models' settings from the configuration's ``analysis`` block (``pooled``),
    checked, as plain values for Snakemake's parameters (:func:`_checked_settings`)."""
    from fingernail.evaluation.pooled import PooledSettings

    return _checked_settings(analysis, "pooled", PooledSettings)


def compare_pooled_models(texture_paths: Sequence[str], session_ids: Sequence[str], out_path: str, study_seed: int,
                          key: str, settings: Mapping[str, Any] | None = None, progress: bool = True) -> pd.DataFrame:
    """Rule compare_pooled_models: leave one subject out over one finger's and LED's data sets
    (:func:`fingernail.evaluation.pooled.compare_pooled`), written to ``out_path``."""
    from fingernail.evaluation.pooled import DatasetPixels, PooledSettings, compare_pooled

    cfg = PooledSettings.from_config(dict(settings or {}))
    data = []
    for path, sid in zip(texture_paths, session_ids):
        with np.load(path) as z:
            if str(z["session"]) != sid:
                raise DataError(path, f"holds data set {str(z['session'])!r}, expected {sid!r}")
            data.append(DatasetPixels(sid, sid.split("/")[0], z["textures"], z["forces"]))
    widths = {d.x.shape[1] for d in data}
    if len(widths) != 1:
        raise DataError(texture_paths[0], f"the data sets' generic-frame pixels differ in number {sorted(widths)}")
    with progress_bar(total=len(data), desc=f"pooled models {key}", disable=not progress) as bar:
        table = compare_pooled(data, cfg, study_seed, progress=bar.update)
    table.insert(0, "group", key)
    write_parquet(out_path, table, summary={"group": key, "datasets": list(session_ids), "settings": cfg.as_params()})
    log.info("%s pooled models (mean test RMS, N):\n%s", key,
             table.groupby(["n_images", "model"])["rms_overall_N"].mean().unstack().round(4).to_string())
    return table


def summarize_pooled(paths: Sequence[str], out: Mapping[str, str]) -> pd.DataFrame:
    """The pooled models across the study: every group's rows (``out["pooled"]``), pooled minus
    per-subject error at every count and the whole pool, tested across subjects
    (:func:`fingernail.evaluation.pooled.paired_difference`, ``out["pooled_tests"]``), and the
    figure (``out["figure_pooled"]``)."""
    from fingernail.evaluation.pooled import paired_difference
    from fingernail.study.figures import figure_pooled_models

    table = pd.concat([pd.read_parquet(p) for p in paths], ignore_index=True)
    counts = sorted(int(c) for c in table.loc[~table["whole_pool"], "n_images"].unique())
    tests = paired_difference(table, counts + [-1])
    write_parquet(out["pooled"], table)
    write_csv(out["pooled_tests"], tests)
    figure_pooled_models(table, out["figure_pooled"])
    log.info("pooled models against per-subject EigenNail (%d data sets):\n%s", table["dataset"].nunique(),
             tests.round(4).to_string())
    return tests


def preannotate_training(session_dirs: Sequence[str], landmarks_paths: Sequence[str],
                         annotations_dirs: Sequence[str], session_ids: Sequence[str], out_path: str,
                         progress: bool = True) -> pd.DataFrame:
    """Rule preannotate_training: for each data set of one finger and LED, a generic AAM built
    from the other subjects' training images and landmarks (their clicks smoothed, as each
    data set's own AAM is built; no refinement) pre-annotates its training images by the
    automatic initialisation alone, and each pre-annotation is compared with the landmarks of
    the person's own clicks. One row per training image: ``dataset, subject, image``,
    ``landmark_rms_px`` (the RMS over corresponding landmarks), ``contour_rms_px`` (the RMS
    distance of each landmark from the person's own contour, finger or nail: what an annotator
    checking the outline sees) and ``clicks`` (the clicks it took)."""
    from fingernail.aam import AAMParams
    from fingernail.aam import build_aam as build_appearance_model
    from fingernail.aam import initialise
    from fingernail.io import read_images, read_session
    from fingernail.landmarks.sources import read_used_annotations
    from fingernail.landmarks.table import finger_segments, landmark_points
    from fingernail.registration.error import landmark_error_vs_truth

    subjects = [sid.split("/")[0] for sid in session_ids]
    if len(set(subjects)) < 2:
        raise ValueError(f"a generic AAM needs data sets of at least two subjects, got {sorted(set(subjects))}")
    tables = [pd.read_parquet(p) for p in landmarks_paths]
    sessions = [read_session(d) for d in session_dirs]
    images = [read_images(s, t["image"].astype(int).tolist()) for s, t in zip(sessions, tables)]
    rows = []
    with progress_bar(total=len(session_ids), desc="generic AAM pre-annotation", disable=not progress) as bar:
        for k, sid in enumerate(session_ids):
            others = [j for j in range(len(session_ids)) if subjects[j] != subjects[k]]
            model = build_appearance_model(
                [im for j in others for im in images[j]],
                [lm for j in others for lm in landmark_points(tables[j])], channel="rgb", params=AAMParams(),
                n_finger=int(tables[k]["n_finger"].iloc[0]), finger_segments=finger_segments(tables[k]))
            clicks = read_used_annotations(annotations_dirs[k])
            n_finger = int(tables[k]["n_finger"].iloc[0])
            for number, img, own in zip(tables[k]["image"].astype(int), images[k], landmark_points(tables[k])):
                guess = initialise(model, img).landmarks
                a = clicks[int(number)]
                # along the person's own contours (finger open, nail closed): sliding is no error
                contour = landmark_error_vs_truth(guess[None], n_finger, [own[:n_finger]], [own[n_finger:]])[0]
                rows.append({"dataset": sid, "subject": subjects[k], "image": int(number),
                             "landmark_rms_px": float(np.sqrt(np.mean(np.sum((guess - own) ** 2, axis=1)))),
                             "contour_rms_px": float(contour), "clicks": int(len(a.finger) + len(a.nail)),
                             "n_others": len(others)})
            bar.update(1)
    table = pd.DataFrame(rows)
    write_parquet(out_path, table, summary={"datasets": list(session_ids)})
    log.info("generic AAM pre-annotation, RMS distance from the own contours per data set (px):\n%s",
             table.groupby("dataset")["contour_rms_px"].describe().round(2).to_string())
    return table
