"""Plans of a 3-DOF task whose point and angle follow separate time laws (``[angle] law = "own"``),
and the point's crossing rule on one law (``[crossing] rule = "today"``).

The paper's planner moves C along its path by one law s(t) and phi by another (``planning.plan``,
``planning.fivebar``); this is that model for any robot from a file. The task is

    x(t) = (p(sigma_p(t)), phi_start + phi_delta sigma_phi(t)),

p the task point's path (:class:`.robot_spec.TaskPath`), both parameters in [0, 1]. Both laws start
as today's rest-to-rest 7th-degree law over the duration (Eq. 8; the point at rest at each polyline
vertex, at T times its share of the length as ``CPath.bounds``; C may turn back within a piece, as
``plan_motion``'s may, but not leave it). Each Type 2 crossing of that motion gets the
crossing condition t_s^T w = 0 (Eqs. 5-6) on the law whose acceleration the residual reads most:
r = r_0 + c_p sdd_p + c_phi sdd_phi (r affine in xdd), both parameters dimensionless, so |c_phi| >=
|c_p| gives the angle's law the knot, else the point's. On the paper's robot leg 3's crossings (loop
B3, t_s = (0, 0, 1)) go to the angle and the five-bar's (loop C) to the point, as there:

* **angle crossings** (Eq. 9 on sigma_phi): knots at T k / (n + 1); sigma_phi there the root of
  det Phi_p at the point's pose then (the one nearest the reference crossing's); its speed the
  crossing rule's, rate (sigma_k - sigma_(k-1)); its acceleration from the condition with the
  point's state; jerk 0;
* **point crossings** (``fivebar.shape_path``'s rule on sigma_p): found on the motion with the
  shaped angle law; a knot at each with today's sigma_p, speed and jerk and the acceleration from the
  condition with the angle's state. Today's point law is kept (all four derivatives) at its rests
  and at the angle's knots, so the angle's conditions keep the point's state they read.

C^3 Hermite pieces (``laws.PhiLaw.hermite``) join the knots. ``[crossing] point_min_speed`` raises
a point crossing's speed so that the point crosses at least that fast along the unit point part of
t_s (``fivebar.raised_speeds``'s rule; refused where the path crosses perpendicular to it).

``[crossing] rule = "today"`` (any robot, one sigma for the whole task) gives every crossing the
point's rule: a knot where today's law crosses, today's speed and jerk, the acceleration from the
condition; a 2-DOF five-bar from a file crossing its own singularity gets the paper planner's
five-bar treatment that way.

On the paper's robot (``examples/robots/decoupled_3rrr.toml``) two laws give ``plan_motion``'s plans
of ``examples/fivebar_crossing.toml`` and ``fivebar_crossing_fast.toml`` to 1e-10
(``tests/test_robot_plans.py``).
"""

from __future__ import annotations

import time as _time
import warnings

import numpy as np

from ..errors import SingularityError, SingularityWarning
from .laws import PhiLaw
from .robot_crossings import (
    SEARCH_SAMPLES,
    assembly_modes,
    illinois_roots,
    residual_at,
    signed_type2,
    time_crossings,
)
from .robot_laws import (
    effort_limits,
    peaks,
    point_path,
    sample_times,
    sigma_derivatives,
    task_motion,
    two_law_motion,
)
from .robot_result import RobotCrossing, sampled_plan
from .robot_spec import RobotMethod, RobotPlanSpec, TaskPath

__all__ = ["plan_two_laws", "two_law_motion", "point_path"]
"""``two_law_motion`` and ``point_path`` live in :mod:`decoupled_rrr.planning.robot_laws` (the
task motion of laws, which the plan reads too); named here too for callers."""


def _rest_law(knots, sigma) -> PhiLaw:
    data = np.zeros((len(knots), 4))
    data[:, 0] = sigma
    return PhiLaw.hermite(np.asarray(knots, dtype=float), data)


def _solve(robot, x, xd, xdd, direction) -> np.ndarray:
    """sdd (k,) with t_s^T w = 0 at x, xd, xdd + sdd direction (each (k, 3)): r is affine in xdd."""
    r0 = residual_at(robot, x, xd, xdd)[0]
    r1 = residual_at(robot, x, xd, xdd + direction)[0]
    return -r0 / (r1 - r0)


