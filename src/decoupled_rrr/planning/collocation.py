r"""The time-optimal rest-to-rest motion along a segment by direct collocation (CasADi + IPOPT), an
independent check of :mod:`.time_optimal`, in the style of Bordalba, Porta and Ros's
collocation_constrained_systems (IROS 2018).

Formulation
-----------
In time, not in the path coordinate: nodes t_k = k h, h = T / (N - 1), final time T free. The
state at each node is (s_k, v_k) (arc length, m, and its rate), the controls the path acceleration
u_k, the efforts tau_k (d) and the cut forces lam_k (m): the constrained dynamics hold as equalities
at every node, with no division by det Phi_p anywhere (a Type 2 crossing needs no special treatment:
the crossing condition comes out of the equations, as in Bordalba et al.'s DAE formulation),

    Q_A(s_k) u_k + Q_B(s_k) v_k^2 + Q_C(s_k)
        = Phi_q(s_k)^T lam_k + S^T (tau_k - F_v q_as(s_k) v_k - F_c sign(q_as v_k)),

Q = Q_A s_dd + Q_B s_d^2 + Q_C the tree's generalised forces along the path and Phi_q the closure
Jacobian (:func:`.time_optimal.path_dynamics`, tabulated on a fine grid in s and fitted by
Chebyshev polynomials to 1e-9 of their size: CasADi's B-spline interpolant made IPOPT 20 times slower
and less robust), S the actuated joints' selection. Trapezoidal collocation

    s_(k+1) - s_k = h (v_k + v_(k+1)) / 2,  v_(k+1) - v_k = h (u_k + u_(k+1)) / 2,

bounds |tau_j| <= tau_max,j and |q_as,j v| <= qd_max,j at the nodes, rest to rest (s_0 = 0, s_N = L,
v_0 = v_N = 0, v >= 0), objective min T. IPOPT (via ``casadi.nlpsol``) from a smooth-step guess.

``casadi`` is imported on use: ``pip install decoupled-rrr[optimal]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .time_optimal import PolylinePath, actuator_limits, path_dynamics

__all__ = ["CollocationResult", "collocate_time_optimal"]


@dataclass(frozen=True, repr=False)
class CollocationResult:
    """The collocation's solution (:func:`collocate_time_optimal`).

    Attributes
    ----------
    duration : float
        T, s.
    t, s, s_d, s_dd : ndarray, shape (N,)
        Nodes (s), arc length (m), its rate (m/s) and acceleration (m/s^2).
    tau : ndarray, shape (N, d)
        Efforts at the nodes, N m.
    lam : ndarray, shape (N, m)
        Cut forces at the nodes, N.
    success : bool
        IPOPT's verdict. status : str, its return status. iterations : int.
    solve_time : float
        Wall time of the NLP's construction and solution, s.
    """

    duration: float
    t: np.ndarray
    s: np.ndarray
    s_d: np.ndarray
    s_dd: np.ndarray
    tau: np.ndarray
    lam: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time: float

    def __repr__(self) -> str:
        return (
            f"CollocationResult(T = {self.duration:.6g} s, {len(self.t)} nodes, {self.status}, "
            f"{self.solve_time:.2f} s)"
        )


def _chebyshev_fit(grid, data, L, tol=1e-9, max_degree=60):
    """Chebyshev coefficients (degree + 1, width) of the tabulated path coefficients on z = 2 s / L - 1,
    the lowest degree whose fit is within ``tol`` times each column's size."""
    z = 2 * grid / L - 1
    size = np.maximum(np.abs(data).max(0), 1e-6 * np.abs(data).max())  # rounding-level columns: absolute
    for degree in range(8, max_degree + 1, 4):
        c = np.polynomial.chebyshev.chebfit(z, data, degree)
        if (np.abs(np.polynomial.chebyshev.chebval(z, c).T - data) <= tol * size).all():
            return c
    raise InputError(
        f"the path coefficients are not smooth enough for a degree-{max_degree} fit "
        "(a Type 1 singularity on the path?)"
    )


def _casadi():
    try:
        import casadi
    except ImportError:
        raise InputError("the collocation needs casadi: pip install decoupled-rrr[optimal]") from None
    return casadi


