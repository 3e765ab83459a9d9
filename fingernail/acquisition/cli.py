"""``fingernail-rig``: the simulated calibration rig from the command line.

Subcommands::

    fingernail-rig grid --type cartesian|cylindrical [--density full|coarse]
    fingernail-rig session --subject S03 --finger index --led white [--grid cartesian] --seed N --out data/raw
                           [--rig maglev|fixed_sensor] [--display [--speed 1] [--display-port PORT]]
                           [--design random|spread|d_optimal|committee --fraction 0.5 --block 9]
    fingernail-rig characterize --out results/controller
    fingernail-rig identify kinematic|inertial|all|coverage --out DIR [--study-seed N]
    fingernail-rig tune --out DIR [--study-seed N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fingernail.acquisition.adaptive import BLOCK_SIZES, STRATEGIES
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
    from fingernail.acquisition.adaptive import DesignParams
    from fingernail.acquisition.sim.session import SessionConfig, run_session

    out = Path(args.out)
    truth = Path(args.truth) if args.truth else out.parent / "truth"
    faults = tuple(tuple(int(v) for v in f.split(":")) for f in args.force_fault)
    if args.aoi == ["auto"]:
        aoi: object = "auto"
    elif len(args.aoi) == 4 and all(v.isdigit() for v in args.aoi):
        aoi = [int(v) for v in args.aoi]
    else:
        raise SystemExit(f"fingernail-rig session: --aoi takes four non-negative integers or auto, got {' '.join(args.aoi)}")
    cfg = SessionConfig(subject=args.subject, finger=args.finger, led=args.led, study_seed=args.seed,
                        grid=None if args.grid == "random" else args.grid, grid_density=args.density,
                        camera=CameraParams.from_config({"frame_width": args.frame_width,
                                                         "frame_height": args.frame_height, "aoi": aoi,
                                                         "framing_reach_mm": args.reach_mm,
                                                         "finger_scale": args.finger_scale, "bits": args.bits}),
                        forced_faults=faults, rest_s=args.rest_s, gap_s=args.gap_s, rig_kind=args.rig,
                        design=DesignParams(args.design, args.fraction if args.design != "full" else 1.0,
                                            args.block))
    if args.display:
        from fingernail.display import DisplayFeed, SessionDisplay, serving

        feed = DisplayFeed()
        with serving(feed, port=args.display_port, open_browser=not args.no_browser) as server:
            print(f"subject display: {server.url} (session time x{args.speed:g})", flush=True)
            s = run_session(cfg, out, truth, overwrite=args.overwrite, progress=False,
                            display=SessionDisplay(feed, speed=args.speed))
    else:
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


def _identify(args: argparse.Namespace) -> int:
    from fingernail.acquisition.identify.experiments import identify_inertial, identify_kinematic
    from fingernail.acquisition.identify.rig import IdentificationSettings, identify_rig
    from fingernail.acquisition.sim.hardware import study_hardware

    out = Path(args.out)
    hw = study_hardware(args.study_seed)
    if args.what == "kinematic":
        k = identify_kinematic(out, hw, args.seed, args.poses, progress=not args.quiet)
        print(f"static calibration: {k['n_points']} corner points in {k['n_poses']} views, {k['iterations']} "
              f"Gauss-Newton iterations, residual u {k['residual_u_px']:.3f} / v {k['residual_v_px']:.3f} px")
        print(f"condition number {k['condition_number']:.0f} (dissertation 53-54); z_s = {k['z_s_mm']:.3f} "
              f"± {k['z_s_ci95_mm']:.3f} mm (simulated truth {k['z_s_true_mm']:.3f}); "
              f"{k['n_covered']}/{k['n_parameters']} intervals hold the truth -> {out}")
    elif args.what == "inertial":
        i, fit = identify_inertial(out, hw, args.seed, args.duration)
        print(f"inertial identification over {args.duration:.0f} s: condition number {i['condition_number']:.1f} "
              f"(dissertation 4.4); {i['n_covered']}/{i['n_parameters']} intervals hold the truth")
        print(f"mass {fit.table[0]:.4f} ± {1.96 * fit.table_std[0]:.4f} kg (true {hw.flotor.mass_kg:.4f}); "
              f"validation RMS Fz {i['validation_rms_identified']['Fz']:.3f} N identified vs "
              f"{i['validation_rms_nominal']['Fz']:.3f} N with Table 2.1 -> {out}")
    elif args.what == "coverage":
        from fingernail.acquisition.identify.coverage import coverage_study

        table = coverage_study(out, n_seeds=args.seeds, n_poses=args.poses, duration_s=args.duration,
                               progress=not args.quiet, first_seed=args.first_seed)
        for (exp, coils), g in table.groupby(["experiment", "coils"], sort=False):
            worst = g.groupby("parameter").covered.mean().min()
            print(f"{exp:9s} ({coils} coils): each parameter's 95 % interval held the truth in >= {worst:.0%} "
                  f"of {args.seeds} rigs")
        print(f"-> {out}")
    else:
        ident = identify_rig(out, args.study_seed, IdentificationSettings(kinematic_poses=args.poses,
                                                                          inertial_duration_s=args.duration),
                             progress=not args.quiet)
        print(f"identified compensator: m = {ident.compensator.mass_kg:.4f} kg, z_s = "
              f"{ident.compensator.z_s_m * 1e3:.3f} mm; tuned gains in {out / 'rig.json'}")
    return 0


def _tune(args: argparse.Namespace) -> int:
    from fingernail.acquisition.identify.rig import IdentificationSettings, identify_compensator, tune
    from fingernail.acquisition.identify.tuning import TuningParams
    from fingernail.acquisition.sim.hardware import study_hardware

    out = Path(args.out)
    hw = study_hardware(args.study_seed)
    settings = IdentificationSettings(kinematic_poses=args.poses, inertial_duration_s=args.duration,
                                      tuning=TuningParams(max_evaluations=args.evaluations),
                                      tracking_sessions=tuple((s, f, "white") for s in args.tracking_subjects
                                                              for f in ("index", "thumb")))
    identified = identify_compensator(out, hw, settings)
    s, gains = tune(out, hw, identified, args.study_seed, settings, progress=not args.quiet)
    for name in ("table_2_2", "tuned"):
        m = s[name]
        print(f"{name:9s}: slowest 2% settling {m['settling_s']:.3f} s, largest overshoot {m['overshoot_pct']:.0f} %, "
              f"Fz phase margin {s['phase_margin_deg'][name]['Fz']:.1f} deg")
    for c, v in s["tracking_force_rms_N"].items():
        print(f"session force-tracking RMS, {c}: {v:.4f} N")
    print(f"tuned gains: {gains.as_dict()} -> {out}")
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
    s.add_argument("--aoi", nargs="+", metavar="X0 Y0 W H | auto", default=["auto"],
                   help="camera area of interest: four integers, or auto (default) to frame it around the "
                        "finger's reachable motion, as the default study does")
    s.add_argument("--reach-mm", type=float, default=6.0,
                   help="with --aoi auto: how far the finger may move from where it was placed [mm] (default 6)")
    s.add_argument("--finger-scale", type=float, default=1.0, help="finger size relative to the paper's")
    s.add_argument("--bits", type=int, choices=(8, 16), default=8, help="image bit depth / force codec")
    s.add_argument("--force-fault", action="append", default=[], metavar="TRAJ:TARGET",
                   help="inject a workspace fault at target TARGET (0-based) of trajectory TRAJ (1–27); repeatable")
    s.add_argument("--rig", choices=("maglev", "fixed_sensor"), default="maglev",
                   help="maglev: the flotor under force control (default); fixed_sensor: the subject presses "
                        "to each target on a fixed force sensor")
    s.add_argument("--rest-s", type=float, default=120.0, help="rest after every 9 trajectories [s] (120)")
    s.add_argument("--gap-s", type=float, default=5.0, help="pause between trajectories [s] (5)")
    s.add_argument("--display", action="store_true",
                   help="show the subject's display (fig. 2.4) as a live local web page and open it in the "
                        "default browser; the trajectories then run one by one, paced by --speed")
    s.add_argument("--display-port", type=int, default=0, metavar="PORT",
                   help="with --display: the page's port on 127.0.0.1 (default: any free port)")
    s.add_argument("--speed", type=float, default=1.0,
                   help="with --display: session seconds per wall-clock second (1: real time)")
    s.add_argument("--no-browser", action="store_true", help="with --display: print the page's address only")
    s.add_argument("--design", choices=STRATEGIES, default="full",
                   help="full: every grid point; random, spread, d_optimal or committee: an adaptive session that records "
                        "--fraction of each trajectory's points, each block's targets chosen from what "
                        "was recorded so far (committee: refits a bootstrap committee of EigenNails on the recorded images)")
    s.add_argument("--fraction", type=float, default=0.5,
                   help="with --design other than full: the share of the grid recorded (0.5)")
    s.add_argument("--block", type=int, choices=BLOCK_SIZES, default=9,
                   help="with --design other than full: trajectories recorded before the next targets are chosen "
                        "(9: in the rests)")
    s.add_argument("--overwrite", action="store_true", help="replace an existing session")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_session)

    c = sub.add_parser("characterize", help="characterise the force controller",
                       description="Step responses, rotating-shear tracking and 0.1–100 Hz sweeps of the PIVF "
                                   "controller with Table 2.2's gains on the simulated rig; writes Parquet + PNG.")
    c.add_argument("--out", default="results/controller", help="output directory")
    c.add_argument("--seed", type=int, default=0, help="seed of the rig's hardware errors and noise")
    c.set_defaults(func=_characterize)

    i = sub.add_parser("identify", help="identify the rig (static kinematic, inertial) on its simulated hardware",
                       description="System identification of the study's rig (§2.4.3, appendix A.2). kinematic: "
                                   "the tape's corners in views at many poses and the 15-parameter Gauss-Newton "
                                   "(Table A.1); inertial: the 80 s step trajectory and the 10-parameter least "
                                   "squares (Table 2.1, Table A.2); all: both, the gain tuning and rig.json; "
                                   "coverage: both on many rigs, how often each 95 % interval holds the truth.")
    i.add_argument("what", choices=("kinematic", "inertial", "all", "coverage"), help="which identification")
    i.add_argument("--out", required=True, help="output directory (tables, figures, summary.json)")
    i.add_argument("--study-seed", type=int, default=20140801, help="the study whose rig is identified")
    i.add_argument("--seed", type=int, default=0, help="seed of the experiment's noise and poses")
    i.add_argument("--poses", type=int, default=120, help="calibration views (dissertation: 120)")
    i.add_argument("--duration", type=float, default=80.0, help="identification trajectory length [s] (80)")
    i.add_argument("--seeds", type=int, default=20, help="rigs for 'coverage'")
    i.add_argument("--first-seed", type=int, default=0, help="first rig seed for 'coverage'")
    i.add_argument("--quiet", action="store_true", help="no progress bar")
    i.set_defaults(func=_identify)

    t = sub.add_parser("tune", help="tune the PIVF gains on the identified plant",
                       description="Identify the rig, choose PIVF gains by minimising a step-response cost on "
                                   "the identified plant (sessions must track no worse than with Table 2.2), and "
                                   "compare both gain sets on the true rig: steps, margins, session tracking; "
                                   "plus which modelling choice explains Table 2.2's slow steps.")
    t.add_argument("--out", required=True, help="output directory")
    t.add_argument("--study-seed", type=int, default=20140801, help="the study whose rig is tuned")
    t.add_argument("--evaluations", type=int, default=300, help="cost evaluations of the search")
    t.add_argument("--poses", type=int, default=120, help="calibration views of the identification first run")
    t.add_argument("--duration", type=float, default=80.0, help="inertial trajectory length [s]")
    t.add_argument("--tracking-subjects", nargs="+", default=["S01", "S02", "S03", "S04"], metavar="SUBJECT",
                   help="subjects whose index and thumb sessions compare the controllers' tracking")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_tune)
    return p


def main(argv: list[str] | None = None) -> int:
    from fingernail.io.errors import DataError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (FileExistsError, ValueError, DataError) as exc:
        print(f"fingernail-rig: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
