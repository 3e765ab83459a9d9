"""Benchmark of the AAM library on a simulated session.

Simulates one subject's session with the synthetic finger camera, builds the 75-point
model (channel ``rgb`` by default) from ~10 training images at varied forces, and fits
held-out images of the same subject on one core. Two models: ``truth_trained`` (landmarks
smoothed from the true dense contours: the accuracy of the search itself) and
``click_trained`` (landmarks smoothed from simulated clicks, as the pipeline does; its
error includes the annotation error). For each:

* sequential-registration case (timed): the search starts from the true landmarks
  displaced by a random translation of at most 5 px;
* displaced case: from the mean shape at the true pose displaced by 10 px, 5° and 5 %.

Landmark error = distance from each fitted landmark to the dense true contour (finger
landmarks to the finger contour, nail landmarks to the nail loop), RMS per image.
Last line (click-trained model, sequential case):
``fit_ms_median=… landmark_rms_px_median=… converged_pct=… pixels=…``;
``fit_ms`` is the process CPU time of the (single-threaded) fit, which other processes
on a shared machine inflate much less than wall time (they still share caches and memory
bandwidth: the load average is printed); the wall-clock median is on the line before.
``--quick`` uses small frames and few images (well under a minute).
``--interpolation`` (``linear``, the dissertation's, ``spline`` or ``smoothing_spline``) is
the contour interpolation of the click-derived landmarks; landmarks from the dense true contours
(~1 px samples, where linear interpolation is exact) always use ``linear``.
``--snap-radius-px`` (0: off, the dissertation) snaps the click-derived landmarks onto the
image edge (:mod:`fingernail.landmarks.snap`), as ``analysis.smoothing.snap_radius_px`` does.
Both default to the ``analysis.smoothing`` of ``--config`` (the default study's configuration);
``--interpolation linear --snap-radius-px 0`` is the dissertation's. ``--refine-rounds`` (0: off,
the dissertation) refines the click-derived training landmarks groupwise before the click-trained
model is built (:mod:`fingernail.aam.refinement`), as
``analysis.registration.annotation_refinement_rounds`` does (the default).
"""

from __future__ import annotations

import os

from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import argparse  # noqa: E402
from pathlib import Path  # noqa: E402
from dataclasses import replace  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from fingernail.aam import AAMParams, FitParams, Pose, build_aam, fit, initialise  # noqa: E402
from fingernail.landmarks.contours import smooth_landmarks  # noqa: E402
from fingernail.aam.shape import similarity_fit  # noqa: E402
from fingernail.landmarks.contours import CLICK_SIGMA_PX, INTERPOLATIONS  # noqa: E402
from fingernail.acquisition.sim import (CameraParams, Perfusion, make_subject,  # noqa: E402
                                        render, simulate_annotation)
from fingernail.acquisition.sim import FingerPose as CamPose  # noqa: E402
from fingernail.landmarks.snap import SnapParams, snap_landmarks  # noqa: E402
from fingernail.registration.error import landmark_error_vs_truth  # noqa: E402
from fingernail.registration.sequential import RegistrationParams  # noqa: E402


def landmark_rms(lm: np.ndarray, n_finger: int, truth) -> float:
    """RMS distance of fitted landmarks to the true contours (finger open, nail closed)."""
    return float(landmark_error_vs_truth(lm[None], n_finger, [truth.finger], [truth.nail])[0])