def collocate_time_optimal(
    robot,
    points,
    *,
    nodes: int = 100,
    working: str | None = None,
    effort_limit=None,
    speed_limit=None,
    table: int = 2001,
    duration_guess: float = 1.0,
) -> CollocationResult:
    """Minimum-time rest-to-rest motion along the segment ``points`` (2, d) by trapezoidal collocation.

    Parameters
    ----------
    robot : Robot
    points : array_like, shape (2, d)
        The segment's ends (m).
    nodes : int
        Collocation nodes N.
    working : str, optional
        The working mode (default the file's).
    effort_limit, speed_limit : float or array_like (d,), optional
        Override the file's limits (N m, rad/s).
    table : int
        Points of the tabulated path coefficients (fitted by Chebyshev polynomials in s).
    duration_guess : float
        T of the initial guess (s), a smooth step s = L (3 u^2 - 2 u^3).
    """
    ca = _casadi()
    started = time.perf_counter()
    path = PolylinePath(points)
    if len(path.points) != 2:
        raise InputError(f"the collocation takes a segment (2 points), got {len(path.points)} points")
    d, tree = robot.dof, robot.model.tree
    hi, vmax, visc, coul = actuator_limits(robot, effort_limit=effort_limit, speed_limit=speed_limit)
    L = path.length
    grid = np.linspace(0.0, L, table)
    pd = path_dynamics(robot, path, grid, working=working)
    n, m = tree.n, tree.m
    S = np.zeros((d, n))
    S[np.arange(d), tree.actuated] = 1.0
    data = np.concatenate([pd.Q_A, pd.Q_B, pd.Q_C, pd.Phi_q.reshape(table, -1), pd.q_as], axis=1)
    width = data.shape[1]
    coef = _chebyshev_fit(grid, data, L)  # (degree + 1, width)
    z_sym = ca.SX.sym("z")
    T_prev, T_k = ca.SX.ones(1), z_sym  # Chebyshev T_j(z) by the recurrence
    basis = [T_prev, T_k]
    for _ in range(2, len(coef)):
        T_prev, T_k = T_k, 2 * z_sym * T_k - T_prev
        basis.append(T_k)
    row_expr = ca.mtimes(ca.horzcat(*basis[: len(coef)]), ca.DM(coef)).T
    spline_z = ca.Function("path", [z_sym], [row_expr])

    def spline(s_value):
        return spline_z(2 * s_value / L - 1)

    N = nodes
    opti = ca.Opti()
    # scaled unknowns (of order 1): T = T0 T~, s = L s~, v = (L / T0) v~, u = (L / T0^2) u~, tau = tau_s tau~
    T0 = duration_guess
    tau_s = np.where(np.isfinite(hi), hi, 1.0)
    lam_s = max(1.0, float(np.abs(pd.Q_C).max()) / max(float(np.abs(pd.Phi_q).max()), 1e-12))
    Ts, ss, vs, us = opti.variable(), opti.variable(N), opti.variable(N), opti.variable(N)
    taus, lams = opti.variable(d, N), opti.variable(m, N)
    T, s, v, u = T0 * Ts, L * ss, (L / T0) * vs, (L / T0**2) * us
    tau, lam = ca.diag(tau_s) @ taus, lam_s * lams
    h = T / (N - 1)
    opti.minimize(Ts)
    opti.subject_to(opti.bounded(0.01, Ts, 100.0))
    opti.subject_to([ss[0] == 0, ss[N - 1] == 1, vs[0] == 0, vs[N - 1] == 0])
    opti.subject_to(opti.bounded(0, ss, 1))
    opti.subject_to(vs >= 0)
    opti.subject_to((s[1:] - s[:-1] - h * (v[1:] + v[:-1]) / 2) / L == 0)
    opti.subject_to((v[1:] - v[:-1] - h * (u[1:] + u[:-1]) / 2) * (T0 / L) == 0)
    q_scale = max(float(np.abs(pd.Q_C).max()), 1e-12)
    for k in range(N):
        row = spline(s[k])
        QA, QB, QC = row[0:n], row[n : 2 * n], row[2 * n : 3 * n]
        Phi = ca.reshape(row[3 * n : 3 * n + m * n], n, m).T  # row-major (m, n) data
        q_as = row[3 * n + m * n : width]
        friction = visc * q_as * v[k] + coul * ca.tanh(1e3 * q_as * v[k])
        Q = QA * u[k] + QB * v[k] ** 2 + QC
        opti.subject_to((Q - Phi.T @ lam[:, k] - S.T @ (tau[:, k] - friction)) / q_scale == 0)
        for j in range(d):
            if np.isfinite(hi[j]):
                opti.subject_to(opti.bounded(-1, taus[j, k], 1))
            if np.isfinite(vmax[j]):
                opti.subject_to(opti.bounded(-vmax[j], q_as[j] * v[k], vmax[j]))

    # the guess: a smooth step in T, its efforts and cut forces by least squares at each node
    tg = np.linspace(0.0, duration_guess, N)
    w = tg / duration_guess
    sg = L * (3 * w**2 - 2 * w**3)
    vg = L * (6 * w - 6 * w**2) / duration_guess
    ug = L * (6 - 12 * w) / duration_guess**2
    pg = path_dynamics(robot, path, sg, working=working)
    Qg = pg.Q_A * ug[:, None] + pg.Q_B * (vg**2)[:, None] + pg.Q_C
    lam_g, tau_g = np.zeros((N, m)), np.zeros((N, d))
    for k in range(N):
        M = np.concatenate([pg.Phi_q[k].T, S.T], axis=1)
        sol = np.linalg.lstsq(M, Qg[k] + S.T @ (visc * pg.q_as[k] * vg[k]), rcond=None)[0]
        lam_g[k], tau_g[k] = sol[:m], np.clip(sol[m:], -hi, hi)
    for var, val in (
        (Ts, 1.0),
        (ss, sg / L),
        (vs, vg * T0 / L),
        (us, ug * T0**2 / L),
        (taus, (tau_g / tau_s).T),
        (lams, lam_g.T / lam_s),
    ):
        opti.set_initial(var, val)
    opti.solver(
        "ipopt",
        {"print_time": False},
        {
            "print_level": 0,
            "sb": "yes",
            "tol": 1e-9,
            "max_iter": 3000,
            "mu_strategy": "adaptive",
            "acceptable_iter": 0,
        },
    )
    try:
        sol = opti.solve()
        ok = True
    except RuntimeError:
        sol, ok = opti.debug, False
    stats = opti.stats()
    Tv = float(sol.value(T))
    return CollocationResult(
        duration=Tv,
        t=np.linspace(0.0, Tv, N),
        s=np.asarray(sol.value(s)).ravel(),
        s_d=np.asarray(sol.value(v)).ravel(),
        s_dd=np.asarray(sol.value(u)).ravel(),
        tau=np.asarray(sol.value(tau)).reshape(d, N).T,
        lam=np.asarray(sol.value(lam)).reshape(m, N).T,
        success=ok and stats.get("return_status") == "Solve_Succeeded",
        status=str(stats.get("return_status", "")),
        iterations=int(stats.get("iter_count", -1)),
        solve_time=time.perf_counter() - started,
    )
