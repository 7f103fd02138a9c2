"""Digital controllers of the robot: feedforward, feedforward + joint PD, a computed-torque
controller that enforces the crossing condition on its commanded motion, and a time-varying LQR
along the plan (:mod:`.lqr`; ``docs/control.md``).

Each controller sees only the nominal design, the plan and the quantised measurements of one
control instant t_k: the actuated encoders q_m (3 angles) and, with the platform sensor, phi_m.
Its torque is applied from t_k + d T to t_k + (d + 1) T (d periods of delay, T = 1 / rate, held),
so every controller aims at the middle of that interval, t_a = t_k + (d + 1/2) T: the reference is
read there and the measured state is predicted there, q_m + qd_est (d + 1/2) T.

Velocities are estimated from the counts: the backward difference over one period, low-pass
filtered at ``velocity_cutoff_hz`` (first order, discretised exactly: v_k = a v_(k-1) +
(1 - a) (p_k - p_(k-1)) / T, a = exp(-2 pi f_c T)).

All arithmetic is on plain floats (the scalar or compiled kernels of :mod:`decoupled_rrr.kernels`),
about 10-20 us per control step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..design import Design
from ..dynamics.kernel import constants
from ..geometry import assembly_modes
from ..kernels import backends
from ..kinematics import joint_motion
from ..trajectory import Trajectory
from . import lqr
from .conditions import Conditions, ControllerKind, ControllerSpec, LqrObserver, Sensor
from .estimation import three_circle_point
from .filters import FilteredDifference
from .reference import Hermite

__all__ = ["Reference", "make_reference", "Controller", "FIVEBAR_SINE_FULL"]

FIVEBAR_SINE_FULL = 0.05
"""|sin(A1 C, A2 C)| at which the computed-torque law's C acceleration along n (the five-bar's t_s)
is its task-space law's, for a plan that crosses the five-bar's singularity; below, the weight of that
law falls linearly to 0 on the curve, the rest being the acceleration that meets the crossing condition.
Measured on ``examples/fivebar_crossing.toml`` under the default conditions with C fitted to three
circles (:meth:`Controller.three_circle_C`, 10 seeds each, all crossed): peak |C - C_ref| 24.5 mm
at 1.0, 13.4 at 0.3, 5.9 at 0.1, 2.6 at 0.05 and 0.02: away from the curve the crossing condition's
acceleration is not the plan's, and a wide blend lets C drift along n. (With the five-bar's
direct geometry alone, 7-20 mm off near the curve, 1.0 measured best: 15/16 runs; docs/control.md.)"""


@dataclass(frozen=True)
class Reference:
    """The plan tabulated at the aim instants t_a,k = t_k + (d + 1/2) T, k = 0..K-1 (then held at its end).

    Attributes
    ----------
    x, xd, xdd : ndarray, shape (K, 3)
        Platform pose, twist and its rate (m, rad; SI).
    q, qd : ndarray, shape (K, 3)
        Actuated joints (rad, continuous) and rates (rad/s), from the nominal kinematics.
    tau : ndarray, shape (K, 3)
        The plan's torque (N m), interpolated (C2 quintic through tau and its finite differences
        would overshoot at crossings; the cubic spline of :mod:`.reference` is used).
    mu : int
        The plan's five-bar assembly mode at its start.
    fivebar_crossing : bool
        The plan's C crosses the five-bar's singularity (mu changes along its samples): then
        :meth:`Controller.pose` fits C to three circles (phi measured) or picks the five-bar's
        branch nearest the reference C, and the computed-torque law blends C's acceleration
        (:meth:`Controller._fivebar_blend`).
    """

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    mu: int
    fivebar_crossing: bool = False


def make_reference(design: Design, trajectory: Trajectory, tau_of, times) -> Reference:
    """Tabulate the plan at ``times`` (K,), s; past the plan's end it rests at its final pose."""
    tr = trajectory
    t = np.clip(np.asarray(times, dtype=float), tr.time[0], tr.time[-1])
    after = np.asarray(times) > tr.time[-1]
    h = Hermite(tr.time, tr.x, tr.xd, tr.xdd)
    x, xd, xdd = h(t, 0), h(t, 1), h(t, 2)
    xd[after] = 0.0
    xdd[after] = 0.0
    jm = joint_motion(design, x, xd, xdd)
    q = np.unwrap(jm.q, axis=0)
    tau = tau_of(t)
    modes = assembly_modes(design, tr.x)[0]
    mu = int(modes[0])
    crossing = bool(np.any(modes == -mu)) and mu != 0
    return Reference(
        x=x, xd=xd, xdd=xdd, q=q, qd=jm.qd, tau=np.asarray(tau, dtype=float), mu=mu, fivebar_crossing=crossing
    )