def simulate(n: int, camera: CameraParams, seed: int, finger: str):
    """``n`` images of one subject at varied forces and small pose changes."""
    subj = make_subject(seed, finger, camera=camera)
    rng = np.random.default_rng(seed + 1)
    out = []
    for i in range(n):
        fz = rng.uniform(-8.0, -0.5)
        shear = rng.uniform(-0.5, 0.5, 2) * abs(fz)
        force = np.array([shear[0], shear[1], fz])
        perf = Perfusion.initial(subj).advance(force, 2.0)
        pose = CamPose(rng.normal(0, 2), rng.normal(0, 2), rng.normal(0, 0.01),
                       1 + rng.normal(0, 0.005))
        img, truth = render(subj, force, perf, pose, "white", rng, camera, t_s=2.0 * i)
        out.append((img, truth))
    return out, rng


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small frames, few images")
    ap.add_argument("--channel", default="rgb")
    ap.add_argument("--points", default="75")
    ap.add_argument("--finger", default="index")
    ap.add_argument("--train", type=int, default=10)
    ap.add_argument("--test", type=int, default=40)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--appearance-weight", default=AAMParams().appearance_weight,
                    choices=("dissertation", "cootes"))
    ap.add_argument("--config", default=str(Path(__file__).resolve().parents[2] / "config" / "config.yaml"),
                    help="the configuration whose analysis.smoothing and search are the defaults of "
                         "--interpolation, --snap-radius-px and --max-pixels")
    ap.add_argument("--interpolation", default=None, choices=INTERPOLATIONS,
                    help="contour interpolation of the click-derived landmarks (default: the configuration's)")
    ap.add_argument("--snap-radius-px", type=float, default=None,
                    help="snap the click-derived landmarks onto the image edge within this radius (0: off; "
                         "default: the configuration's)")
    ap.add_argument("--click-sigma-px", type=float, default=CLICK_SIGMA_PX,
                    help="spline only: expected click scatter (smoothing s = m·σ²)")
    ap.add_argument("--clicks-only", action="store_true",
                    help="skip the model trained on the true contours")
    ap.add_argument("--min-improvement", type=float, default=FitParams().min_improvement)
    ap.add_argument("--max-iter", type=int, default=FitParams().max_iter)
    ap.add_argument("--min-step-px", type=float, default=FitParams().min_step_px)
    ap.add_argument("--residual-tol-ref", type=float, default=FitParams().residual_tol_ref)
    ap.add_argument("--refine-rounds", type=int, default=None,
                    help="groupwise refinement rounds of the click-derived training landmarks (0: off, the "
                         "dissertation; default: the configuration's analysis.registration.annotation_refinement_rounds)")
    ap.add_argument("--max-pixels", type=int, default=None,
                    help="search each level on a lattice of about this many pixels (default: the "
                         "configuration's analysis.registration.max_search_pixels; 0 = every pixel, the dissertation)")
    args = ap.parse_args()
    analysis = yaml.safe_load(Path(args.config).read_text()).get("analysis") or {}
    smoothing = analysis.get("smoothing") or {}
    registration = RegistrationParams.from_config(analysis.get("registration"))
    if args.max_pixels is None:
        args.max_pixels = registration.fit.max_pixels or 0
    if args.refine_rounds is None:
        args.refine_rounds = registration.annotation_refinement_rounds
    click_build = replace(registration.aam, refine_rounds=args.refine_rounds, appearance_weight=args.appearance_weight)
    if args.interpolation is None:
        args.interpolation = smoothing.get("interpolation", "linear")
    if args.snap_radius_px is None:
        args.snap_radius_px = float(smoothing.get("snap_radius_px", 0.0))
    cv2.setNumThreads(1)
    if args.quick:
        camera = CameraParams(frame_width=256, frame_height=192, finger_scale=0.4)
        n_train, n_test = min(args.train, 8), min(args.test, 12)
    else:
        # paper scale: a 512×384 AOI around the finger (finger region ≈ 300×300 px)
        camera = CameraParams(aoi=(256, 192, 512, 384))
        n_train, n_test = args.train, args.test
    data, rng = simulate(n_train + n_test, camera, args.seed, args.finger)
    train, test = data[:n_train], data[n_train:]
    clicks = [simulate_annotation(t, rng, f"{i + 1:06d}.png") for i, (_, t) in enumerate(train)]
    params = FitParams(min_improvement=args.min_improvement, max_iter=args.max_iter,
                       min_step_px=args.min_step_px, residual_tol_ref=args.residual_tol_ref,
                       max_pixels=args.max_pixels or None)
    if not args.clicks_only:
        # the search alone: trained on landmarks smoothed from the true dense contours
        exact = [smooth_landmarks(t.finger, t.nail, args.points) for _, t in train]
        evaluate("truth_trained", exact, train, test, args, params, rng, do_init=False,
                 build_params=AAMParams(appearance_weight=args.appearance_weight))
    lms = [smooth_landmarks(a.finger, a.nail, args.points, interpolation=args.interpolation,
                            click_sigma_px=args.click_sigma_px) for a in clicks]
    if args.snap_radius_px > 0:
        snap = SnapParams(radius_px=args.snap_radius_px)
        lms = [replace(lm, points=snap_landmarks(img, lm.points, lm.n_finger, snap, lm.finger_segments)[0])
               for lm, (img, _) in zip(lms, train)]
    evaluate("click_trained", lms, train, test, args, params, rng, do_init=True, final=True, build_params=click_build)


