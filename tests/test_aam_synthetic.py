"""A small synthetic finger for the AAM tests (independent of the acquisition simulator):
a U-shaped finger with a shaded, patterned skin and an elliptical nail whose position and
tone vary, drawn analytically with anti-aliased edges at any similarity pose.
Also the landmark-vs-truth error used by the accuracy tests."""

from __future__ import annotations

import numpy as np

from fingernail.landmarks.contours import smooth_landmarks
from fingernail.registration.error import landmark_error_vs_truth


def local_to_image(u, v, pose):
    tx, ty, th, s = pose
    c, sn = np.cos(th), np.sin(th)
    return tx + s * (c * u - sn * v), ty + s * (sn * u + c * v)


def render_finger(h, w, pose, R=25.0, nail=(0.0, 0.0), tone=0.0, rng=None, noise=1.0):
    """Image ``(h, w, 3)`` uint8 and the true dense contours (finger open, nail closed).

    ``pose = (tx, ty, theta, scale)`` of the fingertip circle centre; at theta = 0 the
    finger points up (−y). ``nail = (du, dv)`` shifts the nail (the shape change);
    ``tone`` changes the nail's colour gradient (the texture change).
    """
    tx, ty, th, s = pose
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    c, sn = np.cos(th), np.sin(th)
    dx, dy = (xx - tx) / s, (yy - ty) / s
    u = c * dx + sn * dy
    v = -sn * dx + c * dy
    d_f = np.where(v >= 0, np.abs(u) - R, np.hypot(u, v) - R)
    f = 1.0 / (1.0 + np.exp(np.clip(d_f * s / 0.6, -50, 50)))
    nu, nv = nail[0], 0.15 * R + nail[1]
    a, b = 0.6 * R, 0.7 * R
    rho = np.hypot((u - nu) / a, (v - nv) / b)
    d_n = (rho - 1.0) * min(a, b)
    nmask = 1.0 / (1.0 + np.exp(np.clip(d_n * s / 0.6, -50, 50)))
    shade = 0.7 + 0.3 * np.cos(np.clip(u / R, -1, 1) * np.pi / 2)
    pattern = 1.0 + 0.06 * np.sin(u / 3.0 + v / 5.0) + 0.04 * np.cos(v / 2.5)
    skin = np.array([205.0, 150.0, 130.0])[None, None] * (shade * pattern)[..., None]
    grad = np.clip((v - nv) / b, -1, 1)
    nail_col = np.array([225.0, 160.0, 165.0])[None, None] * (
        (1.0 + 0.12 * tone * grad) * (0.9 + 0.1 * np.cos(rho * 2.0)) * shade)[..., None]
    bg = np.array([30.0, 35.0, 40.0])[None, None]
    img = bg * (1 - f[..., None]) + f[..., None] * (skin * (1 - nmask[..., None])
                                                    + nail_col * nmask[..., None])
    if rng is not None and noise > 0:
        img = img + rng.normal(0, noise, img.shape)
    img = np.clip(np.round(img), 0, 255).astype(np.uint8)
    # dense truth
    side = np.linspace(3.5 * R, 0.0, 120)
    arc = np.linspace(0.0, -np.pi, 200)[1:-1]
    fu = np.concatenate([np.full(120, R), R * np.cos(arc), np.full(120, -R)])
    fv = np.concatenate([side, R * np.sin(arc), side[::-1]])
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    finger = np.column_stack(local_to_image(fu, fv, pose))
    nailc = np.column_stack(local_to_image(nu + a * np.cos(t), nv + b * np.sin(t), pose))
    return img, finger, nailc


def clicks_from(finger, nail, rng=None, n_f=24, n_n=16, sd=0.0):
    """Sparse 'clicks' along the dense contours (optionally jittered)."""
    fi = np.linspace(0, len(finger) - 1, n_f).round().astype(int)
    ni = np.linspace(0, len(nail), n_n, endpoint=False).round().astype(int)
    f, n = finger[fi].copy(), nail[ni].copy()
    if rng is not None and sd > 0:
        f += rng.normal(0, sd, f.shape)
        n += rng.normal(0, sd, n.shape)
    return f, n


def landmark_rms(landmarks, n_finger, finger, nail):
    """RMS distance: finger landmarks to the finger contour, nail landmarks to the nail."""
    return float(landmark_error_vs_truth(np.asarray(landmarks)[None], n_finger, [finger], [nail])[0])


def training_set(n=8, h=150, w=130, seed=0, R=22.0):
    """Images and smoothed 75-point landmarks with varied nail position/tone and pose."""
    rng = np.random.default_rng(seed)
    imgs, lms, truths = [], [], []
    for i in range(n):
        pose = (w / 2 + rng.uniform(-4, 4), 0.32 * h + rng.uniform(-4, 4),
                rng.uniform(-0.08, 0.08), rng.uniform(0.95, 1.05))
        nl = (rng.uniform(-2.5, 2.5), rng.uniform(-2.5, 2.5))
        img, f, nc = render_finger(h, w, pose, R, nl, rng.uniform(-1, 1), rng)
        imgs.append(img)
        lms.append(smooth_landmarks(*clicks_from(f, nc), points="75"))
        truths.append((f, nc))
    return imgs, lms, truths


def test_rendered_truth_lies_on_the_drawn_edges():
    img, f, nc = render_finger(150, 130, (65, 50, 0.0, 1.0))
    g = img.astype(float).mean(axis=2)
    # just outside the finger side is background, just inside is skin
    x_side, y = int(round(f[10, 0])), int(round(f[10, 1]))
    assert g[y, x_side + 3] < 60 < g[y, x_side - 3]
    # the rendered nail is brighter in red than the surrounding skin border
    assert img[int(nc[:, 1].mean()), int(nc[:, 0].mean()), 0] > 150