class Controller:
    """One of the :class:`ControllerKind` laws for a design, a reference and the conditions.

    ``torque(k, q_m, phi_m)`` returns the torque (3,) computed at the k-th control instant from
    the quantised measurements (``phi_m`` None without the platform sensor). Laws, with
    e = reference - prediction at t_a (``docs/control.md``):

    * FEEDFORWARD: tau = tau_plan(t_a);
    * JOINT_PD: tau = tau_plan(t_a) + kp e_q + kd e_qd;
    * COMPUTED_TORQUE: tau = IDM(x_hat, xd_hat, a) with a = xdd_ref + 2 zeta wn e_x' + wn^2 e_x,
      whose phi component is blended, as leg 3's transmission sine s drops from ``sine_full``
      to ``sine_zero``, into the acceleration phidd* that makes t_s^T w_p = 0 (Eq. 5) at the
      current state: near the singularity the controller does not push along the direction it
      cannot control, and the torque stays finite through it. Near the five-bar's singularity
      (A1, C, A2 aligned) C's acceleration along the normal n of A1 C is blended the same way,
      on the five-bar's sine, into the one that meets that crossing's condition
      (:meth:`_fivebar_blend`, for a plan that crosses it), and C is fitted to three circles
      with phi measured (:meth:`three_circle_C`), else the five-bar's direct-geometry branch
      nearest the reference (the plan changes the five-bar's assembly mode). Without the platform sensor, phi
      comes from leg 3's direct geometry, which cannot tell the two assembly modes apart near the
      singularity: there (s below ``observe_full``) the law blends into JOINT_PD.
    * LQR: tau = tau_plan(t_a) - K(t_a) [x_pred - x_ref, xd_est - xd_ref](t_a), K the time-varying
      LQR gain (3 x 6) of the plan in platform coordinates (:func:`.lqr.plan_gains`, computed once
      per plan and cached), the pose estimated as for COMPUTED_TORQUE (no blend) with the platform
      sensor; without it, the pose and twist errors are the actuated joints' errors through the damped
      inverse of dq/dx (:func:`.lqr.damped_inverse`), blind to phi where it is unobservable.
    """

    def __init__(self, spec: ControllerSpec, design: Design, reference: Reference, conditions: Conditions):
        self.spec, self.design, self.ref, self.cond = spec, design, reference, conditions
        self.kind = spec.kind
        self.lead = (conditions.delay_periods + 0.5) * conditions.period
        self.has_phi = Sensor.PLATFORM in conditions.sensors
        self.k = constants(design)
        self.model = backends.one_sample_model()  # the C kernel where built (kernels.backends)
        self.circle = backends.SCALAR.circle_intersection
        r = reference
        T, fc = conditions.period, spec.velocity_cutoff_hz
        self.q_filter = FilteredDifference(T, fc, r.q[0], np.zeros(3))
        self.x_filter = FilteredDifference(T, fc, r.x[0], np.zeros(3))
        self.phi_prev = float(r.x[0, 2])
        if self.kind is ControllerKind.LQR:  # the gains of the plan, once (cached across runs)
            self.gains = lqr.plan_gains(design, r, spec.lqr_q, spec.lqr_r, T).K
            self.kalman = None
            if not self.has_phi and spec.lqr_observer is LqrObserver.KALMAN:  # a filter along the plan
                self.kalman = lqr.kalman_gains(design, r, self.lead, conditions.delay_periods, T)
                self.z_hat = np.zeros(6)  # the filter's [x - x_r, xd - xd_r] at the last measurement
                self.corrections: list = []  # u_j = tau_j - tau_r(t_a,j), j = 0..k-1
            elif not self.has_phi:  # encoders only: x's error from q's, damped where phi is unobservable
                self.joint_to_pose = lqr.damped_inverse(design, r.x)
        self.issue = ""  # why the last torque is not finite, where the law can tell (else '')

    # --- estimation ---------------------------------------------------------------------------
    def pose(self, q_m, phi_ref: float, phi_m, C_ref=None, C_m=None) -> tuple[float, float, float, float]:
        """(x, y, phi, s): C measured (``C_m``, m), else by the five-bar's direct geometry (with
        ``C_ref``, the reference C, m: fitted to three circles with phi measured, else the branch
        nearest ``C_ref``; the plan's start mode without it), phi measured or (encoders only) leg 3's
        direct-geometry solution nearest the reference, and leg 3's transmission sine
        s = sin(C B3, A3 B3) there."""
        d, k = self.design, self.k
        ax = [k.Ox[i] + k.L1[i] * math.cos(q_m[i]) for i in range(3)]
        ay = [k.Oy[i] + k.L1[i] * math.sin(q_m[i]) for i in range(3)]
        cx, cy, _ = self.circle(ax[0], ay[0], k.L2[0], ax[1], ay[1], k.L2[1], float(self.ref.mu))
        if C_m is not None:  # a sensor on C
            cx, cy = C_m
        elif C_ref is not None and phi_m is not None:  # leg 3's circle pins C along n (estimation)
            cx, cy = self.three_circle_C(ax, ay, phi_m)
        elif C_ref is not None:  # the other branch (mu flipped) when it is nearer the reference
            ox, oy, _ = self.circle(ax[0], ay[0], k.L2[0], ax[1], ay[1], k.L2[1], -float(self.ref.mu))
            if math.hypot(ox - C_ref[0], oy - C_ref[1]) < math.hypot(cx - C_ref[0], cy - C_ref[1]):
                cx, cy = ox, oy
        if phi_m is None:
            best = None
            for sigma in (1.0, -1.0):
                bx, by, h2 = self.circle(cx, cy, d.R, ax[2], ay[2], k.L2[2], sigma)
                phi = math.atan2(by - cy, bx - cx)
                phi += 2 * math.pi * round((phi_ref - phi) / (2 * math.pi))
                if best is None or abs(phi - phi_ref) < abs(best - phi_ref):
                    best = phi
            phi = cast(float, best)  # the loop ran: best is set
        else:
            phi = phi_m
        ex, ey = math.cos(phi), math.sin(phi)
        ux, uy = cx + d.R * ex - ax[2], cy + d.R * ey - ay[2]
        s = (ex * uy - ey * ux) / math.hypot(ux, uy)
        return cx, cy, phi, s

    def three_circle_C(self, ax, ay, phi_m: float) -> tuple[float, float]:
        """C (m) fitted to the three circles (A1, L2_1), (A2, L2_2), (A3 - R e(phi_m), L2_3) by
        Gauss-Newton from the prediction p_(k-1) + v_(k-1) T of the pose filter (the previous
        estimate and its velocity: continuity chooses the five-bar's branch); ``ax, ay`` the A_i
        from the encoders (:func:`.estimation.three_circle_point`, ``docs/control.md``)."""
        k, R, T = self.k, self.design.R, self.cond.period
        f = self.x_filter
        start = (f.p[0] + f.v[0] * T, f.p[1] + f.v[1] * T)
        centres = ((ax[0], ay[0]), (ax[1], ay[1]), (ax[2] - R * math.cos(phi_m), ay[2] - R * math.sin(phi_m)))
        return three_circle_point(centres, (k.L2[0], k.L2[1], k.L2[2]), start)

    # --- the laws -----------------------------------------------------------------------------
    def torque(self, k: int, q_m, phi_m=None, C_m=None) -> np.ndarray:
        """The torque (3,), N m, computed at control instant k; not finite where the law cannot give
        one (then ``issue`` says why, if it can: computed torque's predicted pose out of reach of
        the nominal legs, which an unstable loop at a low rate reaches). ``C_m`` (m, a pair): C
        measured (``Sensor.POINT``; computed torque takes it for its estimate of C), else None."""
        r, sp, L = self.ref, self.spec, self.lead
        kk = min(k, len(r.tau) - 1)
        qd = self.q_filter(q_m)
        if self.kind is ControllerKind.FEEDFORWARD:
            return r.tau[kk].copy()
        if self.kind is ControllerKind.JOINT_PD:
            q_pred = np.asarray(q_m) + qd * L
            return r.tau[kk] + sp.kp * (r.q[kk] - q_pred) + sp.kd * (r.qd[kk] - qd)
        if self.kind is ControllerKind.LQR:
            if self.kalman is not None:
                return self._lqr_kalman(k, kk, q_m)
            return self._lqr(kk, q_m, phi_m, C_m)
        return self._computed_torque(kk, q_m, phi_m, C_m)

    def _lqr(self, kk: int, q_m, phi_m, C_m=None) -> np.ndarray:
        r, L = self.ref, self.lead
        if not self.has_phi:
            qd = self.q_filter.v
            P = self.joint_to_pose[kk]
            z = np.empty(6)
            z[:3] = P @ (np.asarray(q_m) + qd * L - r.q[kk])
            z[3:] = P @ (qd - r.qd[kk])
            return r.tau[kk] - self.gains[kk] @ z
        C_ref = r.x[kk, :2] - r.xd[kk, :2] * L if r.fivebar_crossing else None
        x, y, phi, _ = self.pose(q_m, float(r.x[kk, 2]), phi_m, C_ref, C_m)
        xd = self.x_filter((x, y, phi))
        z = np.empty(6)
        z[:3] = np.array([x, y, phi]) + xd * L - r.x[kk]
        z[3:] = xd - r.xd[kk]
        return r.tau[kk] - self.gains[kk] @ z

    def _lqr_kalman(self, k: int, kk: int, q_m) -> np.ndarray:
        """The LQR on the Kalman filter's state (:class:`~decoupled_rrr.simulation.lqr.KalmanGains`): predict
        z over the last period with the correction applied there (computed d periods before), correct it with
        the encoders' innovation, carry it to the aim instant over the d corrections not yet applied and half
        a period, then u = -K z."""
        f, d, T = self.kalman, self.cond.delay_periods, self.cond.period
        assert f is not None  # made with the controller when lqr_observer = "kalman"
        last = len(f.gain) - 1
        u = self.corrections

        def applied(j: int) -> np.ndarray:
            return u[j] if j >= 0 else np.zeros(3)

        if k:
            i = min(k - 1, last)
            self.z_hat = f.Phi[i] @ self.z_hat + f.Gam[i] @ applied(k - 1 - d)
        j = min(k, last)
        self.z_hat = self.z_hat + f.gain[j] @ (np.asarray(q_m) - f.q[j] - f.H[j] @ self.z_hat)
        z = self.z_hat
        for m in range(d):  # the corrections computed but not yet applied at t_k
            i = min(k + m, last)
            z = f.Phi[i] @ z + f.Gam[i] @ applied(k - d + m)
        z = np.concatenate([z[:3] + 0.5 * T * z[3:], z[3:]])
        correction = -(self.gains[kk] @ z)
        u.append(correction)
        return self.ref.tau[kk] + correction

    def _computed_torque(self, kk: int, q_m, phi_m, C_m=None) -> np.ndarray:
        r, sp, L = self.ref, self.spec, self.lead
        C_ref = r.x[kk, :2] - r.xd[kk, :2] * L if r.fivebar_crossing else None  # the reference C at t_k
        x, y, phi, s = self.pose(q_m, float(r.x[kk, 2]), phi_m, C_ref, C_m)
        xd = self.x_filter((x, y, phi))
        xp = np.array([x, y, phi]) + xd * L
        e, ed = r.x[kk] - xp, r.xd[kk] - xd
        a = r.xdd[kk] + 2.0 * sp.zeta * sp.wn * ed + sp.wn**2 * e
        state = (self.k, xp[0], xp[1], xp[2], xd[0], xd[1], xd[2])
        if r.fivebar_crossing:
            a[:2] = self._fivebar_blend(state, a)
        w = min(1.0, max(0.0, (abs(s) - sp.sine_zero) / (sp.sine_full - sp.sine_zero)))
        args = state + (a[0], a[1])
        if w < 1.0:  # phidd* with t_s^T w_p = 0: w_p,3 is affine in phidd
            w0, w1 = self.model(*args, 0.0).wp3, self.model(*args, 1.0).wp3
            a_star = -w0 / (w1 - w0) if w1 != w0 else a[2]
            a[2] = w * a[2] + (1.0 - w) * a_star
        out = self.model(*args, a[2])
        tau = np.array([out.tau1, out.tau2, out.tau3])
        h2 = (out.h21, out.h22, out.h23)
        if min(h2) < 0.0:  # the nominal legs do not reach the predicted pose: IDM undefined (NaN)
            leg = 1 + h2.index(min(h2))
            self.issue = (
                f"its predicted pose [{xp[0]:.6g} m, {xp[1]:.6g} m, {xp[2]:.6g} rad] (the measured one "
                f"moved on by the estimated velocity over {L:.3g} s) is out of reach of leg {leg} of the "
                "nominal design"
            )
            return np.full(3, np.nan)
        if out.det5 == 0.0:  # exactly on the five-bar's singularity: lam_1, lam_2 are 0 / 0 there
            return r.tau[kk].copy()
        if not np.all(np.isfinite(tau)):  # exactly on the singularity (a33 = 0): lam_3 = 0 there
            src = backends.SCALAR
            lam = src.multipliers(
                (out.ux1, out.ux2, out.ux3),
                (out.uy1, out.uy2, out.uy3),
                (out.b1, out.b2, out.b3),
                (out.wb1, out.wb2, out.wb3),
                out.wp1,
                out.wp2,
                out.det5,
                0.0,
            )
            tau = np.array(lam[2:])
        if not self.has_phi:  # phi from leg 3's direct geometry: unobservable near the singularity
            w_obs = min(1.0, max(0.0, (abs(s) - sp.observe_zero) / (sp.observe_full - sp.observe_zero)))
            if w_obs < 1.0:
                q_pred = np.asarray(q_m) + self.q_filter.v * L
                pd = r.tau[kk] + sp.kp * (r.q[kk] - q_pred) + sp.kd * (r.qd[kk] - self.q_filter.v)
                tau = w_obs * tau + (1.0 - w_obs) * pd
        return tau

    def _fivebar_blend(self, state, a) -> np.ndarray:
        """C's commanded acceleration (2,), m/s^2, blended near the five-bar's singularity into the one
        that meets its crossing condition (Eq. 5 with t_s = (n, -u3.n / a33), n the unit normal of
        u1 = C - A1): g = n . (w_p,12 - u3 lam_3) is affine in C's acceleration along n, so two
        evaluations give the a_C + alpha n with g = 0; the weight of the task-space law along n is
        |sin(A1 C, A2 C)| / :data:`FIVEBAR_SINE_FULL` (at most 1)."""
        out = self.model(*state, a[0], a[1], a[2])
        w5 = min(1.0, abs(out.fivebar_sine) / FIVEBAR_SINE_FULL)
        if w5 >= 1.0 or not math.isfinite(out.fivebar_sine):
            return a[:2]
        norm = math.hypot(out.ux1, out.uy1)
        nx, ny = -out.uy1 / norm, out.ux1 / norm

        def g(o):
            return nx * (o.wp1 - o.ux3 * o.lam3) + ny * (o.wp2 - o.uy3 * o.lam3)

        g0, g1 = g(out), g(self.model(*state, a[0] + nx, a[1] + ny, a[2]))
        alpha = -g0 / (g1 - g0) if g1 != g0 and math.isfinite(g1 - g0) else 0.0
        return np.array([a[0] + (1.0 - w5) * alpha * nx, a[1] + (1.0 - w5) * alpha * ny])
