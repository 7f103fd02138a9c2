"""The torque's simple pole where a motion meets a Type 2 singularity without the crossing condition.

From Eq. (3), A^T lam = w_p and tau = w_b - B^T lam. Near an instant t_s where det A(t_s) = 0 and
the condition t_s^T w_p = 0 (Eq. 5) fails, lam = adj(A)^T w_p / det A with
det A(t) = (d det A/dt)(t_s) (t - t_s) + O((t - t_s)^2), so

    tau_i(t) = r_i / (t - t_s) + O(1),    r_i = -[B^T adj(A)^T w_p]_i / (d det A/dt)   (N m s),

all evaluated at t_s, with d det A/dt = tr(adj(A) Adot) (Jacobi's formula, Adot of Eq. 7). The
formula holds at either Type 2 singularity, leg 3's (a33 = 0) and the five-bar's (det5 = 0), since
det A = a33 det5 (:func:`pole_coefficients` takes every crossing of a plan). At a rank-1 singular
A, adj(A) = t_s v^T with v^T A = 0, so r is proportional to the residual t_s^T w_p: it vanishes
exactly when the crossing condition holds. |r_i| is the coefficient c of |tau_i| ~ c / |t - t_s|
that a report gives instead of the (sampling-dependent) grid values.
"""

from __future__ import annotations

import math

import numpy as np

from ..design import Design
from ..kinematics import kinematic_matrices, kinematic_matrices_rate
from ..singularities import SINGULAR_SINE
from .summary import PlanSummary

__all__ = ["adjugate", "torque_residues", "pole_coefficients", "torque_line"]


def adjugate(M) -> np.ndarray:
    """adj(M) (the transposed cofactor matrix, adj(M) M = det(M) I), shape (..., 3, 3); defined and
    continuous at a singular M, where the inverse is not."""
    M = np.asarray(M, dtype=float)
    out = np.empty_like(M)
    for i in range(3):
        r = [k for k in range(3) if k != i]
        for j in range(3):
            c = [k for k in range(3) if k != j]
            minor = M[..., r[0], c[0]] * M[..., r[1], c[1]] - M[..., r[0], c[1]] * M[..., r[1], c[0]]
            out[..., j, i] = (-1) ** (i + j) * minor
    return out


