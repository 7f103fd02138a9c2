"""What a run follows: the plan's torques checked and interpolated in time (the feedforward), the
joint reference and the PD law of the feedback, and the planned pose on the step grid; the
piecewise polynomials in time that tabulate them (a uniform grid by one matrix product)."""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ..design import Design
from ..errors import InputError
from ..trajectory import Trajectory
from .settings import ACTUATED, Interpolation

__all__ = [
    "Interpolant",
    "Hermite",
    "checked_torques",
    "torque_interpolant",
    "joint_reference",
    "parse_feedback",
    "feedback_torques",
]

# power coefficients (rows: s^0..s^5) of the quintic Hermite basis on s in [0, 1], for the data
# [y0, h y0', h^2 y0'', y1, h y1', h^2 y1'']
_QUINTIC = np.array(
    [
        [1, 0, 0, 0, 0, 0],
        [0, 1, 0, 0, 0, 0],
        [0, 0, 0.5, 0, 0, 0],
        [-10, -6, -1.5, 10, -4, 0.5],
        [15, 8, 1.5, -15, 7, -1],
        [-6, -3, -0.5, 6, -3, 0.5],
    ]
)


class Interpolant(Protocol):
    """Samples of time interpolated: ``f(t)``, shape t.shape + (k,), and ``f.grid(start, step, count)``
    at t_j = start + j step, shape (count, k); t clipped to the samples."""

    def __call__(self, t: np.ndarray) -> np.ndarray: ...

    def grid(self, start: float, step: float, count: int) -> np.ndarray:
        """The values at t_j = start + j step (s), j = 0..count-1, shape (count, k)."""
        ...


