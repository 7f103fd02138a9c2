"""The LQR controller's costs (issue 25, item 4): its design once per plan, and its control step against
computed torque's, measured in the same run on Case 2 at the default conditions (1 kHz, 1 period delay).

* ``design_seconds``: linearisation (finite differences of the forward dynamics, 4 kernel batches per
  evaluation, 13 evaluations), zero-order-hold discretisation (batched expm) and the backward Riccati
  recursion over the plan's K aim instants, best of 3, each part timed;
* ``step_us``: one ``Controller.torque`` call (pose from the encoders by the five-bar's and leg 3's
  direct geometry, the filtered velocity, then the law), best of 3 passes over the plan's instants
  at quantised reference joint angles, for ``lqr`` and ``computed_torque``; ``ratio_to_computed_torque``
  is lqr's step over computed torque's;
* ``steps_us``: the step of every controller the robustness study runs, with the platform sensor and
  with the actuated encoders only (the LQR with either observer, ``lqr_observer``), as the study
  builds it (``make_controller``: the C library through ctypes for feedforward, joint PD and computed
  torque where it is built, Python for the LQR) and as the Python ``Controller``; best of 3 passes;
* ``kalman_design_seconds``: the Kalman filter's design along the plan (``lqr.kalman_gains``: the
  linearisation at the measurement instants and the covariance recursion), best of 3.
"""

from __future__ import annotations

import time

import numpy as np
from timing import best_of  # noqa: E402  (benchmarks/timing.py)


def run() -> dict:
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.planning import Method, plan_paper
    from decoupled_rrr.simulation import lqr
    from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec
    from decoupled_rrr.simulation.control import Controller, make_reference
    from decoupled_rrr.simulation.reference import torque_interpolant
    from decoupled_rrr.simulation.settings import Interpolation

    plan = plan_paper(PAPER_DESIGN, method=Method.CROSSING)
    tr, c = plan.trajectory, Conditions()
    T, d = c.period, c.delay_periods
    n = int(np.ceil((tr.time[-1] - tr.time[0] + c.hold) / T))
    t_k = tr.time[0] + T * np.arange(n)
    tau_of = torque_interpolant(tr.time, plan.dynamics.tau, Interpolation.CUBIC)
    ref = make_reference(PAPER_DESIGN, tr, tau_of, t_k + (d + 0.5) * T)
    spec = ControllerSpec(kind=ControllerKind.LQR)
    Q, R = np.array(spec.lqr_q), np.array(spec.lqr_r)
    parts = {}

    def design():
        t0 = time.perf_counter()
        Ac, Bc = lqr.linearise(PAPER_DESIGN, ref.x, ref.xd, ref.tau)
        t1 = time.perf_counter()
        Phi, Gam = lqr.sampled_system(Ac, Bc, T)
        t2 = time.perf_counter()
        K, _ = lqr.riccati_gains(Phi, Gam, Q, R, T)
        parts.update(linearise=t1 - t0, discretise=t2 - t1, riccati=time.perf_counter() - t2)
        return K

    design()  # compiled kernels loaded
    seconds, _ = best_of(design)
    res = c.resolution
    q_m = np.round(ref.q / res) * res
    phi_m = np.round(ref.x[:, 2] / res) * res
    steps = {}
    for kind in (ControllerKind.COMPUTED_TORQUE, ControllerKind.LQR):
        law = Controller(ControllerSpec(kind=kind), PAPER_DESIGN, ref, c)

        def loop(law=law):
            for k in range(n):
                law.torque(k, q_m[k], phi_m[k])

        steps[kind.value] = best_of(loop)[0] / n * 1e6
    from decoupled_rrr.simulation.c_controller import make_controller
    from decoupled_rrr.simulation.conditions import LqrObserver, Sensor

    all_steps: dict = {}
    for label, cond in (("platform", c), ("encoders", Conditions(sensors=(Sensor.ACTUATORS,)))):
        specs = [ControllerSpec(kind=k) for k in ControllerKind]
        if label == "encoders":
            specs.append(
                ControllerSpec(kind=ControllerKind.LQR, name="lqr_kalman", lqr_observer=LqrObserver.KALMAN)
            )
        phi = phi_m if label == "platform" else [None] * n
        for spec in specs:
            row = {}
            for how, make in (("study", make_controller), ("python", Controller)):
                laws = [make(spec, PAPER_DESIGN, ref, cond) for _ in range(4)]  # fresh filters each pass

                def loop(laws=laws, phi=phi):
                    law = laws.pop()
                    for k in range(n):
                        law.torque(k, q_m[k], phi[k])

                loop()
                row[how] = best_of(loop)[0] / n * 1e6
            all_steps.setdefault(label, {})[spec.name] = row

    def kalman():
        lqr.clear_caches()
        return lqr.kalman_gains(PAPER_DESIGN, ref, (d + 0.5) * T, d, T)

    kalman_seconds, _ = best_of(kalman)
    return {
        "steps_us": all_steps,
        "kalman_design_seconds": kalman_seconds,
        "plan": "Case 2",
        "control_instants": n,
        "design_seconds": seconds,
        "design_parts_seconds": parts,
        "step_us": steps,
        "ratio_to_computed_torque": steps["lqr"] / steps["computed_torque"],
    }