def _angle_root(robot, path: TaskPath, point, near: float) -> float:
    """sigma_phi where det Phi_p vanishes with the task point at ``point`` (2,), nearest ``near``."""
    from ..robots.model import det

    assert path.phi_start is not None and path.phi_delta is not None

    def D(v):
        v = np.atleast_1d(v)
        x = np.column_stack([np.broadcast_to(point, (len(v), 2)), path.phi_start + path.phi_delta * v])
        kin = robot.model.kinematics(robot.model.inverse_geometry(x))
        return det(kin.Phi_q[:, :, robot.model.tree.passive])

    grid = np.linspace(0.0, 1.0, 4 * SEARCH_SAMPLES)
    d = D(grid)
    change = np.nonzero(d[:-1] * d[1:] < 0)[0]
    if not len(change):
        raise SingularityError(
            f"robot {robot.name!r}: no angle crosses the Type 2 singularity with the task point at "
            f"{np.round(point, 6).tolist()} (the angle's crossing moved off its range): change the duration"
        )
    roots = np.array([illinois_roots(D, grid[[k]], grid[[k + 1]], d[[k]], d[[k + 1]])[0] for k in change])
    return float(roots[np.argmin(np.abs(roots - near))])


def _pad(a, d: int) -> np.ndarray:
    out = np.zeros((len(a), d))
    out[:, : a.shape[1]] = a
    return out


def _raised(robot, pp: TaskPath, S, A, min_speed: float) -> np.ndarray:
    """The point law's speeds sd_p (k,) at its crossings (S: sigma_p and its rates there, (4, k); A:
    the task motion there, (3, k, 3)), raised where needed so that the point crosses at least
    ``min_speed`` (m/s) fast along n, the unit point part of t_s: |dp/dsigma . n| sd_p >= min_speed
    (``fivebar.raised_speeds``'s rule)."""
    dp = pp.evaluate(S[0])[1][:, :2]
    t_s = residual_at(robot, A[0], np.zeros_like(A[0]), np.zeros_like(A[0]))[2][:, :2]
    n = t_s / np.linalg.norm(t_s, axis=-1, keepdims=True)
    along = np.abs(np.einsum("ij,ij->i", n, dp)) / np.linalg.norm(dp, axis=-1)
    if np.any(along < 1e-6):
        k = int(np.argmin(along))
        raise SingularityError(
            f"robot {robot.name!r}: the task point crosses the Type 2 singularity at x = "
            f"{np.round(A[0, k], 6).tolist()} moving perpendicular to t_s = {np.round(t_s[k], 6).tolist()} "
            f"(|cos| = {along[k]:.2g}): crossing.point_min_speed cannot be met along t_s; remove it"
        )
    need = min_speed / (along * np.linalg.norm(dp, axis=-1))
    return np.where(np.abs(S[1]) < need, np.copysign(need, S[1]), S[1])


def _check_forwards(
    robot, law: PhiLaw, T: float, samples: int, rests, sigma_rests, *, monotone: bool
) -> None:
    """Refuse a point law that leaves its piece of the path between two rests (``rests``, s, where
    sigma_p = ``sigma_rests``) or, if ``monotone``, runs backwards anywhere (one sigma, as
    :mod:`.robot_plans`); with two laws C may turn back within a piece, as ``plan_motion``'s may."""
    t = np.linspace(0.0, T, max(4 * samples, 4001))
    s, sd = law.poly(t), law.poly(t, 1)
    j = np.clip(np.searchsorted(rests, t, side="right") - 1, 0, len(rests) - 2)
    bad = (s < sigma_rests[j] - 1e-12) | (s > sigma_rests[j + 1] + 1e-12)
    if monotone:
        bad |= sd < -1e-12
    if bad.any():
        k = int(np.argmax(bad))
        what = (
            "runs the task point backwards"
            if monotone
            else "takes the task point out of its piece of the path"
        )
        raise SingularityError(
            f"the crossing law of robot {robot.name!r} {what} near t = {t[k]:.6g} s: the crossing "
            "condition's acceleration is too large for the crossing speed; try another [crossing] rate or "
            "duration"
        )


