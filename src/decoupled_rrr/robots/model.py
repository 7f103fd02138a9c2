r"""The general model of any planar parallel robot from its file (the paper's Eqs. 3-7 for any robot).

Notation (the paper's where it has one; ``docs/robots.md`` for the file)
-------------------------------------------------------------------------
q (n,)
    Generalised coordinates: every joint of the spanning tree with a coordinate (revolute angles,
    relative, rad; prismatic displacements, m), in file order; q_a (d,) the actuated ones, q_p (m,)
    the passive ones, m = 2 x (loop-closing joints) = the number of closure equations.
Phi(q) = 0 (m,)
    Loop closures: for each cut joint, p_child(q) - p_parent(q), the two points that must coincide.
x = f(q) (d,)
    Task coordinates: (x, y) of the task point, and phi, the angle of the task body (3-DOF robots).

Kinematics (Eq. 7 for any robot). Differentiating Phi(q) = 0 and f(q) = x::

    K qd = [0; xd],      K = [[Phi_a, Phi_p], [f_a, f_p]]  (n x n, columns in the order of q)
    K qdd = [0; xdd] - [gamma_Phi; gamma_f],   gamma = (d/dt [Phi_q; f_q]) qd

(gamma: the velocity-product accelerations, :func:`.tree.velocity_products`). Eliminating q_p,
qd_a = J xd with J = (K^-1)_(a, x), the rows of q_a and the columns of x. Of ``A t + B qd_a = 0``
(t = xd, the twist), defined up to a left factor, this package takes

    B = det(K) I_d,      A = -adj(K)_(a, x)  (= -det(K) J)

so that both stay finite everywhere (polynomials in the joints' sines and cosines). By Jacobi's
complementary-minor identity, det A = (-1)^d det(K)^(d-1) det(Phi_p):

* **Type 2** (direct) singularity: det Phi_p = 0 with K regular. Phi_p v_p = 0 (v_p unit) gives a
  motion qd = v_s = (0, v_p) with the actuators locked and the task twist t_s = f_p v_p != 0:
  A t_s = 0 (t_s spans ker A). The loop concerned is the loop whose closure rows carry the left
  kernel of Phi_p and whose joints move along v_p.
* **Type 1** (inverse) singularity: det K = 0 (B singular), K z = 0 with z_a != 0: the actuators
  move while x stays; the leg concerned is the actuated joint(s) with z_a != 0.

The indicators are the Hadamard ratios |det Phi_p| / prod_j ||col_j Phi_p|| and the same of K:
dimensionless, in [0, 1], 0 exactly on the singularity (for a five-bar the first is
|sin(theta_distal2 - theta_distal1)|, the alignment sine at P).

Dynamics (Eqs. 3-4 for any robot). The tree's generalised forces, per body b of mass m_b, centre
of mass c_b, axial inertia I_b about it, with g_vec the gravity vector in the plane::

    Q(q, qd, qdd) = M qdd + h - g = sum_b m_b J_cb^T (a_cb - g_vec) + I_b J_thb^T alpha_b

(:func:`.tree.generalized_forces`: the Jacobians J_cb, J_thb of each centre of mass and body angle,
a_cb = J_cb qdd + gamma_cb, alpha_b = J_thb qdd). The loops add the cut forces lam (m,) and the
actuators tau (d,), S the actuated-joint selector::

    S^T (tau - tau_f) + Phi_q^T lam = Q,   i.e.   Phi_p^T lam = Q_p,   tau = Q_a - Phi_a^T lam + tau_f

with tau_f = viscous qd_a + coulomb sign(qd_a), the friction of the actuated joints. This is the
paper's Eq. 3, tau = w_b - B^T lam, A^T lam = w_p, in joint space: lam is the force on the cut
joint's child (N; N m for none here, every cut being revolute).

Crossing a Type 2 singularity (Eqs. 5-6 for any robot). Multiplying by v_s = (0, v_p)::

    (Phi_p v_p)^T lam = v_p^T Q_p        (the actuators' and friction's terms drop out: S v_s = 0)

so a finite lam at det Phi_p = 0 needs the crossing residual v_s^T Q = v_p^T Q_p = 0 (the
condition t_s^T w = 0 of the task-space form, Briot and Arakelian 2008). At such an instant lam =
adj(Phi_p^T) Q_p / det(Phi_p) is 0/0 and its limit is taken in time (:mod:`.limits`): the motion's
Taylor series (x, xd, xdd, xddd, ...) gives q's series by solving K q_k = [0; x_k] - (F(q_<k))_k
order by order, then Q, Phi_p and the quotient as truncated series (``kernels.jets``: l'Hopital's
rule to the order of the zero; a zero of order k needs t_s^T w and its first k - 1 time derivatives
to vanish, and the motion up to x^(k+2), as the paper's robot has it in ``dynamics.crossing``).

How it is computed, and why: numpy over samples (time on the leading axis), a Python loop over
bodies and coordinates only. Positions by the tree's recursion, Jacobians from the joint
positions (e_z x (p - x_k)), velocity products by the forward recursion, Q by the Jacobian sum
above, then two stacked solves (K^-1 once, for qd and qdd; Phi_p^T for lam). No symbolic
generation: a robot file is read and run at once, and for the few bodies of a planar parallel
robot the batch of array operations already runs at a fraction of a microsecond per sample
(``benchmarks/bench_robots.py``: the five-bar against Pinocchio's per-sample KKT).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .assembly import Assembler, mode_signs
from .description import DET_PHI_P, RobotDescription, RobotFileError
from .linalg import lu_factor, lu_solve, pivot_order
from .tree import (
    Frames,
    Tree,
    frames,
    generalized_forces,
    point,
    point_jacobian,
    stack_jacobian,
    velocity_products,
)

__all__ = [
    "Model",
    "Kinematics",
    "SINGULAR_RATIO",
    "NEAR_RATIO",
    "hadamard_ratio",
    "adjugate",
    "det",
    "solve",
]

SINGULAR_RATIO = 1e-9
"""Hadamard ratio below which a sample counts as exactly singular (as ``singularities.SINGULAR_SINE``)."""

NEAR_RATIO = 0.1
"""Type 2 ratio below which the inverse dynamics gives the crossing residual (NaN farther away, where
no Type 2 singularity is near and v_p, the smallest singular vector of Phi_p, is no kernel)."""

_SUPPORT = 1e-6
"""Relative size above which a kernel vector's component counts (the loop or leg concerned)."""


