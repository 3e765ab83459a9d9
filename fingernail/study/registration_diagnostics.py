"""Where a registration loses accuracy: its errors by contour region, by force and by texture
region, for one data set (the rule ``diagnose_registration``).

Two kinds of measure. What a lab has: the kernel registration error (eqs 3.8–3.9) of each
image and of each reference pixel, summarised by force level, shear direction and region of
the reference frame. What only a simulation has: each landmark's signed distance from its true
contour (positive outside the nail loop or the finger outline), summarised by contour region,
force level and shear direction. Regions follow the landmarks of §3.4.2: the nail loop starts
at its most distal point, so its first and last landmarks are distal; the finger contour's
middle third is the fingertip.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

LANDMARK_REGIONS = ("finger side", "fingertip", "nail side", "nail distal", "nail proximal")
"""Contour regions of the landmarks, fingers first."""
PIXEL_REGIONS = ("nail: distal", "nail: side", "nail: proximal", "skin: distal", "skin: side", "skin: proximal")
"""Regions of the reference frame: the nail bed inside the nail loop and the skin outside it,
each by its nearest nail landmark's region."""
FZ_EDGES_N = (0.0, 1.0, 2.0, 4.0, np.inf)
"""Bins of the normal force's magnitude |Fz| [N]."""
SHEAR_MIN_N = 0.5
"""Shear directions are binned only above this shear magnitude (the core of Table C.1 below it)."""
SHEAR_DIRECTIONS = ("+x", "+y", "-x", "-y")
"""Quadrants of the shear angle atan2(Fy, Fx), centred on the axes (y distal, x lateral)."""


def landmark_regions(n_finger: int, n_nail: int) -> np.ndarray:
    """The contour region of each landmark (:data:`LANDMARK_REGIONS`), ``(n_finger + n_nail,)``:
    the finger contour's middle third is the fingertip; the nail loop's landmarks within an
    eighth of the loop of its first (most distal) one are distal, those within an eighth of the
    opposite point proximal."""
    out = np.empty(n_finger + n_nail, dtype=object)
    i = np.arange(n_finger)
    out[:n_finger] = np.where(np.abs(i - (n_finger - 1) / 2) <= n_finger / 6, "fingertip", "finger side")
    k = np.arange(n_nail)
    along = np.minimum(k, n_nail - k) / n_nail          # 0 at the distal point, 0.5 opposite it
    out[n_finger:] = np.where(along <= 1 / 8, "nail distal", np.where(along >= 3 / 8, "nail proximal", "nail side"))
    return out


def pixel_regions(mean_shape: np.ndarray, pixels: np.ndarray, n_finger: int) -> np.ndarray:
    """The region of each reference pixel (:data:`PIXEL_REGIONS`): inside the mean nail loop the
    nail bed, outside it the skin, each named by its nearest nail landmark's region."""
    from fingernail.landmarks.contours import point_in_polygon

    shape = np.asarray(mean_shape, np.float64)
    nail = shape[n_finger:]
    px = np.asarray(pixels, np.float64)
    inside = point_in_polygon(px, nail)
    nearest = np.argmin(((px[:, None, :] - nail[None]) ** 2).sum(axis=2), axis=1)
    part = np.array([r.split()[1] for r in landmark_regions(n_finger, len(nail))[n_finger:]])[nearest]
    return np.where(inside, "nail: " + part, "skin: " + part).astype(object)


