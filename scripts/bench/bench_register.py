"""Benchmark: register every image of one data set, as rule register_images does.

Runs :func:`fingernail.workflow.register.register_images` on a finished run's data set (its
session, decoded forces, training landmarks and AAM) with the configuration's registration and
smoothing settings, and times it, wall clock. As in the workflow, the images come from the data
set's decoded copy when ``analysis.decode_once`` is on (:mod:`fingernail.io.decoded`; written here first,
timed as ``decode_s``, and not included in ``register_s``: the workflow writes it once for ≈ 35
jobs); with ``--png`` or ``decode_once: false`` from the PNGs, decoded within the rule's thread budget
(``--threads``, default 1 as the rule declares: each image decoded when the search asks for it;
2: one thread decoding beside the search) (included in ``register_s``; ``decode_s`` is then an untimed warm-up read of the
PNGs alone, the page cache as in a workflow).

    python scripts/bench/bench_register.py RUN_DIR [--dataset S01/index_white] [--variant 75_rgb]

``RUN_DIR`` holds ``data/`` and ``results/`` of a run at the scale to measure (the default
study's: ``snakemake -j2 --configfile config/config.yaml``, or one data set of it). Last line:
``register_s=… images=… per_image_ms=… decode_s=… source=decoded|png converged_pct=… passes=…``.
"""

from __future__ import annotations

import os

from fingernail.threads import one_blas_thread  # noqa: E402  (before NumPy: one core per process)

one_blas_thread()

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import yaml  # noqa: E402

from fingernail.io import read_images, read_session  # noqa: E402
from fingernail.io.decoded import write_decoded  # noqa: E402
from fingernail.io.forces import read_forces  # noqa: E402
from fingernail.workflow.register import register_images  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path, help="a run directory with data/ and results/")
    p.add_argument("--dataset", default="S01/index_white", help="subject/finger_led (default S01/index_white)")
    p.add_argument("--variant", default="75_rgb", help="AAM variant (default 75_rgb, the standard)")
    p.add_argument("--configfile", type=Path, default=REPO / "config" / "config.yaml",
                   help="configuration of the run (its analysis.registration and smoothing; default config/config.yaml)")
    p.add_argument("--png", action="store_true",
                   help="register from the PNGs even if the configuration decodes them once")
    p.add_argument("--threads", type=int, default=1,
                   help="the job's threads, as rule register_images declares them (default 1)")
    a = p.parse_args()
    from fingernail.io.images import decode_with
    decode_with(a.threads)
    cfg = yaml.safe_load(a.configfile.read_text())
    from snakemake.utils import validate  # the schema's defaults, as the workflow's Snakefile applies them

    validate(cfg, str(REPO / "config" / "schema" / "config.schema.yaml"))
    res = a.run_dir / cfg.get("results_dir", "results") / a.dataset
    raw = a.run_dir / cfg.get("data_dir", "data") / "raw" / a.dataset
    truth = a.run_dir / cfg.get("data_dir", "data") / "truth" / a.dataset
    for f in (res / "forces.parquet", res / "landmarks" / f"{a.variant}.parquet", res / "aam" / f"{a.variant}.npz"):
        if not f.is_file():
            raise SystemExit(f"bench_register: {f} is missing (run the workflow up to build_aam first)")
    session = read_session(raw)
    numbers = read_forces(res / "forces.parquet")["image"].astype(int).tolist()
    an = cfg["analysis"]
    from_decoded = bool(an["decode_once"]) and not a.png
    with tempfile.TemporaryDirectory(dir=a.run_dir) as tmp:
        decoded = Path(tmp) / "decoded"
        t0 = time.perf_counter()
        if from_decoded:
            write_decoded(session, numbers, decoded)
        else:
            read_images(session, numbers)
        decode_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        table = register_images(str(raw), str(res / "forces.parquet"), str(res / "landmarks" / f"{a.variant}.parquet"),
                                str(res / "aam" / f"{a.variant}.npz"), str(truth) if truth.is_dir() else None,
                                str(Path(tmp) / "registration.parquet"), a.variant, cfg["study"]["seed"],
                                an["simulated_annotator"], an["registration"], **an["smoothing"], progress=False,
                                decoded_dir=str(decoded) if from_decoded else None)
        register_s = time.perf_counter() - t0
    n = len(table)
    conv = 100.0 * float(table["converged"].mean())
    print(f"{a.dataset} {a.variant}: {n} images of {session.image_size[0]}x{session.image_size[1]} px, "
          f"load_avg_1min={os.getloadavg()[0]:.2f} cores={os.cpu_count()}")
    print(f"register_s={register_s:.2f} images={n} per_image_ms={1e3 * register_s / n:.2f} decode_s={decode_s:.2f} "
          f"source={'decoded' if from_decoded else 'png'} converged_pct={conv:.1f} passes={int(table['registration_pass'].max())}")


if __name__ == "__main__":
    main()