def torque_residues(design: Design, x, xd, w_p) -> np.ndarray:
    """Residues r (N m s) of tau at Type 2 singular samples: tau_i ~ r_i / (t - t_s).

    Parameters
    ----------
    design : Design
    x, xd : array_like, shape (..., 3)
        Pose (m, m, rad) and twist (m/s, m/s, rad/s) at the singular instants.
    w_p : array_like, shape (..., 3)
        Eq. (4) there (N, N, N m), e.g. ``InverseDynamics.w_p`` of those samples.

    Returns
    -------
    ndarray, shape (..., 3)
        r_i = -[B^T adj(A)^T w_p]_i / (d det A/dt) (module docstring); 0 where the crossing condition holds,
        and r_3 = 0 on the five-bar's singularity alone (there lam_3 = w_p,3 / a33 is regular: adj(A)'s
        third column is (0, 0, det5)), ``inf`` where d det A/dt = 0 (a motion tangent to the singularity:
        the pole is of higher order).

    Examples
    --------
    >>> from decoupled_rrr.planning import plan_paper, Method
    >>> p = plan_paper(method=Method.POLYNOMIAL, samples=301)
    >>> k = np.searchsorted(p.trajectory.time, p.singular_times)
    >>> r = torque_residues(p.design, p.trajectory.x[k], p.trajectory.xd[k], p.dynamics.w_p[k])
    >>> np.round(np.abs(r), 4)
    array([[0.0313, 0.0647, 0.0433],
           [0.0371, 0.09  , 0.0496]])
    """
    x = np.asarray(x, dtype=float)
    xd = np.asarray(xd, dtype=float)
    A, B = kinematic_matrices(design, x)
    Adot, _ = kinematic_matrices_rate(design, x, xd)
    adj = adjugate(A)
    w_p = np.asarray(w_p, dtype=float)
    rate = np.einsum("...ij,...ji->...", adj, Adot)  # d det A / dt
    num = np.einsum("...ji,...j->...i", B, np.einsum("...ji,...j->...i", adj, w_p))
    # on the five-bar's singularity alone lam_3 = w_p,3 / a33 is regular: [adj(A)^T w_p]_3 = det5 w_p,3 = 0
    u, a33 = A[..., :, :2], A[..., 2, 2]
    norms = np.linalg.norm(u, axis=-1)
    n1, n2, n3 = norms[..., 0], norms[..., 1], norms[..., 2]
    fivebar_only = (np.abs(adj[..., 2, 2]) < SINGULAR_SINE * n1 * n2) & (
        np.abs(a33) >= SINGULAR_SINE * design.R * n3
    )
    num[..., 2] = np.where(fivebar_only, 0.0, num[..., 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = -num / rate[..., None]
    return np.where(np.isfinite(r), r, np.inf)


def pole_coefficients(design: Design, trajectory, dynamics, times) -> np.ndarray:
    """c (N m s) of |tau_i| ~ c / |t - t_s| at Type 2 crossing instants of a sampled motion.

    Parameters
    ----------
    design : Design
    trajectory : Trajectory
        The samples; each instant of ``times`` must be one of its times.
    dynamics : InverseDynamics
        Their torques (inf where a crossing condition fails) and w_p.
    times : array_like, shape (k,)
        The crossing instants t_s (s), leg 3's and the five-bar's alike.

    Returns
    -------
    ndarray, shape (k, 3)
        |r_i| of :func:`torque_residues` where tau is infinite at the instant, 0 where it is finite
        (the crossing condition holds: no pole).
    """
    t = np.asarray(times, dtype=float)
    k = np.searchsorted(trajectory.time, t)
    c = np.zeros((len(k), 3))
    if not len(k):
        return c
    bad = ~np.all(np.isfinite(dynamics.tau[k]), axis=-1)
    if bad.any():
        j = k[bad]
        c[bad] = np.abs(torque_residues(design, trajectory.x[j], trajectory.xd[j], dynamics.w_p[j]))
    return c


def torque_line(summary: PlanSummary) -> str:
    """The torque part of a plan's one-line report, from its summary (``Plan.summary()`` or a plan
    folder's, ``read_plan(folder).summary``): ``peak |tau| = 8.07, 18.4, 12.3 N m``, or for an
    unbounded plan ``tau unbounded: |tau_i| ~ c/|t - t_s|, c = [0.0313, 0.0647, 0.0433] N m s at
    t_s = 0.3988 s, ...`` (a bounded actuator of an unbounded plan keeps its peak).

    Examples
    --------
    >>> from decoupled_rrr.planning import PlanSummary
    >>> torque_line(PlanSummary(peak_tau=[1.5, 2.25, 3.0], unbounded=False))
    'peak |tau| = 1.5, 2.25, 3 N m'
    >>> torque_line(PlanSummary(peak_tau=[math.inf, 2.0, math.inf], unbounded=True, singular_times=[0.4],
    ...                         pole_coefficient_Nms=[[0.03, 0.0, 0.04]]))
    'tau unbounded: |tau_i| ~ c/|t - t_s|, c = [0.03, 0, 0.04] N m s at t_s = 0.4 s; peak |tau2| = 2 N m'
    """
    peaks = [float(v) for v in summary.peak_tau]
    if not summary.unbounded:
        return "peak |tau| = " + ", ".join(f"{v:.4g}" for v in peaks) + " N m"
    poles = summary.pole_coefficient_Nms or []
    crossings = [c.time for c in summary.crossings]  # the rows' instants (leg 3's alone before)
    times = crossings if len(crossings) == len(poles) else summary.singular_times
    rows = [(t, row) for t, row in zip(times, poles, strict=False) if any(c > 0 for c in row)]
    vec = lambda row: f"[{', '.join(f'{c:.3g}' for c in row)}] N m s"  # noqa: E731
    if len(rows) > 3:  # a long motion: the largest c of each actuator over its crossings
        parts = [f"up to {vec(np.max([r for _, r in rows], axis=0))} over {len(rows)} crossings"]
    else:
        parts = [f"{vec(row)} at t_s = {t:.4g} s" for t, row in rows]
    bounded = [f"peak |tau{i + 1}| = {v:.4g} N m" for i, v in enumerate(peaks) if math.isfinite(v)]
    return "; ".join(["tau unbounded: |tau_i| ~ c/|t - t_s|, c = " + ", ".join(parts), *bounded])
