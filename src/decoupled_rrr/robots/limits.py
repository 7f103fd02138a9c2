"""The finite limit of lam and tau at a Type 2 singular instant, for any robot (Eqs. 5-6).

At det Phi_p = 0 the multipliers lam = adj(Phi_p^T) Q_p / det(Phi_p) are 0/0 where the crossing
residual v_p^T Q_p vanishes. The limit is taken in time with truncated Taylor series
(``kernels.jets``), as ``dynamics.crossing.singular_limit`` does for the paper's robot:

1. the motion's series x(t0 + T eta) = sum_j x^(j) T^j eta^j / j! (``derivatives`` (K + 1, N, d):
   x, xd, xdd, xddd, ...; T the sample's own time scale, :func:`motion_scale`);
2. q's series, order by order: with K0 = K(q0) (regular at a Type 2 singularity),
   q_k = K0^-1 ([0; x_k] - F(q_0 + ... + q_(k-1) eta^(k-1))_k), F = [Phi; f] on jets;
3. the bodies' positions and angles as series, their accelerations by differentiating twice,
   Q = sum_b m_b J_cb^T (a_cb - g_vec) + I_b J_thb^T alpha_b as a series (two orders shorter);
4. lam_i = det(Phi_p^T with column i replaced by Q_p) / det(Phi_p^T) by Cramer's rule on series:
   ``jets`` division is l'Hopital's rule to the order of det's zero, finite where the numerator's
   leading coefficients vanish too (the crossing condition and, at order k, its first k - 1 time
   derivatives), inf (a pole) where not, NaN where more derivatives of the motion are needed;
5. tau = Q_a - Phi_a^T lam (the friction is added by the caller: it is finite).
"""

from __future__ import annotations

from collections import namedtuple
from itertools import permutations

import numpy as np

from ..errors import InputError
from ..kernels import jets
from .tree import frames, point, point_jacobian

__all__ = ["Limit", "singular_limit", "motion_scale"]

Limit = namedtuple("Limit", ["lam", "tau", "resolved"])
"""lam (N, m), tau (N, d) without friction; ``resolved`` (N,): 1 finite, 0 a pole (the crossing
condition fails: inf), -1 more derivatives needed (NaN)."""


def motion_scale(size: float, derivatives) -> np.ndarray:
    """Per sample the shortest time (s) in which one term x^(j) T^j / j! of the motion's series moves
    the task point by ``size`` (m) or turns phi by 1 rad, rounded to a power of 2 (1 at rest); (N,):
    :func:`~decoupled_rrr.kernels.jets.time_scale`, the paper's robot's too."""
    return jets.time_scale(size, derivatives)


def _component(jet: jets.Jet, i: int) -> jets.Jet:
    return jets.Jet(jet.c[..., i], jet.m[..., i])


def _dt(a, T):
    """d/dt of a series in eta = (t - t0) / T: coefficients (j + 1) a_(j+1) / T."""
    if not isinstance(a, jets.Jet):
        return 0.0
    w = np.arange(1, len(a)).reshape((-1,) + (1,) * (a.c.ndim - 1))
    return jets.Jet(a.c[1:] * w / T, a.m[1:] * w / T)


def _det(M):
    """Determinant of a square list of lists of jets (or floats), by the permutation sum."""
    k = len(M)
    total = 0.0
    for perm in permutations(range(k)):
        sign = 1.0
        p = list(perm)
        for i in range(k):  # parity by counting inversions
            for j in range(i + 1, k):
                if p[i] > p[j]:
                    sign = -sign
        term = sign
        for i in range(k):
            e = M[i][perm[i]]
            if isinstance(e, float) and e == 0.0:
                term = 0.0
                break
            term = term * e
        if not (isinstance(term, float) and term == 0.0):
            total = total + term
    return total


def _rows(model, f):
    """[Phi; f](q) rows as jets, and the rows of Phi_q (lists of n entries)."""
    tree = model.tree
    F, Pq = [], []
    for _, pb, pr, cb, cr in tree.cuts:
        (xc, yc), (xp, yp) = point(f, cb, cr), point(f, pb, pr)
        (jcx, jcy), (jpx, jpy) = point_jacobian(tree, f, cb, cr), point_jacobian(tree, f, pb, pr)
        F += [xc - xp, yc - yp]
        Pq += [[a - b for a, b in zip(jcx, jpx, strict=True)], [a - b for a, b in zip(jcy, jpy, strict=True)]]
    F += list(point(f, tree.task_body, tree.task_point))
    if tree.angle_body is not None:
        F.append(f.theta[tree.angle_body])
    return F, Pq


