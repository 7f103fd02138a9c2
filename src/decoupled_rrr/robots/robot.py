"""``Robot``: any planar parallel robot from its file, with the same methods for every robot.

:func:`load_robot` reads a robot file (``docs/robots.md``) into a :class:`Robot` on the general
model (:mod:`decoupled_rrr.robots.model`). A robot that is the paper's
(``examples/robots/decoupled_3rrr.toml``, or
any file :func:`.paper.robot_from_design` writes, gravity zero) runs its inverse dynamics on the
hand-derived kernels of :mod:`decoupled_rrr.dynamics` (its fast path, ``Robot.fast_path``); a test
holds the two equal to 1e-10. Arrays: samples on the leading axis, ``(N, d)`` for task motions;
one sample is the same call without it.

Examples
--------
>>> from pathlib import Path
>>> robot = load_robot(Path(__file__).parents[3] / "examples" / "robots" / "scherbot.toml")
>>> robot.name, robot.task_names, robot.actuated_names
('scherbot', ('x', 'y'), ('q11', 'q12'))
>>> r = robot.inverse_dynamics([0.06, 0.08], [0.0, 0.0], [0.0, 0.0])   # holding P against gravity
>>> [round(float(t), 4) for t in r.tau]                                  # N m
[0.4759, -0.4759]
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import checks
from ..display import html_table, numbers, short_repr
from ..errors import InputError, SingularityWarning
from .description import RobotDescription
from .limits import singular_limit
from .linalg import lu_factor, lu_solve
from .model import NEAR_RATIO, SINGULAR_RATIO, Model, hadamard_ratio, solve
from .paper import design_of
from .robot_file import read_description

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["Robot", "RobotDynamics", "JointMotion", "load_robot"]


@dataclass(frozen=True)
class JointMotion:
    """Every tree joint's motion: q (rad or m), qd, qdd, each (..., n) in the order of
    ``Robot.coordinate_names``."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True, repr=False)
class RobotDynamics:
    """Inverse dynamics of a robot along a task motion (:meth:`Robot.inverse_dynamics`).

    Attributes
    ----------
    tau : ndarray, shape (..., d)
        Actuator efforts (N m, or N for a prismatic actuator), friction included, in the order of
        the file's actuated joints; inf where ``crossable`` is False.
    q_a, qd_a, qdd_a : ndarray, shape (..., d)
        The actuated joints' motion.
    singular : ndarray of bool, shape (...)
        At a Type 2 singularity (det Phi_p = 0).
    crossable : ndarray of bool, shape (...)
        tau finite: False at a singular sample that violates the crossing condition (or needs
        more derivatives of the motion), or at a Type 1 singularity.
    lam : ndarray, shape (..., m), or None
        Cut forces of the general model (N, on each cut joint's child); None from a fast path.
    q, qd, qdd : ndarray, shape (..., n), or None
        Every tree joint's motion (general model); None from a fast path.
    residual : ndarray, shape (...), or None
        The crossing residual v_s^T Q = v_p^T Q_p (v_p the unit kernel of Phi_p), N m or N: zero
        where a Type 2 singularity can be crossed; NaN away from one (Type 2 ratio >= 0.1, where
        no kernel is near); None from a fast path.
    type2 : ndarray, shape (...), or None
        The Type 2 indicator, |det Phi_p| over the product of its columns' norms (0 singular).
    """

    tau: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    qdd_a: np.ndarray
    singular: np.ndarray
    crossable: np.ndarray
    lam: np.ndarray | None = None
    q: np.ndarray | None = None
    qd: np.ndarray | None = None
    qdd: np.ndarray | None = None
    residual: np.ndarray | None = None
    type2: np.ndarray | None = None

    def _rows(self):
        tau = np.asarray(self.tau).reshape(-1, np.shape(self.tau)[-1])
        finite = np.isfinite(tau).all(-1)
        peak = numbers(np.abs(tau[finite]).max(0), "N m") if finite.any() else "none finite"
        return [
            ("samples", str(len(tau))),
            ("peak |tau|", peak),
            ("singular samples", str(int(np.sum(self.singular)))),
            ("samples with tau infinite", str(int((~finite).sum()))),
        ]

    def __repr__(self) -> str:
        return short_repr("RobotDynamics", [], "; ".join(f"{k} = {v}" for k, v in self._rows()))

    def _repr_html_(self) -> str:
        return html_table("RobotDynamics", self._rows())