def plan_two_laws(robot, spec: RobotPlanSpec):
    """The :class:`.robot_result.RobotPlan` of ``spec`` (its path's ``own_angle_law`` set) for
    ``robot``; the module docstring has the rules. ``polynomial`` keeps both of today's laws."""
    t0 = _time.perf_counter()
    path, T = spec.path, spec.duration
    own = path.own_angle_law
    pp = point_path(path) if own else path  # what sigma_p moves
    d = path.dof
    v = path.vertices()
    # the point rests at each vertex: with two laws at T times its share of the length (the paper's
    # CPath.bounds), with one at T j / (V + 1) (robot_plans' polynomial method)
    rests = T * (np.concatenate([[0.0], v, [1.0]]) if own else np.arange(len(v) + 2) / (len(v) + 1))
    base_p = _rest_law(rests, np.concatenate([[0.0], v, [1.0]]))
    base_phi = _rest_law([0.0, T], [0.0, 1.0]) if own else None
    grid = np.linspace(0.0, T, max(4 * spec.samples, 4 * SEARCH_SAMPLES))
    pose = lambda lp, la: lambda t: two_law_motion(path, lp, la, t, 0)[0]  # noqa: E731
    t_ref = time_crossings(robot, pose(base_p, base_phi), grid)
    law_p, law_phi = base_p, base_phi
    t_phi = t_p = np.zeros(0)
    if spec.method is not RobotMethod.POLYNOMIAL and len(t_ref):
        X = two_law_motion(path, base_p, base_phi, t_ref, 2)
        e_phi = np.zeros_like(X[0])
        on_phi = np.zeros(len(t_ref), dtype=bool)
        if own:
            assert path.phi_start is not None and path.phi_delta is not None  # own: a 3-DOF task
            e_p = _pad(pp.evaluate(base_p.poly(t_ref))[1], d)
            e_phi[:, 2] = path.phi_delta
            r0 = residual_at(robot, X[0], X[1], X[2])[0]
            c_p = residual_at(robot, X[0], X[1], X[2] + e_p)[0] - r0
            c_phi = residual_at(robot, X[0], X[1], X[2] + e_phi)[0] - r0
            on_phi = np.abs(c_phi) >= np.abs(c_p)
        # the angle's crossings: Eq. 9 on sigma_phi, the point on today's law
        n = int(on_phi.sum())
        if n:
            assert path.phi_start is not None and path.phi_delta is not None and base_phi is not None
            t_phi = T * np.arange(1, n + 1) / (n + 1)
            P = two_law_motion(path, base_p, base_phi, t_phi, 2)
            s_ref = base_phi.poly(t_ref[on_phi])
            s_k = np.array([_angle_root(robot, path, P[0, k, :2], s_ref[k]) for k in range(n)])
            sd = spec.crossing_rate * np.diff(np.concatenate([[0.0], s_k]))
            x = np.column_stack([P[0, :, :2], path.phi_start + path.phi_delta * s_k])
            xd = np.column_stack([P[1, :, :2], path.phi_delta * sd])
            xdd = np.column_stack([P[2, :, :2], np.zeros(n)])
            data = np.zeros((n + 2, 4))
            data[:, 0] = np.concatenate([[0.0], s_k, [1.0]])
            data[1:-1, 1] = sd
            data[1:-1, 2] = _solve(robot, x, xd, xdd, e_phi[:n])
            # the angle may overshoot and turn back (as the paper's phi): the crossing check below holds it
            law_phi = PhiLaw.hermite(np.concatenate([[0.0], t_phi, [T]]), data)
        # the point's crossings, on the motion with the shaped angle law: fivebar.shape_path's rule
        found = time_crossings(robot, pose(base_p, law_phi), grid)
        gap = 1e-6 * T
        t_p = found[np.min(np.abs(found[:, None] - t_phi[None, :]), axis=1, initial=np.inf) > gap]
        if len(t_p) != len(t_ref) - n:
            raise SingularityError(
                f"robot {robot.name!r}: the angle's crossing law leaves {len(t_p)} crossing(s) for the "
                f"point's law where today's laws had {len(t_ref) - n}: change the duration or the [crossing] "
                "rate"
            )
        if len(t_p):
            S = np.stack([base_p.poly(t_p, nu) for nu in range(4)])
            A = two_law_motion(path, base_p, law_phi, t_p, 2)
            if spec.point_min_speed > 0:
                S[1] = _raised(robot, pp, S, A, spec.point_min_speed)
            Xp = task_motion(pp, np.stack([S[0], S[1], np.zeros(len(t_p))]))
            if own:  # the angle's state from its own law
                Xp = np.concatenate([Xp, A[:, :, 2:]], axis=-1)
            S[2] = _solve(robot, Xp[0], Xp[1], Xp[2], _pad(pp.evaluate(S[0])[1], d))
            kept = np.union1d(rests, t_phi)
            kept = kept[np.min(np.abs(kept[:, None] - t_p[None, :]), axis=1) > 0]
            knots = np.concatenate([kept, t_p])
            data = np.concatenate([np.stack([base_p.poly(kept, nu) for nu in range(4)], -1), S.T])
            order = np.argsort(knots)
            law_p = PhiLaw.hermite(knots[order], data[order])
            sig_rests = np.concatenate([[0.0], v, [1.0]])
            _check_forwards(robot, law_p, T, spec.samples, rests, sig_rests, monotone=not own)
    crossing_t = np.sort(np.concatenate([t_phi, t_p])) if spec.method is not RobotMethod.POLYNOMIAL else t_ref
    if spec.method is not RobotMethod.POLYNOMIAL:
        final = time_crossings(robot, pose(law_p, law_phi), grid)
        off = np.min(np.abs(final[:, None] - crossing_t[None, :]), axis=1, initial=np.inf) > 1e-6 * T
        if len(final) != len(crossing_t) or off.any():
            raise SingularityError(
                f"robot {robot.name!r}: the shaped laws cross a Type 2 singularity off their knots (found "
                f"{np.round(final, 6).tolist()} s, planned {np.round(crossing_t, 6).tolist()} s): change the "
                "duration or the [crossing] rate"
            )
    inner = np.concatenate([crossing_t, law_p.knots[1:-1], [] if law_phi is None else law_phi.knots[1:-1]])
    t = sample_times(T, spec.samples, inner)

    def evaluate(times):
        X = two_law_motion(path, law_p, law_phi, times, 3)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)
            return robot.inverse_dynamics(X[0], X[1], X[2], xddd=X[3]), X

    dyn, X = evaluate(t)
    planned = spec.method is not RobotMethod.POLYNOMIAL
    if planned and not np.all(np.isfinite(dyn.tau)):
        k = int(np.argmax(~np.isfinite(dyn.tau).all(-1)))
        raise SingularityError(
            f"the {spec.method.value} plan of robot {robot.name!r} is unbounded at t = {t[k]:.6g} s: "
            "the model's limit there is not finite"
        )
    peak, when = peaks(t, dyn.tau, lambda v: evaluate(v)[0].tau)
    records: tuple = ()
    if len(crossing_t):
        C = two_law_motion(path, law_p, law_phi, crossing_t, 2)
        r, scale, t_s, loops = residual_at(robot, C[0], C[1], C[2])
        idx = np.searchsorted(t, crossing_t)
        dt = 1e-4 * T
        x0 = two_law_motion(path, law_p, law_phi, crossing_t - dt, 0)[0]
        x1 = two_law_motion(path, law_p, law_phi, crossing_t + dt, 0)[0]
        before, after = assembly_modes(robot, x0), assembly_modes(robot, x1)
        d0, d1 = (np.sign(signed_type2(robot, x)).astype(int) for x in (x0, x1))
        angle = np.isin(crossing_t, t_phi)
        s_p = sigma_derivatives(law_p, crossing_t, 1)
        s_phi = s_p if law_phi is None else sigma_derivatives(law_phi, crossing_t, 1)
        names = robot.loop_names
        records = tuple(
            RobotCrossing(
                time=float(crossing_t[k]),
                sigma=float((s_phi if angle[k] else s_p)[0][k]),
                x=C[0, k],
                loops=tuple(nm for nm, on in zip(names, loops[k], strict=True) if on),
                t_s=t_s[k],
                speed=float((s_phi if angle[k] else s_p)[1][k]),
                residual=float(r[k]),
                relative_residual=float(r[k] / scale[k]) if scale[k] > 0 else 0.0,
                tau=dyn.tau[idx[k]],
                assembly_before=before[k],
                assembly_after=after[k],
                det_sign_before=int(d0[k]),
                det_sign_after=int(d1[k]),
                law="none" if not planned else "angle" if angle[k] else "point" if own else "path",
            )
            for k in range(len(crossing_t))
        )
    limit = effort_limits(robot, spec)
    return sampled_plan(robot, spec, law_p, t, X, dyn, records, peak, when, limit, t0, angle_law=law_phi)