def singular_limit(model, q0, derivatives, *, condition_tol: float = jets.NUM_TOL) -> Limit:
    """lam and tau (friction excluded) at N singular samples as limits in time (module docstring).

    Parameters
    ----------
    model : Model
    q0 : ndarray, shape (N, n)
        The configuration at each sample (the inverse geometry of x).
    derivatives : array_like, shape (K + 1, N, d)
        x and its first K >= 2 time derivatives at each sample (K >= 3 for a crossing at non-zero
        speed, K >= 4 where det Phi_p has a double zero in time).
    condition_tol : float
        A numerator's coefficient vanishes below this times its series' magnitude.
    """
    tree = model.tree
    d = np.asarray(derivatives, dtype=float)
    if d.ndim != 3 or d.shape[0] < 3 or d.shape[2] != tree.d:
        raise InputError(
            f"the motion's derivatives must have shape (K + 1, N, {tree.d}) with K >= 2, got {d.shape}"
        )
    T = motion_scale(model.size, d)
    X = jets.taylor(d, T[:, None])
    order, N = d.shape[0], d.shape[1]
    K0inv = np.linalg.inv(model.kinematics(q0).K)
    qc = np.zeros((order, N, tree.n))
    qc[0] = q0
    with np.errstate(all="ignore"):
        for k in range(1, order):
            f = frames(tree, [jets.Jet(qc[:, :, i]) for i in range(tree.n)], xp=jets)
            F, _ = _rows(model, f)
            r = np.stack([np.broadcast_to(Fi.c[k], (N,)) for Fi in F], axis=-1)
            target = np.zeros_like(r)
            target[:, tree.m :] = X.c[k]
            qc[k] = np.einsum("nij,nj->ni", K0inv, target - r)
        with jets.tolerances(jets.DEN_TOL, condition_tol):
            q = [jets.Jet(qc[:, :, i]) for i in range(tree.n)]
            f = frames(tree, q, xp=jets)
            _, Pq = _rows(model, f)
            g = tree.gravity
            Q = [0.0] * tree.n
            for link in tree.massive:
                b = link.body
                px, py = point(f, b, link.com)
                ax, ay = _dt(_dt(px, T), T), _dt(_dt(py, T), T)
                jx, jy = point_jacobian(tree, f, b, link.com)
                fx, fy = link.mass * (ax - g[0]), link.mass * (ay - g[1])
                alpha = _dt(_dt(f.theta[b], T), T)
                for kk in tree.path[b]:
                    Q[kk] = Q[kk] + jx[kk] * fx + jy[kk] * fy
                    if tree.revolute[kk] and link.inertia:
                        Q[kk] = Q[kk] + link.inertia * alpha
            P = tree.passive
            At = [[Pq[r][P[c]] for r in range(tree.m)] for c in range(tree.m)]  # Phi_p^T
            det = _det(At)
            lam = []
            for i in range(tree.m):
                Mi = [[(Q[P[r]] if c == i else At[r][c]) for c in range(tree.m)] for r in range(tree.m)]
                lam.append(_det(Mi) / det)
            tau = []
            for a in tree.actuated:
                t = Q[a]
                for row in range(tree.m):
                    e = Pq[row][a]
                    if not (isinstance(e, float) and e == 0.0):
                        t = t - e * lam[row]
                tau.append(t)
    val = lambda v: np.broadcast_to(v.value if isinstance(v, jets.Jet) else v, (N,))  # noqa: E731
    lam_v = np.stack([val(v) for v in lam], -1) if lam else np.zeros((N, 0))
    tau_v = np.stack([val(v) for v in tau], -1)
    both = np.concatenate([lam_v, tau_v], -1)
    resolved = np.where(np.isinf(both).any(-1), 0, np.where(np.isnan(both).any(-1), -1, 1))
    return Limit(lam_v, tau_v, resolved)