def evaluate(label, lms, train, test, args, params, rng, do_init, final=False,
             build_params: AAMParams = AAMParams()) -> None:
    """Build a model from ``lms`` (with ``build_params``: the click-trained model refines its
    training landmarks as the configuration does) and print its accuracy/speed lines."""
    annot = [landmark_rms(l.points, l.n_finger, t) for l, (_, t) in zip(lms, train)]
    t0 = time.perf_counter()
    model = build_aam([im for im, _ in train], lms, args.channel, build_params)
    build_s = time.perf_counter() - t0
    nf = model.n_finger
    print(f"{label} model: build_s={build_s:.1f} pixels={model.n_pixels} "
          f"channels={model.n_channels} shape_modes={model.shape.n_components} "
          f"texture_modes={model.levels[0].texture.n_components} "
          f"appearance_modes={model.levels[0].appearance.n_components} "
          f"training_landmark_rms_px_median={np.median(annot):.3f}")
    # warm-up (allocations, per-level caches)
    fit(model, test[0][0], Pose(*_true_pose(model, test[0][1], args.points)), params)

    seq_ms, seq_wall, seq_err, seq_conv = [], [], [], []
    disp_err, disp_conv = [], []
    for img, truth in test:
        true_lm = smooth_landmarks(truth.finger, truth.nail, args.points).points
        # sequential case: true landmarks shifted by <= 5 px
        phi, rad = rng.uniform(0, 2 * np.pi), rng.uniform(0, 5.0)
        init = true_lm + rad * np.array([np.cos(phi), np.sin(phi)])
        t0, c0 = time.perf_counter(), time.process_time()
        res = fit(model, img, init, params)
        seq_ms.append(1e3 * (time.process_time() - c0))
        seq_wall.append(1e3 * (time.perf_counter() - t0))
        seq_err.append(landmark_rms(res.landmarks, nf, truth))
        seq_conv.append(res.converged)
        # displaced case: mean shape at the true pose + 10 px, ±5°, ±5 %
        tx, ty, th, s = _true_pose(model, truth, args.points)
        phi = rng.uniform(0, 2 * np.pi)
        p0 = Pose(tx + 10 * np.cos(phi), ty + 10 * np.sin(phi),
                  th + rng.choice([-1, 1]) * np.deg2rad(5), s * (1 + rng.choice([-1, 1]) * 0.05))
        r2 = fit(model, img, p0, params)
        disp_err.append(landmark_rms(r2.landmarks, nf, truth))
        disp_conv.append(r2.converged)
    seq_err, disp_err = np.array(seq_err), np.array(disp_err)
    if do_init:  # automatic initialisation on whole AOI images (a few)
        init_ms, init_err, init_conv = [], [], []
        for img, truth in test[:5]:
            c0 = time.process_time()
            r3 = initialise(model, img)
            init_ms.append(1e3 * (time.process_time() - c0))    # CPU time, as fit_ms
            init_err.append(landmark_rms(r3.landmarks, nf, truth))
            init_conv.append(r3.converged)
        print(f"{label} initialise: image={test[0][0].shape[1]}x{test[0][0].shape[0]} "
              f"landmark_rms_px_median={np.median(init_err):.3f} max={np.max(init_err):.3f} "
              f"(sequential fit on the same images: {np.median(seq_err[:5]):.3f}) "
              f"converged_pct={100 * np.mean(init_conv):.1f} "
              f"init_ms_median={np.median(init_ms):.1f}")
    print(f"{label} displaced_10px_5deg_5pct: landmark_rms_px_median={np.median(disp_err):.3f} "
          f"p90={np.percentile(disp_err, 90):.3f} converged_pct={100 * np.mean(disp_conv):.1f} "
          f"within_1px_pct={100 * np.mean(disp_err <= 1.0):.1f}")
    print(f"{label} sequential_5px: landmark_rms_px_median={np.median(seq_err):.3f} "
          f"p90={np.percentile(seq_err, 90):.3f} fit_ms_median={np.median(seq_ms):.2f} "
          f"fit_ms_p90={np.percentile(seq_ms, 90):.2f} fit_wall_ms_median={np.median(seq_wall):.2f} "
          f"converged_pct={100 * np.mean(seq_conv):.1f} images={len(test)} threads=1 "
          f"load_avg_1min={os.getloadavg()[0]:.2f} cores={os.cpu_count()}")
    if final:
        print(f"fit_ms_median={np.median(seq_ms):.2f} "
              f"landmark_rms_px_median={np.median(seq_err):.3f} "
              f"converged_pct={100 * np.mean(seq_conv):.1f} pixels={model.n_pixels} "
              f"max_pixels={params.max_pixels} "
              f"interpolation={args.interpolation} snap_radius_px={args.snap_radius_px:g} "
              f"click_sigma_px={args.click_sigma_px}")


def _true_pose(model, truth, points):
    q = similarity_fit(model.mean_shape, smooth_landmarks(truth.finger, truth.nail, points).points)
    return q[2], q[3], float(np.arctan2(q[1], q[0])), float(np.hypot(q[0], q[1]))


if __name__ == "__main__":
    main()