def force_bins(forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each image's |Fz| bin label (``"2–4 N"``) and shear direction (:data:`SHEAR_DIRECTIONS`;
    ``""`` below :data:`SHEAR_MIN_N`)."""
    f = np.asarray(forces, np.float64)
    fz = np.abs(f[:, 2])
    labels = [f"{lo:g}–{hi:g} N" if np.isfinite(hi) else f"≥ {lo:g} N" for lo, hi in zip(FZ_EDGES_N[:-1],
                                                                                      FZ_EDGES_N[1:])]
    fz_bin = np.asarray(labels, dtype=object)[np.clip(np.searchsorted(FZ_EDGES_N, fz, side="right") - 1, 0,
                                                      len(labels) - 1)]
    angle = np.degrees(np.arctan2(f[:, 1], f[:, 0]))
    quadrant = np.round(angle / 90.0).astype(int) % 4          # 0: +x, 1: +y, 2: -x, 3: -y
    direction = np.asarray(SHEAR_DIRECTIONS, dtype=object)[quadrant]
    direction[np.hypot(f[:, 0], f[:, 1]) < SHEAR_MIN_N] = ""
    return fz_bin, direction


def _rms(x: np.ndarray) -> float:
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def diagnose(forces: np.ndarray, image_kernel: np.ndarray, pixel_kernel: np.ndarray, pixel_region: np.ndarray,
             n_finger: int, n_nail: int, signed_errors: np.ndarray | None = None) -> pd.DataFrame:
    """The diagnostics of one registration as a long table: ``by`` (``contour region``,
    ``|Fz|``, ``shear direction``, ``texture region``), ``group``, ``measure``, ``value``, ``n``.

    Parameters
    ----------
    forces
        ``(n, 3)`` measured forces of the images.
    image_kernel
        ``(n,)`` kernel registration error of each image (NaN without a force neighbour).
    pixel_kernel, pixel_region
        ``(p,)`` kernel error of each reference pixel and its :func:`pixel_regions` region.
    n_finger, n_nail
        Landmark counts.
    signed_errors
        ``(n, n_finger + n_nail)`` signed distances from the true contours (simulated), or None.

    Measures: ``kernel_error`` (RMS over the group's images or pixels); with truth,
    ``landmark_rms_px`` (median over images of their RMS), ``signed_mean_px`` and
    ``signed_rms_px`` (over the group's landmarks; for force groups the distal nail's).
    """
    rows = []

    def add(by: str, group: str, measure: str, value: float, n: int) -> None:
        rows.append({"by": by, "group": group, "measure": measure, "value": float(value), "n": int(n)})

    regions = landmark_regions(n_finger, n_nail)
    fz_bin, direction = force_bins(forces)
    for r in PIXEL_REGIONS:
        m = pixel_region == r
        if m.any():
            add("texture region", r, "kernel_error", _rms(pixel_kernel[m]), int(m.sum()))
    if signed_errors is not None:
        s = np.asarray(signed_errors, np.float64)
        per_image = np.sqrt(np.mean(s ** 2, axis=1))
        for r in LANDMARK_REGIONS:
            m = regions == r
            if m.any():
                add("contour region", r, "signed_mean_px", float(np.mean(s[:, m])), int(m.sum()))
                add("contour region", r, "signed_rms_px", _rms(s[:, m]), int(m.sum()))
    distal = regions == "nail distal"
    for by, labels, order in (("|Fz|", fz_bin, list(dict.fromkeys(sorted(set(fz_bin), key=_fz_order)))),
                              ("shear direction", direction, [d for d in SHEAR_DIRECTIONS if d in set(direction)])):
        for g in order:
            m = labels == g
            add(by, g, "kernel_error", _rms(image_kernel[m]), int(m.sum()))
            if signed_errors is not None:
                add(by, g, "landmark_rms_px", float(np.median(per_image[m])), int(m.sum()))
                add(by, g, "signed_mean_px", float(np.mean(s[m][:, distal])), int(m.sum()))
                add(by, g, "signed_rms_px", _rms(s[m][:, distal]), int(m.sum()))
    return pd.DataFrame(rows, columns=["by", "group", "measure", "value", "n"])


def _fz_order(label: str) -> float:
    return float(label.replace("≥", "").split("–")[0].split()[0])


def figure_diagnostics(table: pd.DataFrame, path: str, title: str) -> None:
    """Four panels: the landmarks' signed error by contour region (simulated); the kernel error
    by texture region, by |Fz| and by shear direction, the oracle's beside it where there is
    one, with (simulated) the distal nail's signed RMS against truth."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fingernail.io.atomic import write_figure

    has_truth = (table["measure"] == "signed_rms_px").any()
    has_oracle = (table["measure"] == "kernel_error_oracle").any()
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))

    def series(by: str, measure: str) -> pd.DataFrame:
        return table[(table["by"] == by) & (table["measure"] == measure)]

    def bars(ax, by: str) -> None:
        sel = series(by, "kernel_error")
        x = np.arange(len(sel))
        w = 0.4 if has_oracle else 0.8
        ax.bar(x - (w / 2 if has_oracle else 0), sel["value"], width=w, color="tab:green", label="this registration")
        if has_oracle:
            ref = series(by, "kernel_error_oracle").set_index("group").reindex(sel["group"])
            ax.bar(x + w / 2, ref["value"], width=w, color="tab:gray", label="oracle (true contours)")
        ax.set_xticks(x, sel["group"], rotation=20, ha="right")
        ax.set_ylabel("kernel registration error (0–255)")
        if has_truth and by != "texture region":
            twin = ax.twinx()
            d = series(by, "signed_rms_px").set_index("group").reindex(sel["group"])
            twin.plot(x, d["value"], "o-", color="tab:blue", label="distal nail vs truth")
            twin.set_ylim(0, max(1.0, float(np.nanmax(d["value"])) * 1.2))
            twin.set_ylabel("distal nail: RMS distance from truth [px]")
            h1, l1 = ax.get_legend_handles_labels()
            h2, l2 = twin.get_legend_handles_labels()
            ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
        else:
            ax.legend(fontsize=8, loc="upper left")

    ax = axes[0, 0]
    if has_truth:
        rms, mean = series("contour region", "signed_rms_px"), series("contour region", "signed_mean_px")
        x = np.arange(len(rms))
        ax.bar(x - 0.2, rms["value"], width=0.4, color="tab:blue", label="RMS")
        ax.bar(x + 0.2, mean["value"], width=0.4, color="tab:orange", label="mean (+ = outside)")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xticks(x, rms["group"], rotation=20, ha="right")
        ax.set_ylabel("distance from the true contour [px]")
        ax.legend(fontsize=8)
        ax.set_title("landmarks against truth, by contour region")
    else:
        ax.text(0.5, 0.5, "no truth (a recorded session):\nthe kernel error is the measure", ha="center",
                va="center", transform=ax.transAxes)
        ax.set_axis_off()
    for ax, by, what in ((axes[0, 1], "texture region", "by region of the reference frame"),
                         (axes[1, 0], "|Fz|", "by normal force |Fz|"),
                         (axes[1, 1], "shear direction", f"by shear direction (shear ≥ {SHEAR_MIN_N:g} N)")):
        bars(ax, by)
        ax.set_title(f"kernel error {what}")
    fig.suptitle(title)
    fig.tight_layout()
    write_figure(path, fig)


