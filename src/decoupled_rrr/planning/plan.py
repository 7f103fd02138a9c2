"""A plan: the motion, its samples and torques, and the entry points that make one."""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..design import PAPER_DESIGN, Design
from ..dynamics import InverseDynamics, inverse_dynamics
from ..errors import InputError, UnreachableError
from ..singularities import orientation_singularities
from ..trajectory import Trajectory
from .crossings import check_path, crossing_law, find_crossings, reference_crossings
from .laws import TWO_PI, Motion, reference_motion
from .optimise import optimise_crossings
from .spec import CPath, Method, MotionSpec

__all__ = ["Plan", "plan_motion", "plan_paper", "plan_turn"]


@dataclass(frozen=True)
class Plan:
    """A planned motion with its torques.

    Attributes
    ----------
    design : Design
    spec : MotionSpec
    motion : Motion
        Continuous laws (evaluate at any t).
    trajectory : Trajectory
        The samples (uniform plus every singular instant).
    dynamics : InverseDynamics
        Torques and joint motion at those samples.
    singular_times, singular_phi : ndarray, shape (k,)
        Instants (s) and angles (rad, unwrapped) of every orientation-singularity crossing.
    max_condition_residual : float
        max |t_s^T w_p| over the singular instants (N m); 0 when there is none.
    peak_tau : ndarray, shape (3,)
        max |tau_i| over the finite samples (N m).
    unbounded : bool
        True if tau is infinite at some singular instant (the condition fails there).
    planning_seconds : float
        Wall time spent planning.
    optimiser : dict
        For ``Method.OPTIMAL``: evaluations, evaluations per second, objective before and after,
        the peak |tau| of the paper-style crossing plan of the same motion
        (``crossing_plan_peak_tau``, on the optimiser's 241-sample grid) and the chosen crossing
        instants and velocity rates.
    limits : dict
        Limits checked: {'tau_max': ..., 'tau_ok': ..., 'qd_max': ..., 'qd_ok': ...}.
    """

    design: Design
    spec: MotionSpec
    motion: Motion
    trajectory: Trajectory
    dynamics: InverseDynamics
    singular_times: np.ndarray
    singular_phi: np.ndarray
    max_condition_residual: float
    peak_tau: np.ndarray
    unbounded: bool
    planning_seconds: float = 0.0
    optimiser: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)

    @property
    def method(self) -> Method:
        return self.spec.method

    def summary(self) -> dict:
        """JSON-ready summary (radians, seconds, N m)."""
        return {
            "method": self.method.value,
            "duration": self.spec.duration,
            "turns": self.spec.turns,
            "samples": len(self.trajectory),
            "singular_times": self.singular_times.tolist(),
            "singular_phi": self.singular_phi.tolist(),
            "singular_phi_deg": np.degrees(self.singular_phi).tolist(),
            "peak_tau": self.peak_tau.tolist(),
            "unbounded": bool(self.unbounded),
            "max_condition_residual": float(self.max_condition_residual),
            "planning_seconds": self.planning_seconds,
            "optimiser": self.optimiser,
            "limits": self.limits,
        }


def _sample_times(spec: MotionSpec, extra) -> np.ndarray:
    t = np.linspace(0.0, spec.duration, spec.samples)
    t = np.union1d(t, np.asarray(extra, dtype=float))
    # drop uniform samples closer than 1e-9 s to an extra one (keep the exact instant)
    keep = np.ones(len(t), dtype=bool)
    for e in np.atleast_1d(extra):
        close = (np.abs(t - e) < 1e-9) & (t != e)
        keep &= ~close
    return t[keep]


