"""Gallery of synthetic finger images: what the simulated camera shows.

``python -m fingernail.acquisition.sim.gallery --out results/figures/`` writes

- ``sim_gallery.png``: 3 subjects × {index, thumb} × {white, green} at zero force,
  ±Fx 3 N, ±Fy 3 N and pressing 6 N (Fz = −6 N), each followed by a row of green-channel
  differences from zero force (±``--diff-range`` DN, yellow brighter / green darker as in
  figs 2.23–2.24); colour shown after the hemodynamic lag has settled.
- ``sim_frames.png``: two full 1024×768 frames (index/white, thumb/green) showing the
  framing, the dark background and the restraint.
- ``sim_closeups.png``: 400×400 px crops at native resolution (no resampling), subjects ×
  {index, thumb}, white LED, at rest — for judging texture and detail.
- with ``--physiology``, also ``sim_physiology.png``: the mean green of the nail pixels over
  20 s at 30 fps, at rest and settled (no force change), showing the cardiac pulse, heart-rate
  variability and vasomotion (:class:`.perfusion.Physiology`) against the truth signal.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from fingernail.acquisition.sim.camera import CameraParams, render
from fingernail.acquisition.sim.perfusion import Perfusion
from fingernail.acquisition.sim.pose import FingerPose
from fingernail.acquisition.sim.subject import SubjectParams, make_subject
from fingernail.io.atomic import write_figure
from fingernail.io.images import write_image
from fingernail.vocab import FINGERS, LEDS

FORCES = {
    "zero": (0.0, 0.0, 0.0),
    "+Fx 3 N": (3.0, 0.0, 0.0), "−Fx 3 N": (-3.0, 0.0, 0.0),
    "+Fy 3 N": (0.0, 3.0, 0.0), "−Fy 3 N": (0.0, -3.0, 0.0),
    "press 6 N": (0.0, 0.0, -6.0),
}


def _crop(img: np.ndarray, centre: np.ndarray, half: int) -> np.ndarray:
    cx, cy = int(round(centre[0])), int(round(centre[1]))
    pad = np.pad(img, ((half, half), (half, half), (0, 0)))
    return pad[cy:cy + 2 * half, cx:cx + 2 * half]


def make_gallery(out_dir: str | os.PathLike[str], seeds=(11, 12, 13), diff_range: float = 20.0,
                 params: SubjectParams | None = None, glare: bool = True) -> list[Path]:
    """Render the gallery figures into ``out_dir``; return the written paths (``glare``: the
    camera's specular highlights)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LinearSegmentedColormap

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cam = CameraParams(glare=glare)
    cmap = LinearSegmentedColormap.from_list("gy", ["#1a7a1a", "#000000", "#f2e21b"])
    sessions = [(s, f, led) for s in seeds for f in FINGERS for led in LEDS]
    ncol = len(FORCES)
    fig, axes = plt.subplots(2 * len(sessions), ncol, figsize=(1.55 * ncol, 1.55 * 2 * len(sessions)),
                             gridspec_kw=dict(wspace=0.03, hspace=0.03))
    for i, (seed, finger, led) in enumerate(sessions):
        subj = make_subject(seed, finger, params, camera=cam)
        half = int(1.6 * subj.info["finger_half_width_px"])
        imgs = {}
        for name, f in FORCES.items():
            img, truth = render(subj, np.array(f), Perfusion.settled(subj, f), FingerPose(), led,
                                np.random.default_rng(1000 + i), cam)
            imgs[name] = _crop(img, subj.ref_centre_xy, half)
        g0 = imgs["zero"][..., 1].astype(float)
        for j, name in enumerate(FORCES):
            ax, axd = axes[2 * i, j], axes[2 * i + 1, j]
            ax.imshow(imgs[name])
            d = imgs[name][..., 1].astype(float) - g0
            axd.imshow(d, cmap=cmap, vmin=-diff_range, vmax=diff_range)
            for a in (ax, axd):
                a.set_xticks([]); a.set_yticks([])
            if i == 0:
                ax.set_title(name, fontsize=8)
            if j == 0:
                ax.set_ylabel(f"S{seed} {finger}\n{led}", fontsize=7)
                axd.set_ylabel(f"ΔG ±{diff_range:g}", fontsize=7)
    paths = [out / "sim_gallery.png", out / "sim_frames.png", out / "sim_closeups.png"]
    write_figure(paths[0], fig)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    for ax, (finger, led) in zip(axes, (("index", "white"), ("thumb", "green"))):
        subj = make_subject(seeds[0], finger, params, camera=cam)
        img, truth = render(subj, np.zeros(3), Perfusion.initial(subj), FingerPose(), led, np.random.default_rng(5), cam)
        ax.imshow(img)
        ax.set_title(f"S{seeds[0]} {finger} {led}, full 1024×768 frame", fontsize=9)
        ax.set_xticks([]); ax.set_yticks([])
    write_figure(paths[1], fig)

    tiles = []
    for finger in FINGERS:
        row = []
        for seed in seeds:
            subj = make_subject(seed, finger, params, camera=cam)
            img, _ = render(subj, np.zeros(3), Perfusion.initial(subj), FingerPose(), "white", np.random.default_rng(6), cam)
            row.append(_crop(img, subj.ref_centre_xy, 200))
        tiles.append(np.hstack(row))
    write_image(paths[2], np.vstack(tiles))
    return paths


def make_physiology_figure(out_dir: str | os.PathLike[str], seed: int = 11, finger: str = "index",
                           duration_s: float = 20.0, fps: float = 30.0) -> Path:
    """Nail-green trace of a resting subject over ``duration_s`` (heartbeat, vasomotion).

    Renders a 512×384 AOI at paper finger scale every ``1/fps`` s with constant zero force
    (perfusion settled), averages the green channel inside the true nail contour and plots
    it with the truth ``blood_nail`` signal (more blood darkens the green: the trace is
    inverted against it); returns the written path.
    """
    import cv2
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cam = CameraParams(frame_width=512, frame_height=384, finger_scale=1.0)
    subj = make_subject(seed, finger, camera=cam)
    perf = Perfusion.settled(subj, np.zeros(3))
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s * fps))) / fps
    green, blood, mask = np.empty(len(t)), np.empty(len(t)), None
    for i, ti in enumerate(t):
        img, truth = render(subj, np.zeros(3), perf, FingerPose(), "white", rng, cam, t_s=float(ti))
        if mask is None:  # pose is fixed, so the nail region is too
            mask = np.zeros(img.shape[:2], np.uint8)
            cv2.fillPoly(mask, [np.round(truth.nail).astype(np.int32)], 1)
            mask = mask.astype(bool)
        green[i] = img[..., 1][mask].mean()
        blood[i] = truth.flags["blood_nail"]
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.2), gridspec_kw=dict(hspace=0.45))
    hr = subj.physio.heart_rate_hz * 60
    for ax, (a, b) in zip(axes, ((0.0, duration_s), (0.0, min(5.0, duration_s)))):
        sel = (t >= a) & (t <= b)
        ax.plot(t[sel], green[sel], "g-", lw=0.9, label="rendered nail mean G")
        ax.set_xlim(a, b)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("mean G (DN)")
        ax2 = ax.twinx()
        ax2.plot(t[sel], 100 * blood[sel], "k-", lw=0.6, alpha=0.5, label="truth blood_nail")
        ax2.set_ylabel("truth blood_nail (%, more blood ↑)", fontsize=8)
    axes[0].set_title(f"S{seed} {finger}, at rest, {fps:g} fps: nail green over {duration_s:g} s "
                      f"(HR {hr:.0f} bpm, PPG p-p {100 * subj.physio.pulse_ptp:.1f} %)", fontsize=9)
    axes[1].set_title("first 5 s (cardiac pulse; blood absorbs green, so G dips as blood rises)", fontsize=9)
    h1, l1 = axes[0].get_legend_handles_labels()
    axes[0].legend(h1 + [plt.Line2D([], [], color="k", alpha=0.5)], l1 + ["truth blood_nail (right axis)"],
                   fontsize=7, loc="upper right")
    path = out / "sim_physiology.png"
    write_figure(path, fig)
    return path


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/figures/", help="output directory")
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12, 13], help="subject seeds")
    ap.add_argument("--diff-range", type=float, default=20.0, help="± DN of the difference rows")
    ap.add_argument("--physiology", action="store_true",
                    help="also write sim_physiology.png (20 s nail-green trace)")
    ap.add_argument("--colour", choices=["fixed", "spectral"], default="spectral",
                    help="colour model of the finger (config simulation.colour): the tissue optics per LED "
                         "(default) or the fixed RGB palette")
    ap.add_argument("--blanching", choices=["drawn", "contact"], default="contact",
                    help="where the force moves blood (config simulation.blanching): the pad's contact "
                         "mechanics (default) or maps drawn after the dissertation's figures")
    ap.add_argument("--glare", action=argparse.BooleanOptionalAction, default=True,
                    help="specular highlights of the LED box on the nail (config simulation.camera.glare)")
    a = ap.parse_args(argv)
    params = SubjectParams(spectral_colour=a.colour == "spectral", blanching=a.blanching)
    for p in make_gallery(a.out, tuple(a.seeds), a.diff_range, params, glare=a.glare):
        print(p)
    if a.physiology:
        print(make_physiology_figure(a.out, seed=a.seeds[0]))


if __name__ == "__main__":
    main()