class Robot:
    """A planar parallel robot: its description, its general model and (if any) a fast path.

    Parameters
    ----------
    description : RobotDescription
    """

    def __init__(self, description: RobotDescription):
        self.description = description
        self.model = Model(description)
        design = design_of(description) if not any(description.gravity) else None
        self.design = design
        """The paper's :class:`~decoupled_rrr.design.Design` when this robot is it (its fast path),
        else None."""

    # --- names -----------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """The robot's name (``[robot] name`` of its file)."""
        return self.description.name

    @property
    def dof(self) -> int:
        """Degrees of freedom d: the number of task coordinates and of actuators."""
        return self.description.dof

    @property
    def task_names(self) -> tuple[str, ...]:
        """The task coordinates' names, in order: ``('x', 'y')`` or ``('x', 'y', 'phi')``."""
        return self.description.task.names

    @property
    def actuated_names(self) -> tuple[str, ...]:
        """The actuated joints' names in the file's order (the order of ``tau1, tau2, ...``)."""
        return tuple(j.name for j in self.description.actuated)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """Every tree joint's name with a coordinate, in the order of q (n,)."""
        return self.model.tree.coordinates

    @property
    def loop_names(self) -> tuple[str, ...]:
        """The loop-closing (cut) joints' names, one per closed loop."""
        return tuple(j.name for j in self.description.loops)

    @property
    def fast_path(self) -> str | None:
        """The name of the fast path the inverse dynamics runs on, or None (the general model)."""
        return "the paper's kernels (decoupled_rrr.dynamics)" if self.design is not None else None

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, {self.dof} DOF, actuated {', '.join(self.actuated_names)})"

    # --- helpers ---------------------------------------------------------------------------------
    def _samples(self, name, v, shape=None, limit=None) -> np.ndarray:
        a = checks.samples(name, v, self.dof, limit=limit)
        if shape is not None and a.shape != shape:
            raise InputError(f"{name} must have the shape of x, {shape}, got {a.shape}")
        return a

    @staticmethod
    def _out(a, single):
        return a[0] if single else a

    # --- geometry and kinematics -----------------------------------------------------------------
    def inverse_geometry(self, x: ArrayLike, *, working: str | None = None) -> np.ndarray:
        """Every tree joint q (..., n) at task poses x (..., d), in a working mode (its name; default
        the file's)."""
        x = self._samples("x", x)
        X = x.reshape(-1, self.dof)
        return self.model.inverse_geometry(X, working=working).reshape(x.shape[:-1] + (-1,))

    def direct_geometry(
        self, q_a: ArrayLike, *, assembly: str | None = None, near: ArrayLike | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q (..., n), x (..., d)) at actuated joints q_a (..., d), in an assembly mode (its name;
        default the file's); ``near`` (..., n) seeds the numeric solution where there is no closed form."""
        qa = self._samples("q_a", q_a)
        QA = qa.reshape(-1, self.dof)
        nr = None if near is None else np.asarray(near, dtype=float).reshape(-1, self.model.tree.n)
        q, x = self.model.direct_geometry(QA, assembly=assembly, near=nr)
        return q.reshape(qa.shape[:-1] + (-1,)), x.reshape(qa.shape)

    def joint_motion(
        self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike, *, working: str | None = None
    ) -> JointMotion:
        """q, qd, qdd (..., n) of every tree joint along a task motion (Eq. 7: K qd = [0; xd],
        K qdd = [0; xdd] - gamma)."""
        x = self._samples("x", x)
        X, Xd, Xdd = (
            self._samples(n, v, x.shape).reshape(-1, self.dof)
            for n, v in (("x", x), ("xd", xd), ("xdd", xdd))
        )
        m = self.model
        kin = m.kinematics(m.inverse_geometry(X, working=working))
        lu = m.factor(kin)
        qd = m.joint_rates(kin, Xd, lu)
        qdd = m.joint_accelerations(kin, qd, Xdd, lu)
        shape = x.shape[:-1] + (-1,)
        return JointMotion(kin.q.reshape(shape), qd.reshape(shape), qdd.reshape(shape))

    def kinematic_matrices(
        self, x: ArrayLike, *, working: str | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of A t + B qd_a = 0 at task poses x, each (..., d, d): B = det(K) I,
        A = -adj(K)_(a, x) (:mod:`decoupled_rrr.robots.model`)."""
        x = self._samples("x", x)
        kin = self.model.kinematics(self.model.inverse_geometry(x.reshape(-1, self.dof), working=working))
        A, B = self.model.matrices(kin)
        shape = x.shape[:-1] + (self.dof, self.dof)
        return A.reshape(shape), B.reshape(shape)

    def singularities(self, x: ArrayLike, *, working: str | None = None) -> dict:
        """Type 1 and Type 2 indicators at task poses x (..., d), and what they concern.

        Returns a dict: ``type2`` (...), the Hadamard ratio of Phi_p (0 singular); ``t_s`` (..., d),
        f_p v_p (v_p the unit kernel of Phi_p; along the leading axis of x (N, d), a motion, its
        sign is kept continuous from the first sample); ``loops`` (..., loops) bool, the loop(s)
        concerned (``Robot.loop_names``);
        ``type1`` (...), the ratio of K; ``legs`` (..., d) bool, the actuated joints concerned.
        """
        x = self._samples("x", x)
        kin = self.model.kinematics(self.model.inverse_geometry(x.reshape(-1, self.dof), working=working))
        r2, _, t_s, loops = self.model.type2(kin)
        r1, legs = self.model.type1(kin)
        lead = x.shape[:-1]
        if x.ndim == 2 and len(t_s) > 1:  # along a motion: the sign of t_s kept continuous
            flip = np.einsum("ni,ni->n", t_s[1:], t_s[:-1]) < 0
            t_s = t_s * np.concatenate([[1.0], np.cumprod(np.where(flip, -1.0, 1.0))])[:, None]
        return {
            "type2": r2.reshape(lead),
            "t_s": t_s.reshape(lead + (-1,)),
            "loops": loops.reshape(lead + (-1,)),
            "type1": r1.reshape(lead),
            "legs": legs.reshape(lead + (-1,)),
        }

    # --- dynamics --------------------------------------------------------------------------------
    def inverse_dynamics(
        self,
        x: ArrayLike,
        xd: ArrayLike,
        xdd: ArrayLike,
        *,
        xddd: ArrayLike | None = None,
        xdddd: ArrayLike | None = None,
        working: str | None = None,
        fast: bool = True,
        condition_tol: float = 1e-7,
    ) -> RobotDynamics:
        """Actuator efforts along a task motion, gravity and friction included (Eqs. 3-4, any robot).

        Parameters
        ----------
        x, xd, xdd : array_like, shape (..., d)
            Task pose (m, rad), its rate and acceleration.
        xddd, xdddd : array_like, shape (..., d), optional
            Jerk and snap: the finite limit of tau at a sample exactly on a Type 2 singularity
            needs the jerk (a crossing at non-zero speed) or the snap too (a motion that stops on it).
        working : str, optional
            The working mode's name (default the file's).
        fast : bool
            Use the robot's fast path if it has one (default); False runs the general model.
        condition_tol : float
            A singular sample is crossable where the crossing residual and its needed derivatives
            are below this times their size (``kernels.jets``).
        """
        if type(condition_tol) is not float or not 0.0 < condition_tol < 1.0:  # as the paper's model
            condition_tol = checks.number("condition_tol", condition_tol, above=0, below=1)
        x = self._samples("x", x)
        single = x.ndim == 1
        big = checks.MAX_MAGNITUDE  # the model squares rates: larger ones overflow (as the paper's model)
        X, Xd, Xdd = (
            self._samples(n, v, x.shape, big).reshape(-1, self.dof)
            for n, v in (("x", x), ("xd", xd), ("xdd", xdd))
        )
        higher = [
            self._samples(n, v, x.shape, big).reshape(-1, self.dof)
            for n, v in (("xddd", xddd), ("xdddd", xdddd))
            if v is not None
        ]
        if xdddd is not None and xddd is None:
            raise InputError("xdddd (the snap) needs xddd (the jerk) as well")
        if fast and self.design is not None and working is None:
            out = self._paper(X, Xd, Xdd, higher, condition_tol)
        else:
            out = self._general(X, Xd, Xdd, higher, working, condition_tol)
        if single:
            first: dict[str, Any] = {k: (None if v is None else v[0]) for k, v in out.__dict__.items()}
            out = RobotDynamics(**first)
        return out

    def _paper(self, X, Xd, Xdd, higher, condition_tol) -> RobotDynamics:
        from ..dynamics import inverse_dynamics

        kw = dict(zip(("xddd", "xdddd"), higher, strict=False))
        r = inverse_dynamics(self.design, X, Xd, Xdd, condition_tol=condition_tol, **kw)
        tau = r.tau + self.model.friction(r.qd) if self.model.has_friction else r.tau
        return RobotDynamics(
            tau=tau, q_a=r.q, qd_a=r.qd, qdd_a=r.qdd, singular=r.singular, crossable=r.crossable
        )

    def _general(self, X, Xd, Xdd, higher, working, condition_tol) -> RobotDynamics:
        m, tree = self.model, self.model.tree
        q = m.inverse_geometry(X, working=working)
        kin = m.kinematics(q)
        lu = m.factor(kin)
        r1 = hadamard_ratio(kin.K, lu.det)
        ok = r1 >= SINGULAR_RATIO
        qd = m.joint_rates(kin, Xd, lu)
        qdd = m.joint_accelerations(kin, qd, Xdd, lu)
        if not ok.all():  # Type 1: tau is inf there; keep the arithmetic finite
            qd[~ok], qdd[~ok] = 0.0, 0.0
        Q = m.generalized_forces(kin, qd, qdd)
        Ppt = kin.Kt[: tree.m][:, tree.passive]  # (m, m, N): Phi_p, samples last
        if tree.m <= 2:
            Pp = kin.Phi_q[:, :, tree.passive]
            r2 = hadamard_ratio(Pp)
            singular = r2 < SINGULAR_RATIO
            safe = np.where(singular[:, None, None], np.eye(tree.m), Pp)
            lam = solve(np.swapaxes(safe, 1, 2), Q[:, tree.passive])
        else:
            plu = lu_factor(np.swapaxes(Ppt, 0, 1), m.p_order, samples_last=True)  # Phi_p^T
            r2 = hadamard_ratio(np.moveaxis(Ppt, -1, 0), plu.det)
            singular = r2 < SINGULAR_RATIO
            lam = lu_solve(plu, Q[:, tree.passive])
            lam[singular] = 0.0
            Pp = np.moveaxis(Ppt, -1, 0)
        QaT = np.ascontiguousarray(Q[:, tree.actuated].T)
        lamT = np.ascontiguousarray(lam.T)
        PaT = kin.Kt[: tree.m][:, tree.actuated]  # (m, d, N)
        tau = (QaT - (PaT * lamT[:, None]).sum(0)).T
        residual = np.full(len(X), np.nan)
        near = np.nonzero(r2 < NEAR_RATIO)[0]
        if len(near):  # v_s^T Q = v_p^T Q_p, v_p the unit kernel of Phi_p (its smallest singular vector)
            v_p = np.linalg.svd(Pp[near])[2][:, -1, :]
            residual[near] = np.einsum("ni,ni->n", v_p, Q[near][:, tree.passive])
        fix = np.nonzero(singular & ok)[0]
        crossable = ok.copy()
        if len(fix):
            motion = np.stack([X[fix], Xd[fix], Xdd[fix], *[h[fix] for h in higher]])
            at_rest = ~np.any(motion[1:] != 0, axis=(0, 2))
            limit = singular_limit(m, q[fix], motion, condition_tol=condition_tol)
            good = at_rest | (limit.resolved == 1)
            lam[fix], tau[fix] = limit.lam, limit.tau
            rest = fix[at_rest]
            if len(rest):  # at rest on the singularity: the static load, lam by least squares
                lam[rest], tau[rest] = self._static(kin, Q, rest)
            crossable[fix[~good]] = False
        tau = tau + m.friction(qd[:, tree.actuated])
        if not crossable.all():
            tau[~crossable] = np.inf
            lam[~crossable] = np.inf
            n = int(np.argmax(~crossable))
            why = (
                "a Type 1 singularity"
                if not ok[n]
                else f"a Type 2 singularity whose crossing residual {residual[n]:.3g} is not zero "
                "(or needs more derivatives of the motion: give xddd, xdddd)"
            )
            warnings.warn(
                SingularityWarning(
                    f"tau is infinite at {int((~crossable).sum())} sample(s), first at sample {n}: {why}"
                ),
                stacklevel=3,
            )
        return RobotDynamics(
            tau=tau,
            q_a=q[:, tree.actuated],
            qd_a=qd[:, tree.actuated],
            qdd_a=qdd[:, tree.actuated],
            singular=singular,
            crossable=crossable,
            lam=lam,
            q=q,
            qd=qd,
            qdd=qdd,
            residual=residual,
            type2=r2,
        )

    def _static(self, kin, Q, rest):
        """(lam, tau) at singular samples at rest: the static load Q (gravity) carried by the
        least-squares cut forces (finite where the gravity residual vanishes too)."""
        tree = self.model.tree
        lam, tau = np.empty((len(rest), tree.m)), np.empty((len(rest), tree.d))
        for i, n in enumerate(rest):  # only the samples exactly at rest on a singularity
            Pp, Pa = kin.Phi_q[n][:, tree.passive], kin.Phi_q[n][:, tree.actuated]
            lam[i] = np.linalg.lstsq(Pp.T, Q[n, tree.passive], rcond=None)[0]
            tau[i] = Q[n, tree.actuated] - Pa.T @ lam[i]
        return lam, tau

    def crossing_residual(
        self, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike, *, working: str | None = None
    ) -> np.ndarray:
        """v_s^T Q = v_p^T Q_p (...): zero where a Type 2 singularity can be crossed with finite efforts."""
        with warnings.catch_warnings():  # tau is inf where the residual is not zero: that is the answer here
            warnings.simplefilter("ignore", SingularityWarning)
            r = self.inverse_dynamics(x, xd, xdd, working=working, fast=False)
        return cast(np.ndarray, r.residual)  # the general model (fast=False) always gives it


def load_robot(path: str | os.PathLike) -> Robot:
    """The :class:`Robot` of a robot file (``docs/robots.md``); a bad file raises one
    :class:`~decoupled_rrr.robots.description.RobotFileError` line naming the key."""
    return Robot(read_description(path))