def _finish(design, spec, motion, t0, optimiser=None) -> Plan:
    t_dense = np.linspace(0.0, spec.duration, max(spec.samples, 1001))
    crossings = find_crossings(design, motion, t_dense)
    t = _sample_times(spec, crossings)
    traj = motion.evaluate(t)
    try:
        dyn = inverse_dynamics(design, traj.x, traj.xd, traj.xdd, xddd=traj.xddd)
    except UnreachableError as exc:
        k = exc.sample
        raise UnreachableError(
            f"the motion leaves the workspace of leg {exc.leg} at t = {t[k]:.6g} s "
            f"(phi = {np.degrees(traj.x[k, 2]):.6g} deg): {exc}", leg=exc.leg, sample=k,
        ) from None
    idx = np.searchsorted(t, crossings)
    res = np.abs(dyn.residual[idx]) if len(idx) else np.zeros(0)
    finite = np.all(np.isfinite(dyn.tau), axis=-1)
    peak = np.max(np.abs(dyn.tau[finite]), axis=0) if finite.any() else np.full(3, np.inf)
    limits = {}
    if spec.tau_max is not None:
        limits["tau_max"] = list(spec.tau_max)
        limits["tau_ok"] = bool(np.all(peak <= np.asarray(spec.tau_max)) and finite.all())
    if spec.qd_max is not None:
        qd_peak = np.max(np.abs(dyn.qd), axis=0)
        limits["qd_max"] = list(spec.qd_max)
        limits["qd_peak"] = qd_peak.tolist()
        limits["qd_ok"] = bool(np.all(qd_peak <= np.asarray(spec.qd_max)))
    return Plan(
        design=design, spec=spec, motion=motion, trajectory=traj, dynamics=dyn,
        singular_times=crossings, singular_phi=traj.x[idx, 2] if len(idx) else np.zeros(0),
        max_condition_residual=float(res.max()) if len(res) else 0.0, peak_tau=peak,
        unbounded=bool(not finite.all()), planning_seconds=_time.perf_counter() - t0,
        optimiser=optimiser or {}, limits=limits,
    )


def plan_motion(design: Design, spec: MotionSpec) -> Plan:
    """Plan a motion with the spec's method; see the module docstring.

    Raises :class:`UnreachableError` or :class:`SingularityError` (saying where) if the path of C
    leaves the workspace or meets a Type 1 or five-bar singularity, or the platform cannot turn
    where it must.

    Examples
    --------
    >>> plan = plan_motion(PAPER_DESIGN, MotionSpec(samples=301))
    >>> np.round(np.degrees(plan.singular_phi), 2)
    array([128.53, 356.55])
    >>> bool(np.all(np.isfinite(plan.dynamics.tau)))
    True
    """
    t0 = _time.perf_counter()
    t_check = np.linspace(0.0, spec.duration, max(spec.samples, 1001))
    check_path(design, spec, t_check)
    if spec.method is Method.POLYNOMIAL:
        return _finish(design, spec, reference_motion(spec), t0)
    cross = reference_crossings(design, spec, t_check)
    n = len(cross.times)
    if spec.crossing_times is not None:
        times = np.asarray(spec.crossing_times, dtype=float)
        if len(times) != n or np.any(np.diff(np.concatenate([[0], times, [spec.duration]])) <= 0):
            raise InputError(
                f"crossing_times must be {n} increasing instants inside (0, {spec.duration}) s "
                f"(the motion crosses {n} singularities), got {list(times)}"
            )
    else:
        times = spec.duration * np.arange(1, n + 1) / (n + 1)
    if spec.method is Method.CROSSING:
        motion = crossing_law(design, spec, cross, times)
        return _finish(design, spec, motion, t0)
    if n == 0:
        return _finish(design, spec, reference_motion(spec), t0)
    motion, info = optimise_crossings(design, spec, cross, times)
    return _finish(design, spec, motion, t0, info)


def plan_paper(design: Design = PAPER_DESIGN, *, method: Method = Method.CROSSING, samples: int = 1501) -> Plan:
    """The paper's example (Section 3.2): C fixed at (-0.1, 0.45), phi from 90 to 450 deg in 1.5 s.

    ``Method.POLYNOMIAL`` is Case 1 (Eq. 8), ``Method.CROSSING`` Case 2 (Eq. 9, three segments of
    0.5 s), ``Method.OPTIMAL`` the same motion with optimised crossing instants and velocities.
    """
    return plan_motion(design, MotionSpec(method=Method(method), samples=samples))


def plan_turn(design: Design, C, *, method: Method = Method.OPTIMAL, duration: float = 1.5, turns: float = 1.0,
              phi_start: float | None = None, samples: int = 301, max_iter: int = 150) -> Plan:
    """A reference full turn of the platform with C fixed (for design sweeps).

    ``phi_start`` defaults to the midpoint of the larger arc between the two singular angles, so
    that the turn starts and ends away from a singularity.
    """
    C = np.asarray(C, dtype=float)
    if phi_start is None:
        s = orientation_singularities(design, C).phi
        if len(s) == 2:
            arc = (s[1] - s[0]) % TWO_PI
            phi_start = s[0] + arc / 2 if arc > math.pi else s[1] + (TWO_PI - arc) / 2
        else:
            phi_start = 0.0
    spec = MotionSpec(path=CPath.fixed(C), phi_start=float(phi_start), turns=turns, duration=duration,
                      method=Method(method), samples=samples, max_iter=max_iter)
    return plan_motion(design, spec)
