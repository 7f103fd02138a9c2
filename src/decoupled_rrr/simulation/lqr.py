"""A time-varying linear-quadratic regulator along a plan, in the platform coordinates x = (x, y, phi).

Why these coordinates. With t = xd the platform twist and q the actuated joints, A t + B qd = 0
gives qd = -B^-1 A t: away from a Type 1 singularity (B regular) the pose x and its twist are a
valid state of the whole robot, through the Type 2 singularities (det A = 0) too. The dynamics in
these coordinates are the virtual-work balance of Eqs. 3-4 with lam eliminated, which needs no
inverse of A:

    E(x, xd, xdd) = w_p - A^T B^-1 w_b = -A^T B^-1 tau,     E = M(x) xdd + c(x, xd)      (*)

(tau = w_b - B^T lam and A^T lam = w_p give (*); B is diagonal). M is the robot's mass matrix in
x (symmetric, positive definite everywhere) and c its velocity terms, both regular through the
singularity. What the singularity does is in the input matrix G = -A^T B^-1: at det A = 0 its range,
that of A^T, is orthogonal to t_s (ker A, the direction the actuators cannot push), so the linearised
system is not controllable at that instant, but it is along the plan, and a finite-horizon LQR
handles that by itself: the Riccati recursion knows that phi can only be corrected before and after
the crossing.

This is the second of the two routes of issue 25: Bordalba, Porta and Ros (singularity-robust LQR for
parallel robots) linearise the constrained dynamics in all coordinates q with Phi(q) = 0, a
tangent-space parametrisation valid for any parallel robot; on the paper's robot the platform
coordinates already stay valid through both of its Type 2 singularities (leg 3's and the five-bar's,
where only A is singular), so the pose is the smallest regular state, and three fewer states.

The design, once per plan (cached):

1. forward dynamics xdd = M^-1 (G tau - c) from (*), with c = E(x, xd, 0) and the columns of M
   from E(x, xd, e_j) - c (E is affine in xdd): four batched kernel calls (``dynamics.kernel``);
2. the linearisation z' = A_c z + B_c u about the plan (z = [x, xd] - reference, u = tau - tau_plan):
   A_c by central finite differences of the forward dynamics in x and xd, B_c = [0; M^-1 G]
   exactly (xdd is affine in tau);
3. the sampled system with zero-order hold over the control period T: [Phi Gam] from the exponential
   of [[A_c, B_c], [0, 0]] T (van Loan; :func:`expm`, batched);
4. the discrete Riccati recursion backward from the plan's end (its terminal cost the stationary
   LQR of the final rest pose, :func:`scipy.linalg.solve_discrete_are`):

       S_k = R T + Gam_k^T P_(k+1) Gam_k,     K_k = S_k^-1 Gam_k^T P_(k+1) Phi_k,
       P_k = Q T + Phi_k^T P_(k+1) (Phi_k - Gam_k K_k).

Each control step then is a table lookup and a 3 x 6 matrix-vector product:
tau = tau_plan(t_a) - K(t_a) ([x_pred, xd_est] - [x_ref, xd_ref](t_a)).
"""

from __future__ import annotations

import hashlib
import time as _time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..design import Design
from ..dynamics.kernel import evaluate, prepared
from ..kinematics import joint_motion

__all__ = [
    "LqrGains",
    "generalised_force",
    "forward_dynamics",
    "linearise",
    "sampled_system",
    "expm",
    "riccati_gains",
    "plan_gains",
    "KalmanGains",
    "kalman_covariance",
    "kalman_gains",
    "clear_caches",
    "damped_inverse",
    "step_columns",
    "KALMAN_TORQUE_NOISE",
    "KALMAN_JOINT_NOISE",
    "KALMAN_START",
    "STEP_X",
    "STEP_XD",
]

STEP_X = 1e-6
"""Central-difference step on the pose (m, rad) for A_c."""

STEP_XD = 1e-5
"""Central-difference step on the twist (m/s, rad/s) for A_c."""


def _columns(x):
    return np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=float)))


