"""The path of a time-optimal plan and its dynamic coefficients (:mod:`.time_optimal`'s (T1)).

A polyline of the task point in its arc length s, and along it, from the robot's general model,
Q = Q_A s_dd + Q_B s_d^2 + Q_C and tau = (N_A s_dd + N_B s_d^2 + N_C) / D + friction with
D = det Phi_p and N the smooth numerators (D Q_a - Phi_a^T adj(Phi_p)^T Q_p): finite through a
Type 2 singularity, where D has its zero. The crossings are D's sign changes along the path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..robots.model import adjugate, det

__all__ = ["PolylinePath", "PathDynamics", "path_dynamics", "type2_crossings"]


# --- the path --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PolylinePath:
    """A polyline of the task point, parametrised by its arc length s (m).

    Attributes
    ----------
    points : ndarray, shape (K, d)
        Its vertices (m; rad for a 3-DOF robot's angle).
    """

    points: np.ndarray

    def __post_init__(self):
        p = np.asarray(self.points, dtype=float)
        if p.ndim != 2 or len(p) < 2:
            raise InputError(f"the path must be 2 or more points (K, d), got shape {p.shape}")
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        if (seg <= 0).any():
            raise InputError(f"path point {int(np.argmin(seg)) + 1} repeats the point before it")
        object.__setattr__(self, "points", p)

    @property
    def knots(self) -> np.ndarray:
        """s at each vertex (K,), m."""
        return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))])

    @property
    def length(self) -> float:
        """The polyline's arc length (m)."""
        return float(self.knots[-1])

    def evaluate(self, s):
        """(x, x_s, x_ss), each (N, d), at arc lengths s (N,); x_ss = 0 on a segment."""
        s = np.asarray(s, dtype=float)
        k = self.knots
        i = np.clip(np.searchsorted(k, s, side="right") - 1, 0, len(k) - 2)
        direction = np.diff(self.points, axis=0) / np.diff(k)[:, None]
        x_s = direction[i]
        x = self.points[i] + (s - k[i])[:, None] * x_s
        return x, x_s, np.zeros_like(x)


# --- the path coefficients -------------------------------------------------------------------------
@dataclass(frozen=True)
class PathDynamics:
    """The path coefficients of (T1) at N path samples (module docstring).

    Attributes
    ----------
    s : ndarray, shape (N,)
        Arc length, m.
    N_A, N_B, N_C : ndarray, shape (N, d)
        Numerators of tau's coefficients of s_dd, s_d^2 and 1 (N m times D's unit).
    D : ndarray, shape (N,)
        det Phi_p.
    q_as : ndarray, shape (N, d)
        d q_a / ds (rad/m).
    Q_A, Q_B, Q_C : ndarray, shape (N, n)
        Q's coefficients (Q = Q_A s_dd + Q_B s_d^2 + Q_C).
    Phi_q : ndarray, shape (N, m, n)
        The closure Jacobian.
    """

    s: np.ndarray
    N_A: np.ndarray
    N_B: np.ndarray
    N_C: np.ndarray
    D: np.ndarray
    q_as: np.ndarray
    Q_A: np.ndarray
    Q_B: np.ndarray
    Q_C: np.ndarray
    Phi_q: np.ndarray


def path_dynamics(robot, path: PolylinePath, s, *, working: str | None = None) -> PathDynamics:
    """Q's and tau's path coefficients (T1) at arc lengths s (N,) of ``path``, from the robot's model."""
    m, tree = robot.model, robot.model.tree
    s = np.asarray(s, dtype=float)
    x, x_s, x_ss = path.evaluate(s)
    kin = m.kinematics(m.inverse_geometry(x, working=working))
    lu = m.factor(kin)
    q_s = m.joint_rates(kin, x_s, lu)
    q_ss = m.joint_accelerations(kin, q_s, x_ss, lu)
    zero = np.zeros_like(q_s)
    Q_C = m.generalized_forces(kin, zero, zero)
    Q_A = m.generalized_forces(kin, zero, q_s) - Q_C
    Q_B = m.generalized_forces(kin, q_s, q_ss) - Q_C
    Pp = kin.Phi_q[:, :, tree.passive]
    Pa = kin.Phi_q[:, :, tree.actuated]
    D = det(Pp)
    adjT = np.swapaxes(adjugate(Pp), 1, 2)  # adj(Phi_p)^T = adj(Phi_p^T)

    def numerator(Q):
        return D[:, None] * Q[:, tree.actuated] - np.einsum(
            "nia,ni->na", Pa, np.einsum("nij,nj->ni", adjT, Q[:, tree.passive])
        )

    return PathDynamics(
        s, numerator(Q_A), numerator(Q_B), numerator(Q_C), D, q_s[:, tree.actuated], Q_A, Q_B, Q_C, kin.Phi_q
    )


def type2_crossings(robot, path, *, working, samples=2001):
    """Arc lengths (k,) where D = det Phi_p changes sign along the path (bisection to 1e-14 L)."""
    s = np.linspace(0.0, path.length, samples)
    D = path_dynamics(robot, path, s, working=working).D
    out = []
    for i in np.nonzero(np.sign(D[:-1]) * np.sign(D[1:]) < 0)[0]:
        lo, hi, dlo = s[i], s[i + 1], D[i]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            dm = path_dynamics(robot, path, [mid], working=working).D[0]
            if np.sign(dm) == np.sign(dlo):
                lo, dlo = mid, dm
            else:
                hi = mid
            if hi - lo < 1e-14 * path.length:
                break
        out.append(0.5 * (lo + hi))
    return np.array(out)
