r"""The shortest rest-to-rest time law along a given path, within the actuators' limits, through
Type 2 singularities (``objective = "time"``, issue 23), for any robot from a file.

The problem (time-optimal path parametrisation, TOPP, with a dynamic singularity on the path)
---------------------------------------------------------------------------------------------
The task point follows a given path x(s) (a polyline, s its arc length in m, 0 <= s <= L), at rest
at both ends and at every corner (the direction of xd jumps there). With s_d = ds/dt, s_dd:

    xd = x_s s_d,  xdd = x_s s_dd + x_ss s_d^2,  q_s = K^-1 [0; x_s],  q_ss = K^-1 ([0; x_ss] - gamma(q_s))

(K = [Phi_q; f_q], regular at a Type 2 singularity), so that the tree's generalised forces are

    Q = M qdd + h - g = Q_A(s) s_dd + Q_B(s) s_d^2 + Q_C(s),

Q_A = M q_s, Q_B = M q_ss + h(q, q_s), Q_C = -g. With Phi_p^T lam = Q_p and tau = Q_a - Phi_a^T lam,
tau = N(s) / D(s) with D = det Phi_p and the smooth numerator N = D Q_a - Phi_a^T adj(Phi_p)^T Q_p:

    tau(s) = a(s) s_dd + b(s) s_d^2 + c(s) + F_v q_as(s) s_d + F_c sign(q_as s_d),      (T1)

a = N_A / D, b = N_B / D, c = N_C / D (N_A, N_B, N_C the numerators of Q_A, Q_B, Q_C). At a Type 2
crossing s_k (D(s_k) = 0) a, b, c have a pole; tau is finite only if the crossing condition

    v_s^T Q = alpha s_dd + beta s_d^2 + gamma = 0,  alpha = v_p^T Q_A,p, ... (at s_k)      (T2)

holds (N(s_k) is proportional to it), and tau's value there is l'Hopital's limit dN/ds / D'(s_k).

Discretisation (Verscheure et al., IEEE TAC 2009, in B = s_d^2 and A = s_dd)
------------------------------------------------------------------------------
A grid s_0 < ... < s_n, with every crossing and corner a node; on interval i, A_i is constant and
B(s) = B_i + 2 A_i (s - s_i) (exact kinematics: B_(i+1) = B_i + 2 A_i Delta_i). The interval's
limits are imposed at its start, middle and end, with its own A_i (so a jump of A between intervals
is checked on both sides), in numerator form (rows of (T1) multiplied by D, finite everywhere):

    lo_j D <= N_j(s) + D F_v,j q_as,j sqrt(B(s)) + D F_c,j sign(q_as,j) <= hi_j D   (D > 0; swapped if D < 0),
    |q_as,j(s)| sqrt(B(s)) <= qd_max,j.

At an end s_k of an interval that is a crossing, the rows are (T2) as an equality, and the limit

    tau_j(s_k) = (N_A,j' A + N_B,j' B_k + 2 N_B,j A + N_C,j') / D'(s_k) + friction  within [lo_j, hi_j]  (T3)

(A constant on the interval; D', N' by central differences of the smooth numerators). (T2) on both
intervals that meet at s_k makes A continuous there. The viscous term, sqrt(B), is the only
non-linearity: it is linearised about the previous iterate's B (tangent; 3 to 5 passes until the
duration settles), and the result is checked with the exact term.

Solution: reachability analysis (TOPP-RA, Pham and Pham, IEEE T-RO 2018): a backward pass gives the
controllable sets [B_min,i, B_max,i] (B_n = 0) by two-variable LPs in (A_i, B_i) (vertex
enumeration), then a forward pass from B_0 = 0 takes the largest admissible A_i at each interval;
for constraints linear in (A_i, B_i) this greedy profile is the time-optimal one of the
discretised problem. The duration is T = sum_i 2 Delta_i / (sqrt B_i + sqrt B_(i+1)).

Within the limits everywhere, not only at the nodes
-----------------------------------------------------
The torques are then evaluated exactly (T1, friction exact, the limit T3 at s_k) on a dense grid
(``check_points`` per interval); if a peak exceeds its limit, the limits are tightened by the
excess (a margin) and the law solved again, until the dense check passes (``TimeOptimalPlan.margin``
reports the margin used). A plain time scaling cannot do it here: gravity does not scale, so it would
break (T2) at the crossing.

Examples
--------
>>> from pathlib import Path
>>> from decoupled_rrr.robots import load_robot
>>> robot = load_robot(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
>>> plan = plan_time_optimal(robot, [[0.06, 0.08], [0.06, 0.02]], intervals=120)
>>> plan.within_limits, len(plan.crossings), round(plan.duration, 2)
(True, 1, 0.2)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from ..errors import InputError, SingularityWarning
from ..robots.model import adjugate, det

__all__ = [
    "PolylinePath",
    "PathDynamics",
    "TimeCrossing",
    "TimeOptimalPlan",
    "path_dynamics",
    "plan_time_optimal",
    "TimeTask",
    "read_time_tasks",
]

_LIMIT_STEP = 1e-6
"""Central-difference step for D', N' at a crossing, relative to the path length."""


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
        return D[:, None] * Q[:, tree.actuated] - np.einsum("nia,ni->na", Pa, np.einsum("nij,nj->ni", adjT, Q[:, tree.passive]))

    return PathDynamics(
        s, numerator(Q_A), numerator(Q_B), numerator(Q_C), D, q_s[:, tree.actuated], Q_A, Q_B, Q_C, kin.Phi_q
    )


def _crossings(robot, path, *, working, samples=2001):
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


# --- results ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TimeCrossing:
    """One Type 2 crossing of a time-optimal plan.

    Attributes
    ----------
    s : float
        Arc length (m). t : float, its time (s).
    x : ndarray, shape (d,)
        The task pose there.
    s_d, s_dd : float
        Path speed (m/s) and acceleration (m/s^2) there.
    tau : ndarray, shape (d,)
        The efforts' finite limit there (T3), N m, friction included.
    residual : float
        The crossing condition (T2), alpha s_dd + beta s_d^2 + gamma (N m): zero to the solver's tolerance.
    """

    s: float
    t: float
    x: np.ndarray
    s_d: float
    s_dd: float
    tau: np.ndarray
    residual: float


@dataclass(frozen=True, repr=False)
class TimeOptimalPlan:
    """The time-optimal rest-to-rest law along a path (:func:`plan_time_optimal`).

    Attributes
    ----------
    duration : float
        T, s.
    t : ndarray, shape (N,)
        A uniform time grid on [0, T], s.
    s, s_d, s_dd : ndarray, shape (N,)
        The time law there: arc length (m), its rate and acceleration.
    x, xd, xdd : ndarray, shape (N, d)
        The task motion there.
    tau : ndarray, shape (N, d)
        The efforts there from the robot's inverse dynamics (gravity and friction in), N m.
    qd_a : ndarray, shape (N, d)
        The actuated joints' rates, rad/s.
    nodes_s, nodes_B, nodes_t : ndarray, shape (n + 1,)
        The grid in s (m), B = s_d^2 there (m^2/s^2) and the time there (s).
    nodes_A : ndarray, shape (n,)
        s_dd on each interval (m/s^2): the law is exactly piecewise quadratic in time.
    crossings : tuple of TimeCrossing
    tau_peak, speed_peak : ndarray, shape (d,)
        max |tau_j| (N m) and max |qd_j| (rad/s) of the continuous motion (the dense check).
    effort_limit, speed_limit : ndarray, shape (d,)
        The limits held (inf where none).
    within_limits : bool
        tau_peak <= effort_limit and speed_peak <= speed_limit (to 1e-9 relative).
    margin : float
        The fraction by which the limits were tightened so that the dense check passes.
    passes : int
        Solves (friction linearisations times margin refits).
    """

    duration: float
    t: np.ndarray
    s: np.ndarray
    s_d: np.ndarray
    s_dd: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    tau: np.ndarray
    qd_a: np.ndarray
    nodes_s: np.ndarray
    nodes_B: np.ndarray
    nodes_A: np.ndarray
    nodes_t: np.ndarray
    crossings: tuple
    tau_peak: np.ndarray
    speed_peak: np.ndarray
    effort_limit: np.ndarray
    speed_limit: np.ndarray
    within_limits: bool
    margin: float
    passes: int

    def __repr__(self) -> str:
        return (
            f"TimeOptimalPlan(T = {self.duration:.6g} s, {len(self.crossings)} crossing(s), peak |tau| = "
            f"{np.round(self.tau_peak, 4).tolist()} N m, within limits: {self.within_limits})"
        )


# --- the two-variable LPs of the reachability analysis ---------------------------------------------
_PAIRS_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _lp2(G, h, c, tol=1e-9):
    """max c . z subject to G z <= h, z = (A, B) (2 variables): by vertex enumeration; None if empty.

    The rows are unit-norm; the caller bounds the set (B's cap and the next set's rows)."""
    k = len(G)
    if k not in _PAIRS_CACHE:
        _PAIRS_CACHE[k] = tuple(np.array(v) for v in zip(*combinations(range(k), 2), strict=True))
    i, j = _PAIRS_CACHE[k]
    a11, a12, a21, a22 = G[i, 0], G[i, 1], G[j, 0], G[j, 1]
    dt = a11 * a22 - a12 * a21
    ok = np.abs(dt) > 1e-12
    dt = np.where(ok, dt, 1.0)
    z0 = (h[i] * a22 - a12 * h[j]) / dt
    z1 = (a11 * h[j] - a21 * h[i]) / dt
    Z = np.stack([z0[ok], z1[ok]], axis=1)
    if not len(Z):
        return None
    feas = (Z @ G.T <= h + tol).all(axis=1)
    if not feas.any():
        return None
    Z = Z[feas]
    return Z[np.argmax(Z @ c)]


def _rows(lo, hi, coef_a, coef_b, const):
    """G, h of lo <= coef_a A + coef_b B + const <= hi (arrays of the same shape, flattened)."""
    ca, cb, c0 = (np.ravel(v) for v in (coef_a, coef_b, const))
    lo, hi = np.ravel(lo), np.ravel(hi)
    G = np.concatenate([np.stack([ca, cb], 1), -np.stack([ca, cb], 1)])
    h = np.concatenate([hi - c0, c0 - lo])
    keep = np.isfinite(h)
    return G[keep], h[keep]


# --- the planner -----------------------------------------------------------------------------------
def plan_time_optimal(
    robot,
    points,
    *,
    working: str | None = None,
    intervals: int = 400,
    effort_limit=None,
    speed_limit=None,
    samples: int = 501,
    check_points: int = 8,
    max_refits: int = 8,
) -> TimeOptimalPlan:
    """The shortest rest-to-rest time law along a polyline, within the torque and speed limits.

    Parameters
    ----------
    robot : Robot
        From :func:`decoupled_rrr.robots.load_robot`; its file's gravity, friction and limits are used.
    points : array_like, shape (K, d)
        The path's vertices (m; rad for a 3-DOF robot's angle); the robot stops at each inner vertex.
    working : str, optional
        The working mode (default the file's).
    intervals : int
        Grid intervals in s (distributed over the pieces between corners and crossings by length).
    effort_limit, speed_limit : float or array_like (d,), optional
        Override the file's limits (N m, rad/s); the file's (inf where it has none) by default.
    samples : int
        Points of the uniform time grid of the result.
    check_points : int
        Points per interval of the dense check.
    max_refits : int
        Margin refits allowed before giving up (the plan then says ``within_limits = False``).

    Returns
    -------
    TimeOptimalPlan

    Raises
    ------
    InputError
        No time law keeps the efforts within the limits (names where along the path), or the
        limits are not positive, or the path is not on the robot's workspace.
    """
    d = robot.dof
    acts = robot.description.actuated
    hi_t = np.array([j.effort_limit for j in acts], dtype=float) if effort_limit is None else np.broadcast_to(np.asarray(effort_limit, dtype=float), (d,)).copy()
    vmax = np.array([j.speed_limit for j in acts], dtype=float) if speed_limit is None else np.broadcast_to(np.asarray(speed_limit, dtype=float), (d,)).copy()
    if not ((hi_t > 0).all() and (vmax > 0).all()):
        raise InputError(f"effort and speed limits must be > 0, got {hi_t.tolist()} and {vmax.tolist()}")
    if not np.isfinite(hi_t).all() and not np.isfinite(vmax).all():
        raise InputError("the robot file has no effort_limit or speed_limit: the shortest time is 0")
    path = PolylinePath(points)
    visc = np.array([j.viscous for j in acts])
    coul = np.array([j.coulomb for j in acts])

    cross = _crossings(robot, path, working=working)
    grid = _grid(path, cross, intervals)
    events = np.concatenate([path.knots[1:-1], cross])
    rest_nodes = np.isin(grid, path.knots[1:-1])
    cross_nodes = np.array([int(np.argmin(np.abs(grid - sk))) for sk in cross], dtype=int)
    grid[cross_nodes] = cross
    del events

    geo = _Geometry(robot, path, grid, cross_nodes, working, check_points)
    margin, passes = 0.0, 0
    for _ in range(max_refits + 1):
        B, A, n_pass = _solve(geo, hi_t * (1 - margin), vmax * (1 - margin), visc, coul, rest_nodes)
        passes += n_pass
        tau_peak, speed_peak = geo.dense_peaks(A, B, visc, coul)
        ratio = max(np.max(tau_peak / hi_t), np.max(speed_peak / vmax))
        if ratio <= 1 + 1e-9:
            break
        margin = 1 - (1 - margin) / ratio * (1 - 1e-6)
    within = bool(ratio <= 1 + 1e-9)
    return _result(robot, path, geo, A, B, visc, coul, hi_t, vmax, tau_peak, speed_peak, within, margin, passes, samples, working)


def _grid(path, cross, intervals):
    """Nodes in s: every corner and crossing a node, the rest spread by length."""
    breaks = np.unique(np.concatenate([path.knots, cross]))
    lengths = np.diff(breaks)
    counts = np.maximum(2, np.round(intervals * lengths / path.length).astype(int))
    parts = [np.linspace(a, b, c + 1)[:-1] for a, b, c in zip(breaks[:-1], breaks[1:], counts, strict=True)]
    return np.concatenate(parts + [[breaks[-1]]])


class _Geometry:
    """The path coefficients at the grid's check points (start, middle, end of each interval), the
    limits' rows at the crossings (T2, T3), and the dense check points."""

    def __init__(self, robot, path, grid, cross_nodes, working, check_points):
        self.grid = grid
        self.path = path
        self.delta = np.diff(grid)
        self.cross_nodes = cross_nodes
        L = path.length
        mids = 0.5 * (grid[:-1] + grid[1:])
        self.at_nodes = path_dynamics(robot, path, grid, working=working)
        self.at_mids = path_dynamics(robot, path, mids, working=working)
        self.crossing = []
        for k in cross_nodes:
            sk = grid[k]
            h = _LIMIT_STEP * L
            pd = path_dynamics(robot, path, [sk - h, sk, sk + h], working=working)
            dD = (pd.D[2] - pd.D[0]) / (2 * h)
            dN = [(v[2] - v[0]) / (2 * h) for v in (pd.N_A, pd.N_B, pd.N_C)]
            Pp = pd.Phi_q[1][:, robot.model.tree.passive]
            v_p = np.linalg.svd(Pp)[2][-1]
            p = robot.model.tree.passive
            alpha, beta, gamma = (float(v_p @ Q[1, p]) for Q in (pd.Q_A, pd.Q_B, pd.Q_C))
            self.crossing.append(
                dict(k=k, dD=dD, dN_A=dN[0], dN_B=dN[1], dN_C=dN[2], N_B=pd.N_B[1], q_as=pd.q_as[1], alpha=alpha, beta=beta, gamma=gamma)
            )
        theta = np.linspace(0.0, 1.0, check_points + 1)[1:-1]
        self.theta = theta
        dense = (grid[:-1, None] + self.delta[:, None] * theta).ravel()
        self.dense = path_dynamics(robot, path, dense, working=working)

    def rows(self, hi, vmax, visc, coul, r_ref):
        """Per interval i, (G, h) of its limits in (A_i, B_i), G z <= h with unit rows: at its start,
        middle and end, in numerator form (T1 times D), or (T2) and (T3) at a crossing.

        r_ref (3, n): sqrt(B) of the previous iterate at each interval's start, middle and end, the
        viscous term's tangent point (None: the viscous term left out, the first pass)."""
        n, Dl = len(self.delta), self.delta
        nodes, mids = self.at_nodes, self.at_mids
        parts_G, parts_h = [], []
        for point, theta in ((0, 0.0), (1, 0.5), (2, 1.0)):
            pd, idx = (mids, np.arange(n)) if point == 1 else (nodes, np.arange(n) + (point == 2))
            D, qa = pd.D[idx][:, None], pd.q_as[idx]
            if r_ref is None:
                fb, f0 = np.zeros_like(qa), np.zeros_like(qa)
            else:
                # f sqrt(B) ~ f0 + fb B (the tangent at the previous B); none where B was 0 (a rest node,
                # where B stays 0), a floor elsewhere so that the rows keep the torque's scale
                r_all = r_ref[point]
                r = np.maximum(r_all, 1e-3 * r_ref.max())[:, None]
                on = (r_all > 0)[:, None]
                fb, f0 = np.where(on, visc * qa / (2 * r), 0.0), np.where(on, visc * qa * r / 2, 0.0)
            tb = 2 * theta * Dl[:, None]  # B(s) = B + tb A
            ca = pd.N_A[idx] + tb * (pd.N_B[idx] + D * fb)
            cb = pd.N_B[idx] + D * fb
            c0 = pd.N_C[idx] + D * (f0 + coul * np.sign(qa))
            bound = np.abs(hi * D)  # |D tau| <= hi |D|: the same two rows whatever D's sign
            parts_G += [np.stack([ca, cb], -1), -np.stack([ca, cb], -1)]
            parts_h += [bound - c0, bound + c0]
            with np.errstate(divide="ignore"):
                cap = np.min((vmax / np.abs(qa)) ** 2, axis=1)
            parts_G.append(np.stack([tb[:, 0], np.ones(n)], -1)[:, None])
            parts_h.append(np.minimum(cap, _B_CAP)[:, None])
        G = np.concatenate(parts_G, axis=1)
        H = np.concatenate(parts_h, axis=1)
        norm = np.linalg.norm(G, axis=-1)
        G, H = G / np.maximum(norm, 1e-300)[..., None], H / np.maximum(norm, 1e-300)
        out = [(G[i], H[i]) for i in range(n)]
        for c in self.crossing:  # the intervals that end (theta = 1) or start (theta = 0) on s_k
            k = c["k"]
            for i, point, theta in ((k - 1, 2, 1.0), (k, 0, 0.0)):
                keep = np.ones(G.shape[1], dtype=bool)
                d = len(c["q_as"])
                keep[np.r_[self._slots(point, d)]] = False
                Gi, Hi = list(G[i][keep]), list(H[i][keep])
                tb = 2 * theta * Dl[i]
                scale = math.hypot(c["alpha"], c["beta"]) + abs(c["gamma"]) + 1e-300
                g = np.array([c["alpha"] + tb * c["beta"], c["beta"]]) / scale
                Gi += [g, -g]  # (T2) with a tolerance
                Hi += [-c["gamma"] / scale + 1e-10, c["gamma"] / scale + 1e-10]
                r = 0.0 if r_ref is None else max(r_ref[point][i], 1e-3 * r_ref.max())
                fb = np.zeros(d) if r_ref is None else visc * c["q_as"] / (2 * r)
                f0 = np.zeros(d) if r_ref is None else visc * c["q_as"] * r / 2
                ca = (c["dN_A"] + 2 * c["N_B"]) / c["dD"] + tb * (c["dN_B"] / c["dD"] + fb)
                cb = c["dN_B"] / c["dD"] + fb
                c0 = c["dN_C"] / c["dD"] + f0 + coul * np.sign(c["q_as"])
                g2, h2 = _rows(-hi, hi, ca, cb, c0)  # (T3)
                nrm = np.linalg.norm(g2, axis=1)
                Gi += list(g2 / nrm[:, None])
                Hi += list(h2 / nrm)
                out[i] = (np.array(Gi), np.array(Hi))
        return out

    @staticmethod
    def _slots(point, d):
        """The columns of one point's torque rows in :meth:`rows`' layout (2 d torque rows and one
        speed row per point, points in the order start, middle, end)."""
        start = point * (2 * d + 1)
        return np.arange(start, start + 2 * d)

    def dense_peaks(self, A, B, visc, coul):
        """max |tau| (d,) and max |qd_a| (d,) over the dense points, friction exact, the limit at
        every crossing (T3)."""
        pd, th = self.dense, self.theta
        a = np.repeat(A, len(th))
        b = np.maximum((B[:-1, None] + 2 * A[:, None] * self.delta[:, None] * th).ravel(), 0.0)
        sd = np.sqrt(b)
        tau = (pd.N_A * a[:, None] + pd.N_B * b[:, None] + pd.N_C) / pd.D[:, None]
        tau = tau + visc * pd.q_as * sd[:, None] + coul * np.sign(pd.q_as * sd[:, None])
        qd = np.abs(pd.q_as * sd[:, None])
        nodes = self.at_nodes
        # the nodes themselves, with the interval's A on either side
        Bn = np.maximum(B, 0.0)
        taus = [tau]
        for A_side, idx in ((A, np.arange(len(A))), (A, np.arange(1, len(A) + 1))):
            regular = ~np.isin(idx, self.cross_nodes)
            j = idx[regular]
            a_j = A_side[regular] if idx[0] == 0 else A_side[j - 1]
            t = (nodes.N_A[j] * a_j[:, None] + nodes.N_B[j] * Bn[j][:, None] + nodes.N_C[j]) / nodes.D[j][:, None]
            taus.append(t + visc * nodes.q_as[j] * np.sqrt(Bn[j])[:, None] + coul * np.sign(nodes.q_as[j]) * (Bn[j] > 0)[:, None])
        for c in self.crossing:
            k = c["k"]
            for a_side in (A[k - 1], A[k]):
                t = ((c["dN_A"] + 2 * c["N_B"]) * a_side + c["dN_B"] * Bn[k] + c["dN_C"]) / c["dD"]
                taus.append((t + visc * c["q_as"] * np.sqrt(Bn[k]) + coul * np.sign(c["q_as"]))[None])
        qd_peak = np.maximum(qd.max(0), (np.abs(nodes.q_as) * np.sqrt(Bn)[:, None]).max(0))
        return np.abs(np.concatenate(taus)).max(0), qd_peak


def _solve(geo, hi, vmax, visc, coul, rest_nodes):
    """(B (n+1,), A (n,), passes): TOPP-RA, the viscous term relinearised until T settles."""
    r_ref, T_old, passes = None, np.inf, 0
    for _ in range(8):
        rows = geo.rows(hi, vmax, visc, coul, r_ref)
        B, A = _reachability(geo, rows, rest_nodes)
        passes += 1
        T = _duration(B, geo.delta)
        if abs(T - T_old) <= 1e-7 * T or not np.any(visc):
            break
        T_old = T
        B0 = np.maximum(B, 0)
        r_ref = np.sqrt(np.stack([B0[:-1], np.maximum(B0[:-1] + A * geo.delta, 0), B0[1:]]))
    return B, A, passes


_B_CAP = 1e8


def _reachability(geo, rows, rest_nodes):
    n = len(geo.delta)
    lo = np.zeros(n + 1)
    hi = np.zeros(n + 1)  # B_n = 0: rest at the end
    for i in range(n - 1, -1, -1):
        G, H = rows[i]
        if G is None:
            _infeasible(geo, i)
        Dl = geo.delta[i]
        nxt = np.array([[2 * Dl, 1.0], [-2 * Dl, -1.0], [0.0, -1.0], [0.0, 1.0]])
        nh = np.array([hi[i + 1], -lo[i + 1], 0.0, _B_CAP])
        norm = np.linalg.norm(nxt, axis=1)
        GG = np.concatenate([G, nxt / norm[:, None]])
        HH = np.concatenate([H, nh / norm])
        top = _lp2(GG, HH, np.array([0.0, 1.0]))
        bottom = _lp2(GG, HH, np.array([0.0, -1.0]))
        if top is None:
            _infeasible(geo, i)
        hi[i], lo[i] = top[1], max(bottom[1], 0.0)
        if rest_nodes[i]:
            if lo[i] > 1e-12:
                _infeasible(geo, i)
            hi[i] = 0.0
    if lo[0] > 1e-9:
        _infeasible(geo, 0)
    B = np.zeros(n + 1)
    A = np.zeros(n)
    for i in range(n):
        G, H = rows[i]
        Dl = geo.delta[i]
        b = B[i]
        # A's bounds from each row at B = b
        ga, rhs = G[:, 0], H - G[:, 1] * b
        up = np.min(np.where(ga > 1e-14, rhs / np.where(ga > 1e-14, ga, 1.0), np.inf))
        a_next = (hi[i + 1] - b) / (2 * Dl)
        a = min(up, a_next)
        lo_a = max(np.max(np.where(ga < -1e-14, rhs / np.where(ga < -1e-14, ga, 1.0), -np.inf)), (lo[i + 1] - b) / (2 * Dl))
        a = max(a, lo_a) if a < lo_a else a
        A[i] = a
        B[i + 1] = min(max(b + 2 * Dl * a, lo[i + 1]), hi[i + 1])
        A[i] = (B[i + 1] - b) / (2 * Dl)
    return B, A


def _infeasible(geo, i):
    s = geo.grid[i]
    x = geo.path.evaluate([s])[0][0]
    raise InputError(
        f"no time law keeps the efforts within the limits along this path: none is left at s = {s:.6g} m, "
        f"x = {np.round(x, 6).tolist()} (interval {i} of {len(geo.delta)}): the robot cannot hold itself, "
        "stop or cross there within its limits"
    )


def _duration(B, delta):
    r = np.sqrt(np.maximum(B, 0))
    with np.errstate(divide="ignore"):
        return float(np.sum(2 * delta / (r[:-1] + r[1:])))


def _result(robot, path, geo, A, B, visc, coul, hi_t, vmax, tau_peak, speed_peak, within, margin, passes, samples, working):
    r = np.sqrt(np.maximum(B, 0))
    dt = 2 * geo.delta / (r[:-1] + r[1:])
    t_nodes = np.concatenate([[0.0], np.cumsum(dt)])
    T = float(t_nodes[-1])
    t = np.linspace(0.0, T, samples)
    i = np.clip(np.searchsorted(t_nodes, t, side="right") - 1, 0, len(A) - 1)
    tau_ = t - t_nodes[i]
    s = np.minimum(geo.grid[i] + r[i] * tau_ + 0.5 * A[i] * tau_**2, path.length)
    s_d = np.maximum(r[i] + A[i] * tau_, 0.0)
    s_dd = A[i]
    x, x_s, x_ss = path.evaluate(s)
    xd = x_s * s_d[:, None]
    xdd = x_s * s_dd[:, None] + x_ss * (s_d**2)[:, None]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        dyn = robot.inverse_dynamics(x, xd, xdd, xddd=np.zeros_like(x), working=working, fast=False)
    crossings = []
    for c in geo.crossing:
        k = c["k"]
        a = A[k]
        lim = ((c["dN_A"] + 2 * c["N_B"]) * a + c["dN_B"] * B[k] + c["dN_C"]) / c["dD"]
        lim = lim + visc * c["q_as"] * r[k] + coul * np.sign(c["q_as"])
        xk = path.evaluate([geo.grid[k]])[0][0]
        residual = c["alpha"] * a + c["beta"] * B[k] + c["gamma"]
        crossings.append(TimeCrossing(float(geo.grid[k]), float(t_nodes[k]), xk, float(r[k]), float(a), lim, float(residual)))
    return TimeOptimalPlan(
        duration=T,
        t=t,
        s=s,
        s_d=s_d,
        s_dd=s_dd,
        x=x,
        xd=xd,
        xdd=xdd,
        tau=dyn.tau,
        qd_a=dyn.qd_a,
        nodes_s=geo.grid.copy(),
        nodes_B=B,
        nodes_A=A,
        nodes_t=t_nodes,
        crossings=tuple(crossings),
        tau_peak=tau_peak,
        speed_peak=speed_peak,
        effort_limit=hi_t,
        speed_limit=vmax,
        within_limits=within,
        margin=float(margin),
        passes=passes,
    )


# --- the task file ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class TimeTask:
    """One time-optimal task of a task file (:func:`read_time_tasks`).

    Attributes
    ----------
    name : str
        Its key in ``[tasks]``.
    points : ndarray, shape (K, d)
        The path's vertices (m).
    effort_limit, speed_limit : float or None
        Overrides of the robot file's limits (N m, rad/s), None for the file's.
    intervals : int
        The grid's intervals in s.
    working : str or None
        The working mode.
    """

    name: str
    points: np.ndarray
    effort_limit: float | None = None
    speed_limit: float | None = None
    intervals: int = 800
    working: str | None = None

    def plan(self, robot, **kw) -> TimeOptimalPlan:
        """:func:`plan_time_optimal` of this task on ``robot``."""
        return plan_time_optimal(
            robot,
            self.points,
            working=self.working,
            intervals=self.intervals,
            effort_limit=self.effort_limit,
            speed_limit=self.speed_limit,
            **kw,
        )


def read_time_tasks(path):
    """(robot file path, {name: TimeTask}) of a time-optimal task file (``examples/scherbot_time.toml``).

    The file: ``robot = "robots/scherbot.toml"`` (relative to the file), then one table per task,
    ``[tasks.NAME]`` with ``path = [[x, y], ...]`` (m) and optionally ``effort_limit`` (N m),
    ``speed_limit`` (rad/s), ``intervals``, ``working``. A bad key is one ``InputError`` line.
    """
    from pathlib import Path

    from ..files.toml_schema import Table, read_toml

    path = Path(path)
    top = Table(read_toml(path, "time-optimal task file"), file=path)
    robot = path.parent / top.string("robot")
    if not robot.is_file():
        top.fail("robot", f"names no file: {robot}")
    tasks = top.section("tasks", required=True)
    out = {}
    for name in list(tasks.data):
        t = tasks.section(name, required=True)
        out[name] = TimeTask(
            name=name,
            points=np.array(t.points("path")),
            effort_limit=t.number("effort_limit", None, above=0.0),
            speed_limit=t.number("speed_limit", None, above=0.0),
            intervals=t.integer("intervals", 800, minimum=4),
            working=t.string("working", None),
        )
        t.finish()
    tasks.finish()
    top.finish()
    if not out:
        raise InputError(f"{path}: [tasks] is empty: give at least one [tasks.NAME] with its path")
    return robot, out