def diagnose_registration(textures_path: str, registration_path: str, aam_path: str, out_path: str,
                          figure_path: str, title: str, truth_dir: str | None = None,
                          oracle_textures_path: str | None = None,
                          kernel_width_N: float = 0.25, cutoff_N: float = 0.5) -> pd.DataFrame:
    """Rule diagnose_registration: :func:`diagnose` of a data set's registration from its
    artefacts (its textures and table, the frame's AAM; truth where simulated), written as a
    Parquet table and a figure. With the oracle's textures (in the same frame), the oracle's
    kernel error is given beside it (``kernel_error_oracle``), over the same images."""
    from fingernail.aam import AAM
    from fingernail.io.atomic import write_parquet
    from fingernail.landmarks.table import landmark_points
    from fingernail.registration.error import registration_error, signed_landmark_errors_dir
    from fingernail.registration.textures import load_textures

    tex = load_textures(textures_path)
    model = AAM.load(aam_path)
    frame = model.levels[0].frame
    numbers = np.asarray(tex["image"], np.int64)
    oracle = load_textures(oracle_textures_path) if oracle_textures_path else None
    if oracle is not None:   # the images both kept, in this registration's order
        both = np.isin(numbers, np.asarray(oracle["image"], np.int64))
        numbers = numbers[both]
        tex = {**tex, "textures": np.asarray(tex["textures"])[both], "forces": np.asarray(tex["forces"])[both]}
        rows = pd.Index(np.asarray(oracle["image"], np.int64)).get_indexer(numbers)
        oracle = {**oracle, "textures": np.asarray(oracle["textures"])[rows]}
    forces = np.asarray(tex["forces"], np.float64)

    def kernel(textures: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        full = 65535.0 if textures.dtype == np.uint16 else 255.0
        e = registration_error(np.asarray(textures, np.float32), forces, kernel_width_N=kernel_width_N,
                               cutoff_N=cutoff_N, intensity_max=full)
        n_channels = e.pixel_rms.size // frame.n_pixels
        return e.rms, np.sqrt(np.mean(e.pixel_rms.reshape(n_channels, frame.n_pixels) ** 2, axis=0))

    image_kernel, pixel_kernel = kernel(np.asarray(tex["textures"]))
    region = pixel_regions(frame.shape, frame.pixels, model.n_finger)
    reg = pd.read_parquet(registration_path).set_index("image").loc[numbers].reset_index()
    signed = None
    if truth_dir:
        signed = signed_landmark_errors_dir(numbers, np.stack(landmark_points(reg, "landmarks")), model.n_finger,
                                            truth_dir)
    n_nail = model.n_landmarks - model.n_finger
    table = diagnose(forces, image_kernel, pixel_kernel, region, model.n_finger, n_nail, signed)
    if oracle is not None:
        ref = diagnose(forces, *kernel(np.asarray(oracle["textures"])), region, model.n_finger, n_nail)
        ref = ref[ref["measure"] == "kernel_error"].assign(measure="kernel_error_oracle")
        table = pd.concat([table, ref], ignore_index=True)
    write_parquet(out_path, table)
    figure_diagnostics(table, figure_path, title)
    return table

