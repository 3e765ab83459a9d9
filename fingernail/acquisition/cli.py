"""``fingernail-rig``: the simulated calibration rig from the command line.

Subcommands::

    fingernail-rig grid --type cartesian|cylindrical [--density full|coarse]
    fingernail-rig session --subject S03 --finger index --led white [--grid cartesian] --seed N --out data/raw
    fingernail-rig characterize --out results/controller
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fingernail.acquisition.grids import GRID_DENSITIES
from fingernail.vocab import FINGERS, GRID_TYPES, LEDS


def _grid(args: argparse.Namespace) -> int:
    from fingernail.acquisition.grids import GridSpec, grid_summary, make_grid
    from fingernail.vocab import region_of

    pts = make_grid(GridSpec(kind=args.type, coarsen=GRID_DENSITIES[args.density]))
    reg = region_of(pts)
    print("# Fx_N\tFy_N\tFz_N\tregion")
    for p, r in zip(pts, reg):
        print(f"{p[0]:.4f}\t{p[1]:.4f}\t{p[2]:.4f}\t{r}")
    per = ", ".join(f"{r}: {n}" for r, n in grid_summary(pts).items())
    print(f"# {args.type} grid ({args.density}): {len(pts)} points; per region {per}")
    return 0


def _session(args: argparse.Namespace) -> int:
    from fingernail.acquisition.sim import CameraParams
    from fingernail.acquisition.sim.session import SessionConfig, run_session

    out = Path(args.out)
    truth = Path(args.truth) if args.truth else out.parent / "truth"
    faults = tuple(tuple(int(v) for v in f.split(":")) for f in args.force_fault)
    cfg = SessionConfig(subject=args.subject, finger=args.finger, led=args.led, study_seed=args.seed,
                        grid=None if args.grid == "random" else args.grid, grid_density=args.density,
                        camera=CameraParams.from_config({"frame_width": args.frame_width,
                                                         "frame_height": args.frame_height, "aoi": args.aoi,
                                                         "finger_scale": args.finger_scale, "bits": args.bits}),
                        forced_faults=faults)
    s = run_session(cfg, out, truth, overwrite=args.overwrite, progress=not args.quiet)
    ses = s.session
    print(f"{ses.id}: {ses.n_images} images, grid {ses.grid}, region order {ses.region_order}, "
          f"{len(ses.faults)} fault(s)")
    print(f"simulated {s.simulated_s:.0f} s (rig active {s.active_s:.0f} s) in {s.wall_s:.1f} s wall "
          f"(physics {s.wall_physics_s:.1f} s, render+write {s.wall_render_s:.1f} s) -> {s.raw_dir}")
    return 0


def _characterize(args: argparse.Namespace) -> int:
    from fingernail.acquisition.characterize import characterize

    s = characterize(args.out, seed=args.seed)
    steps = s["steps"]
    for _, r in steps[steps.stepped].iterrows():
        print(f"step {r.step:5s} F{r.axis}: 2% settling {r.settling_s:.3f} s, overshoot {r.overshoot_pct:.0f} %")
    rot = s["rotating"]
    print(f"rotating shear: RMS error x {rot['rms_x_N']:.3f} y {rot['rms_y_N']:.3f} z {rot['rms_z_N']:.3f} N, "
          f"angle {rot['rms_angle_rad']:.3f} rad")
    for _, m in s["margins"].iterrows():
        print(f"{m.direction:3s}: bandwidth {m.bandwidth_hz:.1f} Hz, gain margin {m.gain_margin:.2f}, "
              f"phase margin {m.phase_margin_deg:.1f} deg")
    print(f"slowest 2% settling {s['max_settling_s']:.3f} s vs the 0.1 s goal "
          f"({s['max_settling_s'] - 0.1:+.3f} s); largest overshoot {s['max_overshoot_pct']:.0f} % -> {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fingernail-rig",
        description="Simulated fingernail-imaging calibration rig (maglev flotor, Nano17, PIVF force "
                    "control, synthetic camera). Writes sessions in the data contract of docs/architecture.md.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    g = sub.add_parser("grid", help="print the points of a calibration grid and their count",
                       description="Print a calibration grid (§4.3.2): one line per point (Fx, Fy, Fz in N, "
                                   "pressing is Fz < 0, and its region 1–9), then the count.")
    g.add_argument("--type", choices=GRID_TYPES, default="cartesian", help="grid type")
    g.add_argument("--density", choices=tuple(GRID_DENSITIES), default="full",
                   help="full: the dissertation's ΔF steps; coarse: every ΔF doubled")
    g.set_defaults(func=_grid)

    s = sub.add_parser("session", help="run one simulated session",
                       description="Run one session (subject × finger × LED: 27 trajectories, one image per "
                                   "target) and write {out}/{subject}/{finger}_{led}/ plus its truth.")
    s.add_argument("--subject", required=True, help="subject id, e.g. S03")
    s.add_argument("--finger", required=True, choices=FINGERS)
    s.add_argument("--led", required=True, choices=LEDS)
    s.add_argument("--grid", choices=("random", *GRID_TYPES), default="random",
                   help="calibration grid; random draws it from the session seed (default)")
    s.add_argument("--density", choices=tuple(GRID_DENSITIES), default="full", help="grid density")
    s.add_argument("--seed", type=int, required=True, help="study seed (every session seed derives from it)")
    s.add_argument("--out", required=True, help="the data/raw directory")
    s.add_argument("--truth", help="the data/truth directory (default: beside --out)")
    s.add_argument("--frame-width", type=int, default=1024, help="sensor width [px]")
    s.add_argument("--frame-height", type=int, default=768, help="sensor height [px]")
    s.add_argument("--aoi", type=int, nargs=4, metavar=("X0", "Y0", "W", "H"), default=[256, 192, 512, 384],
                   help="camera area of interest (default: 512×384 in the centre)")
    s.add_argument("--finger-scale", type=float, default=1.0, help="finger size relative to the paper's")
    s.add_argument("--bits", type=int, choices=(8, 16), default=8, help="image bit depth / force codec")
    s.add_argument("--force-fault", action="append", default=[], metavar="TRAJ:TARGET",
                   help="inject a workspace fault at target TARGET (0-based) of trajectory TRAJ (1–27); repeatable")
    s.add_argument("--overwrite", action="store_true", help="replace an existing session")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_session)

    c = sub.add_parser("characterize", help="characterise the force controller",
                       description="Step responses, rotating-shear tracking and 0.1–100 Hz sweeps of the PIVF "
                                   "controller with Table 2.2's gains on the simulated rig; writes Parquet + PNG.")
    c.add_argument("--out", default="results/controller", help="output directory")
    c.add_argument("--seed", type=int, default=0, help="seed of the rig's hardware errors and noise")
    c.set_defaults(func=_characterize)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (FileExistsError, ValueError) as exc:
        print(f"fingernail-rig: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
