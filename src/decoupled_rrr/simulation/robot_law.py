"""The pieces of :mod:`.robot_control`'s computed torque for any robot from its file: the pose estimate from
the actuated encoders (:func:`~decoupled_rrr.simulation.robot_law.estimate_pose`) and the nominal model's
efforts for a commanded acceleration with the crossing condition kept near a Type 2 singularity, along the
reference (:class:`~decoupled_rrr.simulation.robot_law.ReferenceModel`,
:func:`~decoupled_rrr.simulation.robot_law.reference_model`) or at a pose
(:func:`~decoupled_rrr.simulation.robot_law.crossing_effort`). The law is written out in
:mod:`.robot_control`'s docstring."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import SingularityWarning

__all__ = [
    "CROSSING_RATIO_FULL",
    "ESTIMATE_DAMPING",
    "FD_STEP",
    "estimate_pose",
    "ReferenceModel",
    "reference_model",
    "crossing_effort",
]

CROSSING_RATIO_FULL = 0.1
"""Hadamard ratio of Phi_p below which computed torque blends its commanded acceleration into the
one with zero crossing residual (the general model gives the residual below this ratio,
``robots.model.NEAR_RATIO``)."""


@dataclass(frozen=True)
class ReferenceModel:
    """The nominal model along the reference, at K control instants: tau = tau0 + J (a - xdd_ref)
    (IDM is affine in the acceleration), and near a Type 2 singularity the crossing residual
    rho(a) = rho0 + g . (a - xdd_ref).

    Attributes
    ----------
    xdd_ref : ndarray, shape (K, d)
    tau0 : ndarray, shape (K, d)
        IDM(x_ref, xd_ref, xdd_ref).
    J : ndarray, shape (K, d, d)
        d tau / d a.
    ratio : ndarray, shape (K,)
        The Hadamard ratio of Phi_p at x_ref.
    rho0 : ndarray, shape (K,)
        rho(xdd_ref) (NaN where ratio >= NEAR_RATIO).
    g : ndarray, shape (K, d)
        d rho / d a.
    """

    xdd_ref: np.ndarray
    tau0: np.ndarray
    J: np.ndarray
    ratio: np.ndarray
    rho0: np.ndarray
    g: np.ndarray

    def effort(self, k: int, a, *, ratio_full: float = CROSSING_RATIO_FULL) -> np.ndarray:
        """tau (d,) at instant k for the commanded acceleration a (d,), a blended into
        a* = a - rho(a) g / |g|^2 by w = ratio / ratio_full below ratio_full (as :func:`crossing_effort`)."""
        a2 = np.asarray(a, dtype=float)
        r = self.ratio[k]
        if r < ratio_full and np.isfinite(self.rho0[k]):
            g = self.g[k]
            rho = self.rho0[k] + g @ (a2 - self.xdd_ref[k])
            w = r / ratio_full
            a2 = a2 - (1.0 - w) * rho * g / (g @ g)
        return self.tau0[k] + self.J[k] @ (a2 - self.xdd_ref[k])


def reference_model(robot, x_ref, xd_ref, xdd_ref) -> ReferenceModel:
    """:class:`ReferenceModel` of ``robot`` along x_ref, xd_ref, xdd_ref (K, d): one batched call of
    the general model at xdd_ref, xdd_ref + e_1, .., xdd_ref + e_d."""
    K, d = x_ref.shape
    acc = xdd_ref[:, None, :] + np.vstack([np.zeros(d), np.eye(d)])[None]  # (K, d + 1, d)
    rep = lambda v: np.repeat(v[:, None, :], d + 1, axis=1).reshape(-1, d)  # noqa: E731
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        dyn = robot.inverse_dynamics(rep(x_ref), rep(xd_ref), acc.reshape(-1, d), fast=False)
    tau = dyn.tau.reshape(K, d + 1, d)
    rho = dyn.residual.reshape(K, d + 1)
    return ReferenceModel(
        xdd_ref=xdd_ref,
        tau0=tau[:, 0],
        J=np.swapaxes(tau[:, 1:] - tau[:, :1], 1, 2),
        ratio=dyn.type2.reshape(K, d + 1)[:, 0],
        rho0=rho[:, 0],
        g=rho[:, 1:] - rho[:, :1],
    )


ESTIMATE_DAMPING = 0.05
"""Levenberg-Marquardt damping of :func:`estimate_pose`, relative to the rms singular value of
d q_a / d x: a direction whose singular value is below it keeps (mostly) the prediction."""

FD_STEP = 1e-7
"""Step (m, rad) of the finite differences of the inverse geometry in :func:`estimate_pose`."""


def estimate_pose(robot, q_m, prediction, *, damping: float | None = None, sensed=(), x_m=None):
    """x (d,) from the measured actuated joints q_m (d,): one damped (Levenberg-Marquardt)
    Gauss-Newton step on the nominal inverse geometry q_a(x) = q_m from ``prediction`` (d,)::

        x = x_pred + (J^T J + mu^2 I)^-1 J^T (q_m - q_a(x_pred)),   J = d q_a / d x at x_pred,
        mu^2 = damping^2 trace(J^T J) / d

    (J by forward differences of ``FD_STEP``; angle differences wrapped). The branch of the
    direct geometry is the prediction's, by continuity: no assembly mode is chosen, and through a
    Type 2 singularity (where J loses rank along t_s, so that q_m says nothing of x along t_s to
    first order) the estimate keeps the prediction along t_s instead of jumping between the two
    merging solutions. ``damping`` defaults to ``ESTIMATE_DAMPING``.

    With task coordinates measured too (``sensed``, their indices in x, ``x_m`` (len(sensed),) their
    measured values, rad), their rows e_i^T x = x_m,i join the step's least squares (the paper's
    platform sensor on phi: C then comes from all three legs, a three-circle fit, which keeps it
    observable at the five-bar's singularity too, and phi at leg 3's)."""
    d = robot.dof
    X = prediction + np.vstack([np.zeros(d), FD_STEP * np.eye(d)])
    q = robot.model.inverse_geometry(X)[:, robot.model.tree.actuated]
    J = (q[1:] - q[0]).T / FD_STEP  # d q_a / d x (d, d)
    r = np.angle(np.exp(1j * (q_m - q[0])))  # wrapped
    if len(sensed):
        idx = np.asarray(sensed, dtype=int)
        J = np.vstack([J, np.eye(d)[idx]])
        r = np.concatenate([r, np.asarray(x_m, dtype=float) - prediction[idx]])
    JtJ = J.T @ J
    damping = ESTIMATE_DAMPING if damping is None else damping
    mu2 = damping**2 * np.trace(JtJ) / d
    return prediction + np.linalg.solve(JtJ + mu2 * np.eye(d), J.T @ r)


def crossing_effort(robot, x, xd, a, *, ratio_full: float = CROSSING_RATIO_FULL):
    """(tau (d,), a' (d,)): the nominal model's efforts at pose x, rate xd and the commanded
    acceleration a (d,) blended near a Type 2 singularity into the nearest one with zero crossing
    residual (module docstring): a' = w a + (1 - w) a*, a* = a - rho(a) g / |g|^2, w = r / ratio_full
    (r the Hadamard ratio of Phi_p at x), so rho(a') = w rho(a); a' = a where r >= ratio_full.
    IDM and rho are affine in a: one stacked call at a, a + e_1, .., a + e_d gives both."""
    d = robot.dof
    acc = a + np.vstack([np.zeros(d), np.eye(d)])  # a, a + e_1, .., a + e_d
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        dyn = robot.inverse_dynamics(np.tile(x, (d + 1, 1)), np.tile(xd, (d + 1, 1)), acc, fast=False)
        a2 = np.array(a, dtype=float)
        r = float(dyn.type2[0])
        if r < ratio_full and np.isfinite(dyn.residual[0]):
            rho = dyn.residual
            g = rho[1:] - rho[0]
            a_star = a - rho[0] * g / (g @ g)
            w = r / ratio_full
            a2 = w * a + (1.0 - w) * a_star
        J = (dyn.tau[1:] - dyn.tau[0]).T  # d tau / d a (d, d)
        tau = dyn.tau[0] + J @ (a2 - a)
        if not np.all(np.isfinite(tau)):  # on the singularity: its limit at a2
            tau = robot.inverse_dynamics(x, xd, a2, fast=False).tau
    return tau, a2