@dataclass(frozen=True)
class Kinematics:
    """The matrices of q at N samples: Phi_q (N, m, n), f_q (N, d, n), K (N, n, n) (a view of Kt,
    (n, n, N), samples last) and the frames."""

    q: np.ndarray
    frames: Frames
    Phi_q: np.ndarray
    f_q: np.ndarray
    K: np.ndarray
    Kt: np.ndarray  # always given (Model.kinematics): K is a view of it


def det(M: np.ndarray) -> np.ndarray:
    """det M (N,) for M (N, k, k): written out for k <= 3 (LAPACK's per-matrix call costs more)."""
    k = M.shape[-1]
    if k == 1:
        return M[:, 0, 0].copy()
    if k == 2:
        return M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
    if k == 3:
        a = M
        return (
            a[:, 0, 0] * (a[:, 1, 1] * a[:, 2, 2] - a[:, 1, 2] * a[:, 2, 1])
            - a[:, 0, 1] * (a[:, 1, 0] * a[:, 2, 2] - a[:, 1, 2] * a[:, 2, 0])
            + a[:, 0, 2] * (a[:, 1, 0] * a[:, 2, 1] - a[:, 1, 1] * a[:, 2, 0])
        )
    return np.linalg.det(M)


def solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x (N, k) of M x = b for M (N, k, k): Cramer's rule written out for k <= 2, else LAPACK."""
    k = M.shape[-1]
    with np.errstate(all="ignore"):
        if k == 1:
            return b / M[:, 0]
        if k == 2:
            D = det(M)
            return np.stack(
                [
                    (b[:, 0] * M[:, 1, 1] - M[:, 0, 1] * b[:, 1]) / D,
                    (M[:, 0, 0] * b[:, 1] - b[:, 0] * M[:, 1, 0]) / D,
                ],
                axis=-1,
            )
        return np.linalg.solve(M, b[..., None])[..., 0]