def generalised_force(design: Design, x, xd, xdd):
    """E = w_p - A^T B^-1 w_b (Eq. * of the module docstring) and the input matrix G = -A^T B^-1.

    Parameters
    ----------
    x, xd, xdd : array_like, shape (N, 3)
        Pose (m, rad), twist and its rate.

    Returns
    -------
    E : ndarray, shape (N, 3)
        N, N, N m: the generalised force in x that the motion needs (M xdd + c).
    G : ndarray, shape (N, 3, 3)
        1/m, 1/m, 1 (per N m of tau): E = G tau on the robot's motion.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> from decoupled_rrr.dynamics import inverse_dynamics
    >>> tau = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0, 0, 1.0]).tau
    >>> E, G = generalised_force(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0, 0, 1.0])
    >>> bool(np.allclose(E[0], G[0] @ tau))
    True
    """
    X, Xd, Xdd = _columns(x), _columns(xd), _columns(xdd)
    out = evaluate(prepared(design)[1], X, Xd, Xdd)
    n = len(X)
    A = np.zeros((n, 3, 3))
    A[:, :, 0], A[:, :, 1], A[:, 2, 2] = out.ux, out.uy, out.a33
    G = -np.swapaxes(A, 1, 2) / out.b[:, None, :]  # -A^T B^-1, B = diag(b)
    E = out.wp - np.einsum("nij,nj->ni", -G, out.wb)
    return E, G


def _mass_and_bias(design: Design, X, Xd):
    n = len(X)
    zero = np.zeros((n, 3))
    c, G = generalised_force(design, X, Xd, zero)
    M = np.empty((n, 3, 3))
    for j in range(3):
        e = zero.copy()
        e[:, j] = 1.0
        M[:, :, j] = generalised_force(design, X, Xd, e)[0] - c
    return M, c, G


def forward_dynamics(design: Design, x, xd, tau) -> np.ndarray:
    """The platform acceleration xdd (N, 3) under actuator torques ``tau`` (N, 3), N m, at (x, xd):
    M xdd + c = G tau (Eq. * of the module docstring), regular through the Type 2 singularities.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> from decoupled_rrr.dynamics import inverse_dynamics
    >>> tau = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0.5, 0, 1.0]).tau
    >>> forward_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], tau).round(9) + 0.0
    array([[0.5, 0. , 1. ]])
    """
    X, Xd, U = _columns(x), _columns(xd), _columns(tau)
    M, c, G = _mass_and_bias(design, X, Xd)
    return np.linalg.solve(M, (np.einsum("nij,nj->ni", G, U) - c)[..., None])[..., 0]


def linearise(design: Design, x, xd, tau) -> tuple[np.ndarray, np.ndarray]:
    """The continuous linearisation z' = A_c z + B_c u of the robot about (x, xd, tau), z = [x, xd].

    Parameters
    ----------
    x, xd, tau : array_like, shape (N, 3)

    Returns
    -------
    A_c : ndarray, shape (N, 6, 6)
        [[0, I], [d xdd / d x, d xdd / d xd]], central differences (steps :data:`STEP_X`,
        :data:`STEP_XD`).
    B_c : ndarray, shape (N, 6, 3)
        [[0], [M^-1 G]] (exact: xdd is affine in tau).
    """
    X, Xd, U = _columns(x), _columns(xd), _columns(tau)
    n = len(X)
    Ac = np.zeros((n, 6, 6))
    Ac[:, :3, 3:] = np.eye(3)
    for j in range(3):
        for block, h in ((0, STEP_X), (1, STEP_XD)):
            d = np.zeros((n, 3))
            d[:, j] = h
            if block == 0:
                up, down = forward_dynamics(design, X + d, Xd, U), forward_dynamics(design, X - d, Xd, U)
            else:
                up, down = forward_dynamics(design, X, Xd + d, U), forward_dynamics(design, X, Xd - d, U)
            Ac[:, 3:, 3 * block + j] = (up - down) / (2.0 * h)
    M, _, G = _mass_and_bias(design, X, Xd)
    Bc = np.zeros((n, 6, 3))
    Bc[:, 3:, :] = np.linalg.solve(M, G)
    return Ac, Bc


