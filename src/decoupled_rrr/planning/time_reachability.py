"""The discretised constraints of :mod:`.time_optimal` and their reachability analysis (TOPP-RA).

:class:`PathConstraints` holds the path coefficients at each interval's start, middle and end and
the crossings' rows (T2, T3); ``reachability`` runs the backward pass (controllable sets by
two-variable LPs, ``lp2``) and the greedy forward pass (Pham and Pham, IEEE T-RO 2018).
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from ..errors import InputError
from .time_path import path_dynamics

__all__ = ["PathConstraints", "reachability", "lp2", "duration"]

_B_CAP = 1e8
"""Upper bound on B = s_d^2 (m^2/s^2) where no speed limit bounds it (keeps the LPs bounded)."""

_LIMIT_STEP = 1e-6
"""Central-difference step for D', N' at a crossing, relative to the path length."""


# --- the two-variable LPs of the reachability analysis ---------------------------------------------
_PAIRS_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def lp2(G, h, c, tol=1e-9):
    """max c . z subject to G z <= h, z = (A, B) (2 variables): by vertex enumeration; None if empty.

    The rows are unit-norm; the caller bounds the set (B's cap and the next set's rows)."""
    k = len(G)
    if k not in _PAIRS_CACHE:
        first, second = (np.array(v) for v in zip(*combinations(range(k), 2), strict=True))
        _PAIRS_CACHE[k] = (first, second)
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


class PathConstraints:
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
                dict(
                    k=k,
                    dD=dD,
                    dN_A=dN[0],
                    dN_B=dN[1],
                    dN_C=dN[2],
                    N_B=pd.N_B[1],
                    q_as=pd.q_as[1],
                    alpha=alpha,
                    beta=beta,
                    gamma=gamma,
                )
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
            t = (nodes.N_A[j] * a_j[:, None] + nodes.N_B[j] * Bn[j][:, None] + nodes.N_C[j]) / nodes.D[j][
                :, None
            ]
            taus.append(
                t
                + visc * nodes.q_as[j] * np.sqrt(Bn[j])[:, None]
                + coul * np.sign(nodes.q_as[j]) * (Bn[j] > 0)[:, None]
            )
        for c in self.crossing:
            k = c["k"]
            for a_side in (A[k - 1], A[k]):
                t = ((c["dN_A"] + 2 * c["N_B"]) * a_side + c["dN_B"] * Bn[k] + c["dN_C"]) / c["dD"]
                taus.append((t + visc * c["q_as"] * np.sqrt(Bn[k]) + coul * np.sign(c["q_as"]))[None])
        qd_peak = np.maximum(qd.max(0), (np.abs(nodes.q_as) * np.sqrt(Bn)[:, None]).max(0))
        return np.abs(np.concatenate(taus)).max(0), qd_peak


def reachability(geo, rows, rest_nodes):
    """TOPP-RA on the grid of ``geo`` (n intervals): the backward pass bounds the controllable
    B = s_d^2 (m^2/s^2) at each node (``rows[i]``: the interval's constraints G (A, B) <= H, by
    :func:`lp2`; ``rest_nodes`` (n,) bool: B = 0 there), then the greedy forward pass takes the
    largest A = s_dd (m/s^2) each interval allows. Returns (B (n + 1,), A (n,)); an
    :class:`InputError` naming s and x where no law is left."""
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
        top = lp2(GG, HH, np.array([0.0, 1.0]))
        bottom = lp2(GG, HH, np.array([0.0, -1.0]))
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
        lo_a = max(
            np.max(np.where(ga < -1e-14, rhs / np.where(ga < -1e-14, ga, 1.0), -np.inf)),
            (lo[i + 1] - b) / (2 * Dl),
        )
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


def duration(B, delta):
    """The time (s) along the grid: sum of 2 delta_i / (sqrt B_i + sqrt B_(i+1)), B (n + 1,) the
    s_d^2 (m^2/s^2) at the nodes, delta (n,) the intervals (m)."""
    r = np.sqrt(np.maximum(B, 0))
    with np.errstate(divide="ignore"):
        return float(np.sum(2 * delta / (r[:-1] + r[1:])))
