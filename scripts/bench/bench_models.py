"""Benchmark: every force model × 100 shared splits on one default-size data set, one core.

Prints ``validate_all_s=…`` (all models), ``validate_<model>_s=…`` per model,
``monitor_calibration_s=…`` (one model's re-placement monitor: its 200 bootstrap streams, the
data set's images as 27 trajectories in capture order, EigenNail's fitted forces as the
predictions) and ``predict_ms_median=…`` (EigenNail, one registered image at a time, 100 images).

With ``--textures`` (and ``--registration`` for the AAM-parameter models) it uses a real
data set of the workflow (``results/<subject>/<finger>_<led>/textures/75_rgb.npz``);
otherwise a synthetic one of ``--images`` × ``--pixels`` whose pixels are sigmoids of force.
Run with one BLAS thread: ``OPENBLAS_NUM_THREADS=1 python scripts/bench/bench_models.py``.
"""
import argparse

from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import time  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fingernail.evaluation.monitor import calibrate_monitor  # noqa: E402
from fingernail.evaluation.timing import time_predictions  # noqa: E402
from fingernail.evaluation.validation import repeated_random_splits, validate  # noqa: E402
from fingernail.models import MODELS  # noqa: E402
from fingernail.models.features import registered_pixels  # noqa: E402
from fingernail.models.parameters import aam_parameter_features  # noqa: E402
from fingernail.registration.textures import load_textures  # noqa: E402


def synthetic(n: int, d: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    f = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n), rng.uniform(-6, 0, n)])
    u = rng.normal(size=(d, 3)) * rng.uniform(0, 1, (d, 1))
    x = 90 + 80 / (1 + np.exp(-(f @ u.T) / 2)) + rng.normal(0, 2, (n, d))
    params = {p: f @ rng.normal(size=(3, k)) + rng.normal(0, 0.3, (n, k)) for p, k in (("b_s", 8), ("b_g", 9), ("c", 9))}
    return x.astype(np.float32), f, params


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--textures", help="a textures/{variant}.npz artefact (default: synthetic data)")
    ap.add_argument("--registration", help="its registration/{variant}.parquet (for the parameter models)")
    ap.add_argument("--images", type=int, default=800)
    ap.add_argument("--pixels", type=int, default=40000)
    ap.add_argument("--splits", type=int, default=100)
    ap.add_argument("--models", nargs="*", default=[m for m in MODELS if MODELS[m].features != "fixed_crop"],
                    help="models to run (fixed_crop is EigenNail on other pixels: not repeated)")
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    if a.textures:
        tex = load_textures(a.textures)
        x, f = registered_pixels(tex, "green"), tex["forces"]
        reg = pd.read_parquet(a.registration) if a.registration else None
        params = {p: aam_parameter_features(reg, p, tex["image"]) for p in ("b_s", "b_g", "c")} if reg is not None else {}
    else:
        x, f, params = synthetic(a.images, a.pixels, rng)
    print(f"data: {x.shape[0]} images x {x.shape[1]} pixels, {a.splits} splits")
    splits = repeated_random_splits(len(x), a.splits, 0.25, np.random.default_rng(1))
    total = 0.0
    for name in a.models:
        spec = MODELS[name]
        feats = params.get(spec.parameter) if spec.features == "aam_parameters" else x
        if feats is None:
            print(f"validate_{name}_s=skipped (no registration given)")
            continue
        t = time.perf_counter()
        r = validate(spec.make(), feats, f, splits, progress=False)
        dt = time.perf_counter() - t
        total += dt
        print(f"validate_{name}_s={dt:.2f} rms_overall_N={r.overall:.3f}", flush=True)
    print(f"validate_all_s={total:.2f}")
    en = MODELS["eigennail"].make().fit(x, f)
    # the monitor's signature: the first texture modes' stand-in (the data's leading EigenNail
    # coordinates when no registration is given)
    b_g = params.get("b_g") if "b_g" in params else en.nail_space(x)[:, :9]
    trajectory = np.arange(len(x)) * 27 // len(x)
    args = (np.zeros((len(x), 0)), b_g, np.ones(0), b_g.std(axis=0), en.predict(x), trajectory)
    calibrate_monitor(*args, np.random.default_rng(2), n_bootstrap=2)     # loads the compiled kernel
    t0 = time.perf_counter()
    calibrate_monitor(*args, np.random.default_rng(2))
    print(f"monitor_calibration_s={time.perf_counter() - t0:.3f}", flush=True)
    t = time_predictions(en.predict, x, rng.choice(len(x), 100, replace=False))
    print(f"predict_ms_median={t.median_ms:.4f} (95% CI {t.ci_low_ms:.4f}-{t.ci_high_ms:.4f}, EigenNail, "
          f"{en.n_components} EigenNails)")


if __name__ == "__main__":
    main()