def hadamard_ratio(M: np.ndarray, det_M=None) -> np.ndarray:
    """|det M| / prod_j ||M[:, j]||, (N,) for M (N, k, k): 0 singular, 1 orthogonal columns
    (``det_M`` when it is known, from a factorisation)."""
    norms = np.sqrt((M * M).sum(-2)).prod(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(norms > 0, np.abs(det(M) if det_M is None else det_M) / norms, 0.0)


def adjugate(M: np.ndarray) -> np.ndarray:
    """adj(M) (N, k, k) by the SVD, exact on singular matrices: M = U S V^T, adj M =
    det(U) det(V) V adj(S) U^T, adj(S) = diag(prod_(j != i) s_j)."""
    U, S, Vt = np.linalg.svd(M)
    k = S.shape[-1]
    others = np.stack([np.prod(np.delete(S, i, axis=-1), axis=-1) for i in range(k)], axis=-1)
    sign = np.linalg.det(U) * np.linalg.det(Vt)
    return sign[:, None, None] * np.einsum("nji,nj,nkj->nik", Vt, others, U)


class Model:
    """The general model of a robot description (module docstring); arrays (N, ...) in and out.

    Raises
    ------
    RobotFileError
        At construction: the robot cannot be assembled at its home pose, the closure Jacobian has
        rank < m there (a mobility that is not the number of actuators), or the home pose is
        singular.
    """

    def __init__(self, description: RobotDescription):
        self.description = d = description
        self.tree = tree = Tree(d)
        self.assembler = Assembler(tree)
        self.assembler.home_q = None
        home = np.asarray(d.home, dtype=float)[None]
        signs = mode_signs(d.mode("working"))
        try:
            q0 = self.assembler.inverse(home, signs)
        except InputError as exc:
            why = str(exc).removeprefix(f"{d.where()}: ")
            raise RobotFileError(f"{d.where()}: [home] the robot cannot be assembled there: {why}") from None
        self.home_q = q0[0]
        self.assembler.home_q = self.home_q
        kin = self.kinematics(q0)
        self.k_order = pivot_order(kin.K[0])
        """Row order of K's elimination (partial pivoting's at the home pose, :mod:`.linalg`)."""
        self.p_order = pivot_order(kin.Phi_q[0][:, tree.passive].T)
        rank = int(np.linalg.matrix_rank(kin.Phi_q[0], tol=1e-9 * max(1.0, np.abs(kin.Phi_q[0]).max())))
        if rank < tree.m:
            raise RobotFileError(
                f"{d.where()}: joints: the closure Jacobian has rank {rank} < {tree.m} at the home pose: "
                f"{tree.m - rank} closure equation(s) are redundant, the mobility is n - {rank} = "
                f"{tree.n - rank}, "
                f"not the {tree.d} actuators"
            )
        t2 = hadamard_ratio(kin.Phi_q[:, :, tree.passive])[0]
        t1 = hadamard_ratio(kin.K)[0]
        if t2 < 1e-6 or t1 < 1e-6:
            kind = "Type 2 (direct)" if t2 < 1e-6 else "Type 1 (inverse)"
            raise RobotFileError(
                f"{d.where()}: [home] is at a {kind} singularity: choose a regular home pose"
            )
        names = list(dict.fromkeys(n for m in d.working_modes + d.assembly_modes for n, _ in m.signs))
        values = self.assembler.mode_values(q0, names)[0]
        self.home_modes = {name: int(np.sign(v)) for name, v in zip(names, values, strict=True)}
        default = d.mode("assembly")
        for name, sign in default.signs if default is not None else ():
            if default is not None and self.home_modes[name] != sign:
                raise RobotFileError(
                    f"{d.where()}: assembly_modes.{default.name}.{name} = {sign:+d} is not the home pose's: "
                    "the default assembly mode must be the one at [home], where "
                    f"{'det Phi_p' if name == DET_PHI_P else f'sin at joint {name!r}'} has the sign "
                    f"{self.home_modes[name]:+d}"
                )

    # --- geometry --------------------------------------------------------------------------------
    def inverse_geometry(self, x, *, working: str | None = None, near=None) -> np.ndarray:
        """q (N, n) at task poses x (N, d) in a working mode (name; default the file's)."""
        return self.assembler.inverse(
            np.asarray(x, dtype=float), mode_signs(self.description.mode("working", working)), near=near
        )

    def direct_geometry(self, qa, *, assembly: str | None = None, near=None) -> tuple[np.ndarray, np.ndarray]:
        """(q (N, n), x (N, d)) at actuated joints qa (N, d) in an assembly mode (name; default the
        file's)."""
        q = self.assembler.direct(
            np.asarray(qa, dtype=float), mode_signs(self.description.mode("assembly", assembly)), near=near
        )
        return q, self.task(q)

    def task(self, q) -> np.ndarray:
        """x = f(q) (N, d): the task point (m) and, for a 3-DOF robot, phi (rad, as the joints sum)."""
        tree = self.tree
        f = frames(tree, q.T)
        cols = list(point(f, tree.task_body, tree.task_point))
        if tree.angle_body is not None:
            cols.append(f.theta[tree.angle_body])
        return np.stack([np.broadcast_to(c, (len(q),)) for c in cols], axis=-1)

    def closures(self, q) -> np.ndarray:
        """Phi(q) (N, m), m."""
        tree = self.tree
        f = frames(tree, q.T)
        rows = []
        for _, pb, pr, cb, cr in tree.cuts:
            (xc, yc), (xp, yp) = point(f, cb, cr), point(f, pb, pr)
            rows += [xc - xp, yc - yp]
        return np.stack(rows, axis=-1) if rows else np.zeros((len(q), 0))

    def mode_sines(self, q, names) -> np.ndarray:
        """sin of the relative angle at each named revolute joint, (N, len(names)); for the name
        ``det_Phi_p``, det Phi_p over its columns' norms (signed): the values whose signs are a mode."""
        return self.assembler.mode_values(q, names)

    # --- kinematics ------------------------------------------------------------------------------
    def kinematics(self, q) -> Kinematics:
        """Phi_q, f_q and K = [Phi_q; f_q] at q (N, n); K is built samples last, (n, n, N), and
        viewed as (N, n, n)."""
        tree = self.tree
        q = np.asarray(q, dtype=float)
        N = len(q)
        f = frames(tree, np.ascontiguousarray(q.T))
        rows = []
        for _, pb, pr, cb, cr in tree.cuts:
            (jcx, jcy), (jpx, jpy) = point_jacobian(tree, f, cb, cr), point_jacobian(tree, f, pb, pr)
            rows += [
                [a - b for a, b in zip(jcx, jpx, strict=True)],
                [a - b for a, b in zip(jcy, jpy, strict=True)],
            ]
        rows += list(point_jacobian(tree, f, tree.task_body, tree.task_point))
        if tree.angle_body is not None:
            rows.append([float(v) for v in tree.angular[tree.angle_body]])
        Kt = np.zeros((tree.n, tree.n, N))
        for i, row in enumerate(rows):
            for k, v in enumerate(row):
                if not (isinstance(v, float) and v == 0.0):
                    Kt[i, k] = v
        K = np.moveaxis(Kt, -1, 0)
        return Kinematics(q, f, K[:, : tree.m], K[:, tree.m :], K, Kt)

    def velocity_products(self, kin: Kinematics, qd) -> np.ndarray:
        """[gamma_Phi; gamma_f] (N, n): the accelerations of Phi and f at qdd = 0."""
        tree, f = self.tree, kin.frames
        w, gx, gy = velocity_products(tree, f, kin.q.T, qd.T)

        def acc(b, r):
            c, s = f.c[b], f.s[b]
            w2 = w[b] * w[b]
            return gx[b] - w2 * (c * r[0] - s * r[1]), gy[b] - w2 * (s * r[0] + c * r[1])

        rows = []
        for _, pb, pr, cb, cr in tree.cuts:
            (ac_x, ac_y), (ap_x, ap_y) = acc(cb, cr), acc(pb, pr)
            rows += [ac_x - ap_x, ac_y - ap_y]
        rows += list(acc(tree.task_body, tree.task_point))
        if tree.angle_body is not None:
            rows.append(np.zeros(len(qd)))
        return np.stack([np.broadcast_to(r, (len(qd),)) for r in rows], axis=-1)

    def factor(self, kin: Kinematics):
        """The LU factors of K (:func:`.linalg.lu_factor`), for :meth:`joint_rates` and
        :meth:`joint_accelerations`; their ``det`` is det K."""
        return lu_factor(kin.Kt, self.k_order, samples_last=True)

    def joint_rates(self, kin: Kinematics, xd, lu=None) -> np.ndarray:
        """qd (N, n) from K qd = [0; xd]."""
        lu = self.factor(kin) if lu is None else lu
        rhs = np.zeros((len(xd), self.tree.n))
        rhs[:, self.tree.m :] = xd
        return lu_solve(lu, rhs)

    def joint_accelerations(self, kin: Kinematics, qd, xdd, lu=None) -> np.ndarray:
        """qdd (N, n) from K qdd = [0; xdd] - gamma."""
        lu = self.factor(kin) if lu is None else lu
        rhs = -self.velocity_products(kin, qd)
        rhs[:, self.tree.m :] += xdd
        return lu_solve(lu, rhs)

    def matrices(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of A t + B qd_a = 0, each (N, d, d): B = det(K) I, A = -adj(K)_(a, x)."""
        tree = self.tree
        adj = adjugate(kin.K)
        A = -adj[:, tree.actuated][:, :, tree.m :]
        B = det(kin.K)[:, None, None] * np.eye(tree.d)
        return A, B

    def type2(self, kin: Kinematics):
        """(ratio (N,), v_p (N, m), t_s (N, d), loops (N, loops) bool): the Type 2 indicator, the
        kernel of Phi_p (its smallest singular vector; exact on the singularity), t_s = f_p v_p and
        the loop(s) concerned."""
        tree = self.tree
        Pp = kin.Phi_q[:, :, tree.passive]
        ratio = hadamard_ratio(Pp)
        U, S, Vt = np.linalg.svd(Pp)
        v = Vt[:, -1, :]
        u = U[:, :, -1]
        t_s = np.einsum("nij,nj->ni", kin.f_q[:, :, tree.passive], v)
        moving = np.abs(v) > _SUPPORT * np.abs(v).max(-1, keepdims=True)  # (N, m) passive joints along v_p
        loops = np.zeros((len(v), len(tree.cuts)), dtype=bool)
        for i, members in enumerate(self._loop_members()):
            carried = np.linalg.norm(u[:, 2 * i : 2 * i + 2], axis=-1) > _SUPPORT
            loops[:, i] = carried & moving[:, members].any(-1)
        return ratio, v, t_s, loops

    def type1(self, kin: Kinematics):
        """(ratio (N,), legs (N, d) bool): the Type 1 indicator and the actuated joints that move in
        the kernel of K."""
        ratio = hadamard_ratio(kin.K)
        z = np.linalg.svd(kin.K)[2][:, -1, :]
        za = np.abs(z[:, self.tree.actuated])
        return ratio, za > _SUPPORT * np.maximum(za.max(-1, keepdims=True), 1e-300)

    def _loop_members(self) -> list[np.ndarray]:
        """Per loop, the indices in q_p of the passive joints on its cycle."""
        tree = self.tree
        where = {k: i for i, k in enumerate(tree.passive)}
        out = []
        for _, pb, _, cb, _ in tree.cuts:
            on = set(tree.path[pb].tolist()) ^ set(tree.path[cb].tolist())
            out.append(np.array(sorted(where[k] for k in on if k in where), dtype=int))
        return out

    # --- dynamics --------------------------------------------------------------------------------
    def generalized_forces(self, kin: Kinematics, qd, qdd) -> np.ndarray:
        """Q = M qdd + h - g (N, n) of the tree."""
        return generalized_forces(self.tree, kin.frames, kin.q, qd, qdd)

    @property
    def has_friction(self) -> bool:
        """Any actuated joint with viscous or Coulomb friction."""
        return any(j.viscous or j.coulomb for j in self.description.actuated)

    def friction(self, qd_a) -> np.ndarray:
        """tau_f = viscous qd_a + coulomb sign(qd_a) (N, d), N m (N)."""
        acts = self.description.actuated
        visc = np.array([j.viscous for j in acts])
        coul = np.array([j.coulomb for j in acts])
        return visc * qd_a + coul * np.sign(qd_a)

    def multipliers(self, kin: Kinematics, Q) -> tuple[np.ndarray, np.ndarray]:
        """(lam (N, m), tau without friction (N, d)) from Phi_p^T lam = Q_p, tau = Q_a - Phi_a^T lam."""
        tree = self.tree
        Pp = kin.Phi_q[:, :, tree.passive]
        lam = solve(np.swapaxes(Pp, 1, 2), Q[:, tree.passive])
        tau = Q[:, tree.actuated] - np.einsum("nia,ni->na", kin.Phi_q[:, :, tree.actuated], lam)
        return lam, tau

    def kinetic_energy(self, kin: Kinematics, qd) -> np.ndarray:
        """T = sum_b (m_b |v_cb|^2 + I_b omega_b^2) / 2 (N,), J, from each body's own velocity."""
        tree = self.tree
        T = np.zeros(len(qd))
        for link in tree.massive:
            J = stack_jacobian(point_jacobian(tree, kin.frames, link.body, link.com), len(qd))
            v = np.einsum("nik,nk->ni", J, qd)
            w = qd @ tree.angular[link.body]
            T += 0.5 * (link.mass * (v * v).sum(-1) + link.inertia * w * w)
        return T

    def potential_energy(self, kin: Kinematics) -> np.ndarray:
        """V = -sum_b m_b g_vec . c_b (N,), J."""
        tree = self.tree
        V = np.zeros(len(kin.q))
        for link in tree.massive:
            cx, cy = point(kin.frames, link.body, link.com)
            V -= link.mass * (tree.gravity[0] * cx + tree.gravity[1] * cy)
        return V

    @property
    def size(self) -> float:
        """The robot's length scale (m): its largest point or centre of mass from a body's origin."""
        return self.assembler.size


_ = math