def sampled_system(Ac, Bc, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation over ``period`` (s): Phi (N, 6, 6), Gam (N, 6, 3), from the
    exponential of [[A_c, B_c], [0, 0]] T (van Loan)."""
    n, ns, nu = Bc.shape
    big = np.zeros((n, ns + nu, ns + nu))
    big[:, :ns, :ns], big[:, :ns, ns:] = Ac * period, Bc * period
    e = expm(big)
    return e[:, :ns, :ns], e[:, :ns, ns:]


def expm(a) -> np.ndarray:
    """exp of each matrix of the batch ``a`` (N, n, n): scaling and squaring over a degree-12 Taylor
    series at 1-norm <= 1/4 (truncation below 1e-17 relative); on one control period's small
    matrices this is 20 times faster than :func:`scipy.linalg.expm` over the batch, which it matches."""
    a = np.asarray(a, dtype=float)
    norm = float(np.abs(a).sum(axis=-2).max(initial=0.0))
    s = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    a = a / 2.0**s
    out = np.broadcast_to(np.eye(a.shape[-1]), a.shape) + a
    term = a
    for j in range(2, 13):
        term = term @ a / j
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def riccati_gains(Phi, Gam, Q, R, period: float, P_end=None) -> tuple[np.ndarray, np.ndarray]:
    """The finite-horizon discrete LQR of z_(k+1) = Phi_k z_k + Gam_k u_k, cost sum z^T Q T z + u^T R T u.

    Parameters
    ----------
    Phi, Gam : ndarray, shape (K, 6, 6), (K, 6, 3)
    Q, R : ndarray, shape (6, 6), (3, 3)
        Weights per second of the state error and of the torque correction (symmetric positive
        definite).
    period : float
        T (s).
    P_end : ndarray, shape (6, 6), optional
        The cost-to-go after the last sample (default: the stationary solution at the last sample,
        Q T where that does not exist).

    Returns
    -------
    K : ndarray, shape (K, 3, 6)
        u_k = -K_k z_k.
    P : ndarray, shape (K, 6, 6)
        The cost-to-go matrix at each sample (P_k of the recursion in the module docstring).
    """
    Qd, Rd = np.asarray(Q) * period, np.asarray(R) * period
    if P_end is None:
        try:
            P_end = scipy.linalg.solve_discrete_are(Phi[-1], Gam[-1], Qd, Rd)
        except (np.linalg.LinAlgError, ValueError):
            P_end = Qd
    n = len(Phi)
    K = np.empty((n, Gam.shape[2], Phi.shape[1]))
    P_all = np.empty((n,) + Phi.shape[1:])
    P = np.array(P_end, dtype=float)
    for k in range(n - 1, -1, -1):
        F, H = Phi[k], Gam[k]
        PH = P @ H
        K[k] = np.linalg.solve(Rd + H.T @ PH, PH.T @ F)
        P = Qd + F.T @ P @ (F - H @ K[k])
        P = 0.5 * (P + P.T)
        P_all[k] = P
    return K, P_all


DAMPING = 0.05
"""Relative damping of :func:`damped_inverse`: singular values below about this fraction of the
largest (in coordinates (x, y, R phi)) are not inverted."""


def damped_inverse(design: Design, x) -> np.ndarray:
    """The damped pseudo-inverse (N, 3, 3) of C = dq/dx = -B^-1 A at the poses ``x`` (N, 3): the pose
    error seen from an actuated-joint error, dx = C^+ dq, exact where C is well conditioned, and
    blind along t_s (ker A) at a Type 2 singularity, where phi is unobservable from the encoders.
    In the coordinates (x, y, R phi), C = U S V^T and C^+ = V S / (S^2 + (DAMPING S_max)^2) U^T."""
    X = _columns(x)
    _, G = generalised_force(design, X, np.zeros_like(X), np.zeros_like(X))
    scale = np.array([1.0, 1.0, design.R])
    C = np.swapaxes(G, 1, 2) / scale  # dq per (m, m, m of R phi)
    U, S, Vt = np.linalg.svd(C)
    lam = DAMPING * S[:, :1]
    inv = S / (S * S + lam * lam)
    return (np.swapaxes(Vt, 1, 2) * inv[:, None, :]) @ np.swapaxes(U, 1, 2) / scale[None, :, None]


@dataclass(frozen=True)
class LqrGains:
    """The LQR of one plan: gains at the aim instants and what they cost to compute.

    Attributes
    ----------
    K : ndarray, shape (K, 3, 6)
        N m per (m, m, rad, m/s, m/s, rad/s) of the error [x, xd] - reference.
    seconds : float
        Wall time of the design (linearisation, discretisation, Riccati), s.
    """

    K: np.ndarray
    seconds: float


_CACHE: dict = {}
_CACHE_SIZE = 32  # plans x conditions of one worker (an envelope of 2 plans x 12 conditions: 24)


def plan_gains(design: Design, reference, Q, R, period: float) -> LqrGains:
    """The gains along ``reference`` (a :class:`~.control.Reference` at the aim instants), cached per
    design, reference, weights and period (the runs of a study share one plan). ``Q`` (6, 6) and
    ``R`` (3, 3) weigh the state error and the torque correction per second, as in
    :func:`riccati_gains`; ``period`` T (s)."""
    h = hashlib.blake2b(digest_size=16)
    for a in (reference.x, reference.xd, reference.tau, np.asarray(Q), np.asarray(R)):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    key = (design, h.hexdigest(), float(period))
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    tic = _time.perf_counter()
    Ac, Bc = linearise(design, reference.x, reference.xd, reference.tau)
    Phi, Gam = sampled_system(Ac, Bc, period)
    K, _ = riccati_gains(Phi, Gam, Q, R, period)
    gains = LqrGains(K=K, seconds=_time.perf_counter() - tic)
    if len(_CACHE) >= _CACHE_SIZE:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = gains
    return gains


KALMAN_TORQUE_NOISE = 0.5
"""Std (N m) of the torque disturbance the Kalman filter of :func:`~decoupled_rrr.simulation.lqr.kalman_gains`
assumes on each actuated joint, held over a period: what the model does not know (masses and inertias +-5 %,
friction)."""

KALMAN_JOINT_NOISE = 1e-2
"""Std (rad) of the filter's measurement error on each actuated encoder. Far above the 16-bit quantisation's
2.8e-5 rad: what it stands for is the nominal inverse geometry of a robot 0.5 mm off, a bias the filter must
not take for a pose error near a singularity, where a small joint error is a large phi error. Chosen with
:data:`~decoupled_rrr.simulation.lqr.KALMAN_TORQUE_NOISE` on Case 2, encoders only (master seed 7, robots 0-7,
not the study's): 1e-3 crossed 1 of 8, 3e-3 5, 1e-2 8, 3e-2 8 (docs/control.md)."""


@dataclass(frozen=True)
class KalmanGains:
    """A time-varying Kalman filter of the robot's state along a plan from the actuated encoders.

    The filter runs at the measurement instants t_k: its state is z_k = [x - x_r, xd - xd_r](t_k), its
    model the plan's linearisation sampled with the zero-order hold over [t_k, t_k + T]
    (``Phi``, ``Gam``; the torque applied there is the one computed d periods earlier), its
    measurement q_m - q_r(t_k) = H_k z_k + v with H_k = [dq/dx, 0] the plan's (dq/dx = -B^-1 A).
    The gains come from the covariance recursion (Joseph form), which needs no measurement, so they are
    computed once per plan. Where dq/dx loses rank (a Type 2 singularity) the phi error is
    unobservable and the filter carries it through on the model, as the LQR's Riccati recursion
    carries the loss of controllability.

    Attributes
    ----------
    gain : ndarray, shape (K, 6, 3)
        Kalman gains (per rad of innovation).
    Phi, Gam : ndarray, shape (K, 6, 6), (K, 6, 3)
        The sampled system from t_k to t_(k+1).
    H : ndarray, shape (K, 3, 6)
        The measurement matrix at t_k.
    q : ndarray, shape (K, 3)
        The reference's actuated joints at t_k (rad, the branch of the aim reference's).
    seconds : float
        Wall time of the design (s).
    """

    gain: np.ndarray
    Phi: np.ndarray
    Gam: np.ndarray
    H: np.ndarray
    q: np.ndarray
    seconds: float


def kalman_covariance(Phi, Gam, H, torque_noise: float, joint_noise: float, P0) -> np.ndarray:
    """The gains (K, 6, 3) of the time-varying Kalman filter of z_(k+1) = Phi_k z_k + Gam_k (u_k + w_k),
    y_k = H_k z_k + v_k, w_k ~ N(0, torque_noise^2 I) (N m, held over a period), v_k ~ N(0,
    joint_noise^2 I) (rad), from the state covariance ``P0`` (6, 6) at the first measurement:
    P^- = Phi P Phi^T + Gam W Gam^T, L = P^- H^T (H P^- H^T + V)^-1, P = (I - L H) P^- (I - L H)^T
    + L V L^T."""
    n = len(H)
    V = joint_noise**2 * np.eye(H.shape[1])
    W = torque_noise**2 * np.einsum("nij,nkj->nik", Gam, Gam)
    out = np.empty((n, Phi.shape[1], H.shape[1]))
    P = np.array(P0, dtype=float)
    eye = np.eye(Phi.shape[1])
    for k in range(n):
        if k:
            P = Phi[k - 1] @ P @ Phi[k - 1].T + W[k - 1]
        Hk = H[k]
        S = Hk @ P @ Hk.T + V
        L = np.linalg.solve(S, Hk @ P).T
        F = eye - L @ Hk
        P = F @ P @ F.T + L @ V @ L.T
        P = 0.5 * (P + P.T)
        out[k] = L
    return out


KALMAN_START = np.diag([1e-3, 1e-3, 1e-2, 1e-2, 1e-2, 1e-1]) ** 2
"""The filter's state covariance at the first measurement: 1 mm, 0.01 rad, 0.01 m/s, 0.1 rad/s."""

_KALMAN_CACHE: dict = {}


def kalman_gains(design: Design, reference, lead: float, delay: int, period: float) -> KalmanGains:
    """The Kalman filter along ``reference`` (a :class:`~decoupled_rrr.simulation.control.Reference` at the
    aim instants t_a = t_k + ``lead``, lead = (d + 1/2) T, d = ``delay`` periods), at the measurement instants
    t_k: the reference there by its Taylor expansion x_r(t_a) - lead xd_r + lead^2 / 2 xdd_r (error below
    lead^3 / 6 times the third derivative of x), the torque over [t_k, t_k + T] the aim reference's at
    index k - d (its middle); cached per design, reference and period
    (:class:`~decoupled_rrr.simulation.lqr.KalmanGains`)."""
    h = hashlib.blake2b(digest_size=16)
    for a in (reference.x, reference.xd, reference.xdd, reference.tau):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    key = (design, h.hexdigest(), float(lead), int(delay), float(period))
    hit = _KALMAN_CACHE.get(key)
    if hit is not None:
        return hit
    tic = _time.perf_counter()
    r = reference
    x = r.x - lead * r.xd + 0.5 * lead**2 * r.xdd
    xd = r.xd - lead * r.xdd
    tau = r.tau[np.clip(np.arange(len(r.tau)) - delay, 0, None)]
    q = np.unwrap(joint_motion(design, x, xd, np.zeros_like(x)).q, axis=0)
    q += 2 * np.pi * np.round((r.q[0] - q[0]) / (2 * np.pi))
    Ac, Bc = linearise(design, x, xd, tau)
    Phi, Gam = sampled_system(Ac, Bc, period)
    _, G = generalised_force(design, x, np.zeros_like(x), np.zeros_like(x))
    H = np.zeros((len(x), 3, 6))
    H[:, :, :3] = np.swapaxes(G, 1, 2)  # dq/dx = -B^-1 A = G^T
    gain = kalman_covariance(Phi, Gam, H, KALMAN_TORQUE_NOISE, KALMAN_JOINT_NOISE, KALMAN_START)
    out = KalmanGains(gain=gain, Phi=Phi, Gam=Gam, H=H, q=q, seconds=_time.perf_counter() - tic)
    if len(_KALMAN_CACHE) >= _CACHE_SIZE:
        _KALMAN_CACHE.pop(next(iter(_KALMAN_CACHE)))
    _KALMAN_CACHE[key] = out
    return out


def step_columns(design: Design, reference, Q, R, period: float, kalman=None) -> np.ndarray:
    """What the C library's LQR step reads per row besides the reference (``controller/controller.h``,
    CROSSING_LQR_ROW): the gain K_k flattened row-major (18), then the damped inverse P_k of dq/dx at the
    row's pose (9, :func:`~decoupled_rrr.simulation.lqr.damped_inverse`), shape (K, 27); with ``kalman``
    = (lead, delay) (s, periods) also the Kalman filter's L_k, Phi_k, Gam_k, H_k and q_k (CROSSING_KALMAN_ROW,
    :func:`~decoupled_rrr.simulation.lqr.kalman_gains`), shape (K, 120). The very arrays the Python step
    multiplies (the same caches)."""
    K = plan_gains(design, reference, Q, R, period).K
    n = len(K)
    parts = [K.reshape(n, 18), damped_inverse(design, reference.x).reshape(n, 9)]
    if kalman is not None:
        f = kalman_gains(design, reference, kalman[0], kalman[1], period)
        parts += [a.reshape(n, -1) for a in (f.gain, f.Phi, f.Gam, f.H, f.q)]
    return np.ascontiguousarray(np.hstack(parts), dtype=np.float64)


def clear_caches() -> None:
    """Forget the gains :func:`~decoupled_rrr.simulation.lqr.plan_gains` and
    :func:`~decoupled_rrr.simulation.lqr.kalman_gains` cached (a benchmark times their design)."""
    _CACHE.clear()
    _KALMAN_CACHE.clear()
