"""Finger–plate contact: lumped stiffness/damping pad with static friction and slip (§2.4.4, §2.5.1).

Geometry (world frame, batch axis ``B``): the plate is the plane through the contact point
``c`` with unit normal ``n`` pointing into the finger; the finger pad at rest touches the
plane at its anchor ``a`` (moved by the subject). Compression ``d = (c − a)·n``.

- Normal: ``F_n = k(d)·d + b_f·v_n`` with ``k(d) = k_f·(1 + d/d_stiff)`` (the pad stiffens
  with compression; ``k_f`` = 2000 N/m and ``b_f`` = 5 N·s/m are §2.4.4's first
  approximation at small compression), ``F_n ≥ 0`` (no adhesion), zero when ``d ≤ 0``.
- Tangential: the pad point stuck to the plate is displaced ``δ_t`` from the anchor; the
  force is ``k_t·δ_t + b_t·v_t`` while ``|F_t| ≤ μ_s·F_n`` (stick). Beyond that the pad slips
  and the tangential force drops to ``μ_k·F_n`` (kinetic friction); the stuck point is
  dragged along so the elastic force stays at that level. It sticks again once the trial
  force falls below ``μ_k·F_n``. A slip leaves the controller's shear demand unmet: the
  integrator winds up and the flotor runs out of the workspace (§2.5.1).

All forces returned are those *of the plate on the finger*; the flotor feels the opposite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactParams:
    """Pad and friction parameters of one finger (SI units)."""

    k_f: float = 2000.0        # N/m, §2.4.4
    b_f: float = 5.0           # N·s/m, §2.4.4
    d_stiff_m: float = 1.5e-3  # compression at which the stiffness has doubled
    k_t: float = 2000.0        # N/m tangential (same lumped model, §2.4.4)
    b_t: float = 5.0           # N·s/m
    mu_s: float = 1.0          # true static friction (the grid's μ = 2/3 is conservative, §2.5.1)
    mu_k: float = 0.7          # kinetic friction


def contact_arrays(params: list[ContactParams]) -> dict[str, np.ndarray]:
    """Per-lane parameter arrays ``(B,)`` for :func:`contact_force`."""
    return {k: np.array([getattr(p, k) for p in params], float) for k in ContactParams.__dataclass_fields__}


def contact_force(rel: np.ndarray, vc: np.ndarray, frame: np.ndarray,
                  stuck: np.ndarray, slipping: np.ndarray, prm: dict[str, np.ndarray], dt_s: float = 1e-3
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Contact force of the plate on the finger, one tick, for a batch (component-major).

    Parameters
    ----------
    rel
        ``(3, B)`` contact point on the plate minus the finger pad anchor.
    vc
        ``(3, B)`` velocity of the plate's contact point relative to the pad anchor.
    frame
        ``(3, 3, B)``: the plate normal (into the finger) and its two tangents, ``[n, t1, t2]``.
    stuck
        ``(2, B)`` elastic shear deflection of the pad (tangent coordinates).
    slipping
        ``(B,)`` slip state from the previous tick.
    prm
        :func:`contact_arrays` output.

    Returns
    -------
    force, stuck, slipping, normal
        Force ``(3, B)`` [N], updated deflection ``(2, B)``, slip state ``(B,)`` and the
        normal force ``(B,)``.
    """
    d = (frame[0] * rel).sum(0)
    pv = (frame * vc).sum(1)                                # (3, B): v_n, v_t1, v_t2
    vn, vt = pv[0], pv[1:]
    touching = d > 0.0
    dpos = np.maximum(d, 0.0)
    stiff = 1.0 + dpos / prm["d_stiff_m"]
    # viscoelastic pad: damping stiffens with the tissue (Hunt–Crossley-like)
    fn = np.maximum((prm["k_f"] * dpos + prm["b_f"] * vn) * stiff, 0.0) * touching
    # the stuck point moves with the plate: integrate the relative tangential velocity
    stuck = (stuck + vt * dt_s) * touching
    trial = (prm["k_t"] * stuck + prm["b_t"] * vt) * touching
    mag2 = trial[0] * trial[0] + trial[1] * trial[1]
    limit_k = prm["mu_k"] * fn
    lim_s = prm["mu_s"] * fn
    slip = touching & ((mag2 > lim_s * lim_s) | (slipping & (mag2 > limit_k * limit_k)))
    if slip.any():
        mag = np.sqrt(mag2)
        scale = np.where(slip, limit_k / np.maximum(mag, 1e-12), 1.0)
        ft = trial * scale
        # during slip the elastic deflection is what carries the kinetic force
        stuck = np.where(slip, (ft - prm["b_t"] * vt * scale) / prm["k_t"], stuck)
    else:
        ft = trial
    force = (frame * np.concatenate([fn[None], ft])[:, None, :]).sum(0)
    return force, stuck, slip, fn