class _Piecewise:
    """A piecewise polynomial of time in the local coordinate of each interval, s = (t - t_i) / h_i
    in [0, 1] on [t_i, t_(i+1)], h_i = t_(i+1) - t_i.

    ``c`` (P, N-1, k) holds the coefficient of s^p on interval i of column j in ``c[p, i, j]``, one
    contiguous plane a power (its rows gathered by a query). ``f(t, nu)`` is the nu-th derivative at
    times t, shape t.shape + (k,); t is clipped to the knots. :meth:`grid` evaluates a uniform grid.
    """

    def __init__(self, time, c):
        self.t = np.asarray(time, dtype=float)
        self.h = np.diff(self.t)
        self.c = c

    def __call__(self, t, nu: int = 0):
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.h) - 1)
        s = ((t - self.t[k]) / self.h[k])[..., None]
        out = np.zeros(t.shape + self.c.shape[2:])
        for p in range(len(self.c) - 1, nu - 1, -1):  # Horner on the nu-th derivative, in place
            term = self.c[p].take(k, axis=0)
            f = math.factorial(p) / math.factorial(p - nu)
            if f != 1.0:
                term *= f
            out *= s
            out += term
        if nu:
            out /= self.h[k][..., None] ** nu
        return out

    def grid(self, start: float, step: float, count: int):
        """The values at t_j = start + j step, j = 0..count-1, shape (count, k), t clipped to the knots.

        Where the knots are uniform and ``step`` divides their spacing into m steps (to 1e-9 step),
        with ``start`` = t_0 + a step, 0 <= a < 1, grid point j lies in interval j // m at
        s = (j mod m + a) / m: one matrix product of the m rows of powers of s with the coefficients,
        no search and no gather (the values of ``self(start + step * arange(count))`` to rounding;
        measured: half the time of that call for 7501 points of 6 columns). Otherwise it is that call.
        """
        t, pieces = self.t, len(self.h)
        m = round(float(t[-1] - t[0]) / (pieces * step))
        a = (start - t[0]) / step
        if (
            m < 1
            or not 0 <= a < 1
            or np.max(np.abs(t - (t[0] + m * step * np.arange(pieces + 1)))) > 1e-9 * step
        ):
            return self(start + step * np.arange(count))
        used = min(pieces, -(-count // m))  # the intervals the grid reaches
        inner = used * m  # its points in them; any after the last knot are clipped to it
        powers = ((np.arange(m) + a) / m)[:, None] ** np.arange(len(self.c))  # (m, P)
        body = (powers @ self.c[:, :used].reshape(len(self.c), -1)).reshape(m, used, -1).transpose(1, 0, 2)
        if count <= inner:
            return body.reshape(inner, -1)[:count]
        out = np.empty((count, body.shape[2]))
        out[:inner].reshape(body.shape)[...] = body
        out[inner:] = self(start + step * np.arange(inner, count))
        return out


class Hermite(_Piecewise):
    """C2 piecewise quintic through values, first and second derivatives (each shape (N, k)).

    (scipy's ``BPoly.from_derivatives`` gives the same curve but builds it in a Python loop over the
    intervals, 0.15 s for 1500 samples.)
    """

    def __init__(self, time, y, yd, ydd):
        t = np.asarray(time, dtype=float)
        h = np.diff(t)[:, None]
        y, yd, ydd = (np.asarray(v, dtype=float) for v in (y, yd, ydd))
        data = np.stack([y[:-1], h * yd[:-1], h * h * ydd[:-1], y[1:], h * yd[1:], h * h * ydd[1:]])
        # one matrix product (measured: 0.02 ms for 1500 intervals of 6 columns; a product batched
        # over the intervals 0.4 ms)
        super().__init__(t, (_QUINTIC @ data.reshape(6, -1)).reshape(data.shape))


def _cubic_spline(time, y) -> _Piecewise:
    """scipy's ``CubicSpline(time, y, axis=0)`` (not-a-knot) as a :class:`_Piecewise`, shape (N, k).

    The same tridiagonal system for the knot slopes, solved by the same banded solver, and the same
    coefficients, without the object's input checks and its PPoly (measured for 1500 samples of 3
    columns: 0.2 ms, the object 0.3-0.9 ms); fewer than 4 samples take scipy's own special cases.
    """
    from scipy.linalg import solve_banded

    x, y = np.asarray(time, dtype=float), np.asarray(y, dtype=float)
    n = len(x)
    if n < 4:
        from scipy.interpolate import CubicSpline

        c = CubicSpline(x, y, axis=0).c
    else:
        dx = np.diff(x)
        dxr = dx[:, None]
        slope = np.diff(y, axis=0) / dxr
        A = np.zeros((3, n))  # banded: upper, diagonal, lower
        b = np.empty_like(y)
        A[1, 1:-1] = 2 * (dx[:-1] + dx[1:])
        A[0, 2:] = dx[:-1]
        A[-1, :-2] = dx[1:]
        b[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
        d = x[2] - x[0]  # not-a-knot at both ends
        A[1, 0], A[0, 1] = dx[1], d
        b[0] = ((dxr[0] + 2 * d) * dxr[1] * slope[0] + dxr[0] ** 2 * slope[1]) / d
        d = x[-1] - x[-3]
        A[1, -1], A[-1, -2] = dx[-2], d
        b[-1] = (dxr[-1] ** 2 * slope[-2] + (2 * d + dxr[-1]) * dxr[-2] * slope[-1]) / d
        v = solve_banded((1, 1), A, b, overwrite_ab=True, overwrite_b=True, check_finite=False)
        t = (v[:-1] + v[1:] - 2 * slope) / dxr
        c = np.stack([t / dxr, (slope - v[:-1]) / dxr - t, v[:-1], y[:-1]])  # scipy's, in powers of t - t_i
    h = np.diff(x)[:, None]
    return _Piecewise(x, np.stack([c[3], c[2] * h, c[1] * h * h, c[0] * h * h * h]))


class _Linear:
    """Linear interpolation of samples ``y`` (N, k) at times ``time`` (N,): ``f(t)`` shape t.shape + (k,),
    t clipped to the samples; :meth:`grid` as :meth:`_Piecewise.grid`."""

    def __init__(self, time, y):
        self.t, self.y = np.asarray(time, dtype=float), np.asarray(y, dtype=float)

    def __call__(self, t):
        t = np.clip(t, self.t[0], self.t[-1])
        return np.stack([np.interp(t, self.t, self.y[:, i]) for i in range(self.y.shape[1])], axis=-1)

    def grid(self, start: float, step: float, count: int):
        """The values at t_j = start + j step (s), j = 0..count-1, shape (count, k)."""
        return self(start + step * np.arange(count))


def checked_torques(trajectory: Trajectory, tau, torque_limit: float | None):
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
            f"planned torque is infinite at sample {k} (t = {tr.time[k]:.6g} s), where the motion meets a "
            "singularity it cannot cross; give a torque limit to simulate it anyway"
        )
    return tau, torque_limit


def torque_interpolant(time: np.ndarray, tau: np.ndarray, interpolation: Interpolation) -> Interpolant:
    """``tau_of``: the planned torque (N m), ``tau_of(t)`` at times t, shape t.shape + (3,), and
    ``tau_of.grid(start, step, count)`` on a uniform grid, shape (count, 3); t clipped to the samples.

    ``time`` (N,) and ``tau`` (N, 3) are the plan's samples, interpolated as ``interpolation`` says:
    the not-a-knot cubic spline (:func:`_cubic_spline`) or linearly.
    """
    if interpolation is Interpolation.CUBIC:
        return _cubic_spline(time, tau)
    return _Linear(time, tau)


def joint_reference(design: Design, trajectory: Trajectory, q_ref, qd_ref, qdd_ref):
    """The plan's actuated motion ``(q, qd, qdd)``, each shape (N, 3), q unwrapped (continuous angles).

    From the package's kinematics along the trajectory unless all three are given.
    """
    if q_ref is None or qd_ref is None or qdd_ref is None:
        from ..kinematics import joint_motion

        tr = trajectory
        jm = joint_motion(design, tr.x, tr.xd, tr.xdd)
        q_ref, qd_ref, qdd_ref = jm.q, jm.qd, jm.qdd
    q_ref = np.asarray(q_ref, dtype=float)
    if not np.all(np.abs(np.diff(q_ref, axis=0)) < math.pi):  # np.unwrap changes only a step of pi or more
        q_ref = np.unwrap(q_ref, axis=0)
    return q_ref, np.asarray(qd_ref, dtype=float), np.asarray(qdd_ref, dtype=float)


def parse_feedback(feedback):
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


def feedback_torques(table, qr, qdr, fb, qpos, qvel):
    """Feedforward plus PD on the actuated joints (no clipping); rows of table, qr, qdr, qpos, qvel."""
    if fb is None:
        return table
    kp, kd = fb
    act = np.array(ACTUATED)
    return table + kp * (qr - qpos[..., act]) + kd * (qdr - qvel[..., act])
