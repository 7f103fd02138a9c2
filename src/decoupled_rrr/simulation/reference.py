"""What a run follows: the plan's torques checked and interpolated in time (the feedforward), the
joint reference and the PD law of the feedback, and the planned pose on the step grid."""

from __future__ import annotations

import math

import numpy as np

from ..design import Design
from ..errors import InputError
from ..trajectory import Trajectory
from .settings import ACTUATED, Interpolation

# power coefficients (rows: s^0..s^5) of the quintic Hermite basis on s in [0, 1], for the data
# [y0, h y0', h^2 y0'', y1, h y1', h^2 y1'']
_QUINTIC = np.array([
    [1, 0, 0, 0, 0, 0],
    [0, 1, 0, 0, 0, 0],
    [0, 0, 0.5, 0, 0, 0],
    [-10, -6, -1.5, 10, -4, 0.5],
    [15, 8, 1.5, -15, 7, -1],
    [-6, -3, -0.5, 6, -3, 0.5],
])


class _Hermite:
    """C2 piecewise quintic through values, first and second derivatives (each shape (N, k)).

    ``f(t, nu)`` is the nu-th derivative at times t, shape t.shape + (k,); t is clipped to the
    knots. (scipy's ``BPoly.from_derivatives`` gives the same curve but builds it in a Python loop
    over the intervals, 0.15 s for 1500 samples.)
    """

    def __init__(self, time, y, yd, ydd):
        self.t = np.asarray(time, dtype=float)
        h = np.diff(self.t)[:, None]
        y, yd, ydd = (np.asarray(v, dtype=float) for v in (y, yd, ydd))
        data = np.stack([y[:-1], h * yd[:-1], h * h * ydd[:-1], y[1:], h * yd[1:], h * h * ydd[1:]], axis=1)
        self.c = _QUINTIC @ data  # (N-1, 6, k): one batched product (an einsum is ten times slower)
        self.h = h[:, 0]

    def __call__(self, t, nu: int = 0):
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.h) - 1)
        h = self.h[k]
        s = (t - self.t[k]) / h
        c = self.c[k]
        out = np.zeros(c.shape[:1] + c.shape[2:])
        for p in range(5, nu - 1, -1):  # Horner on the nu-th derivative
            f = math.factorial(p) / math.factorial(p - nu)
            out = out * s[..., None] + f * c[:, p]
        return out / (h[..., None] ** nu)


def _checked_torques(trajectory: Trajectory, tau, torque_limit: float | None):
    """The planned torques as floats, shape (N, 3) (N m), clipped at ``torque_limit``, and the limit.

    Returns ``(tau, torque_limit)`` with ``torque_limit`` a float or None. Raises
    :class:`InputError` for a shape unlike the trajectory's, a NaN, a limit that is not a positive
    number, or an infinite torque (a singularity the plan cannot cross) without a limit.
    """
    tr = trajectory
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (len(tr), 3):
        raise InputError(f"tau has shape {tau.shape}, expected ({len(tr)}, 3) like the trajectory")
    if np.any(np.isnan(tau)):
        raise InputError(f"planned torque is NaN at sample {int(np.argwhere(np.isnan(tau))[0, 0])}")
    if torque_limit is not None:
        torque_limit = float(torque_limit)
        if not (torque_limit > 0 and math.isfinite(torque_limit)):
            raise InputError(f"torque limit must be a positive number (N m), got {torque_limit}")
        tau = np.clip(tau, -torque_limit, torque_limit)
    elif not np.all(np.isfinite(tau)):
        k = int(np.argwhere(~np.isfinite(tau))[0, 0])
        raise InputError(
            f"planned torque is infinite at sample {k} (t = {tr.time[k]:.6g} s), where the motion meets a singularity "
            "it cannot cross; give a torque limit to simulate it anyway"
        )
    return tau, torque_limit


def _torque_interpolant(time, tau, interpolation: Interpolation):
    """``tau_of(t)``: the planned torque (N m) at times t, shape t.shape + (3,), t clipped to the samples.

    ``time`` (N,) and ``tau`` (N, 3) are the plan's samples, interpolated as ``interpolation`` says.
    """
    from scipy.interpolate import CubicSpline

    t0, t1 = float(time[0]), float(time[-1])
    if interpolation is Interpolation.CUBIC:
        spline = CubicSpline(time, tau, axis=0)
    else:
        def spline(t):
            return np.stack([np.interp(t, time, tau[:, i]) for i in range(3)], axis=-1)

    def tau_of(t):
        return spline(np.clip(t, t0, t1))

    return tau_of


def _joint_motion(design: Design, trajectory: Trajectory, q_ref, qd_ref, qdd_ref):
    """The plan's actuated motion ``(q, qd, qdd)``, each shape (N, 3), q unwrapped (continuous angles).

    From the package's kinematics along the trajectory unless all three are given.
    """
    if q_ref is None or qd_ref is None or qdd_ref is None:
        from ..kinematics import joint_motion

        tr = trajectory
        jm = joint_motion(design, tr.x, tr.xd, tr.xdd)
        q_ref, qd_ref, qdd_ref = jm.q, jm.qd, jm.qdd
    q_ref = np.unwrap(np.asarray(q_ref, dtype=float), axis=0)
    return q_ref, np.asarray(qd_ref, dtype=float), np.asarray(qdd_ref, dtype=float)


def _planned_pose(trajectory: Trajectory, time):
    """The planned phi (rad), shape (M,), and C (m), shape (M, 2), at the times ``time`` (M,)."""
    tr = trajectory
    pose = _Hermite(tr.time, tr.x, tr.xd, tr.xdd)(time)  # the three coordinates at once
    return pose[:, 2], pose[:, :2]


def _parse_feedback(feedback):
    """``(kp, kd)`` as floats, both finite and >= 0, or None; raises :class:`InputError` otherwise."""
    if feedback is None:
        return None
    try:
        kp, kd = (float(v) for v in feedback)
    except (TypeError, ValueError):
        raise InputError(f"feedback must be a pair (kp, kd) of numbers, got {feedback!r}") from None
    if not (math.isfinite(kp) and math.isfinite(kd)) or kp < 0 or kd < 0:
        raise InputError(f"feedback gains must be finite and >= 0, got kp={kp}, kd={kd}")
    return kp, kd


def _feedback(table, qr, qdr, fb, qpos, qvel):
    """Feedforward plus PD on the actuated joints (no clipping); rows of table, qr, qdr, qpos, qvel."""
    if fb is None:
        return table
    kp, kd = fb
    act = np.array(ACTUATED)
    return table + kp * (qr - qpos[..., act]) + kd * (qdr - qvel[..., act])
