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
  builds it (``make_controller``: the C library through ctypes where it is built, for every kind) and
  as the Python ``Controller``; best of 3 passes;
* ``c_step``: the LQR's step in C with no Python in the loop (``controller/bench`` over 1e6 instants of
  the LQR's plan file, ``export_plan``; each step timed with clock_gettime; median and 99.9th
  percentile, us), with the platform sensor and with the encoders only (the damped inverse; the Kalman
  filter, ``kalman``), against
  the Python step timed per step (``perf_counter_ns``) over the plan's instants in the same run:
  ``ratio_python_to_c`` = the Python median / the C median;
* ``kalman_design_seconds``: the Kalman filter's design along the plan (``lqr.kalman_gains``: the
  linearisation at the measurement instants and the covariance recursion), best of 3.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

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
        "c_step": _c_steps(PAPER_DESIGN, plan, ref, q_m, phi_m),
        "steps_us": all_steps,
        "kalman_design_seconds": kalman_seconds,
        "plan": "Case 2",
        "control_instants": n,
        "design_seconds": seconds,
        "design_parts_seconds": parts,
        "step_us": steps,
        "ratio_to_computed_torque": steps["lqr"] / steps["computed_torque"],
    }


def _c_steps(design, plan, ref, q_m, phi_m) -> dict:
    """``controller/bench`` on the LQR's plan file against the Python step, per sensor set."""
    from decoupled_rrr.simulation import c_controller as cc
    from decoupled_rrr.simulation.conditions import (
        Conditions,
        ControllerKind,
        ControllerSpec,
        LqrObserver,
        Sensor,
    )
    from decoupled_rrr.simulation.control import Controller

    build = subprocess.run(
        ["make", "-s", "-C", str(cc.CONTROLLER_DIR), "bench"], capture_output=True, text=True
    )
    if build.returncode != 0:
        return {"error": f"make -C controller bench failed: {build.stderr.strip()[-300:]}"}
    lqr_spec, out = ControllerSpec(kind=ControllerKind.LQR), {}
    kalman = ControllerSpec(kind=ControllerKind.LQR, lqr_observer=LqrObserver.KALMAN)
    encoders = Conditions(sensors=(Sensor.ACTUATORS,))
    for label, spec, cond in (
        ("platform", lqr_spec, Conditions()),
        ("encoders", lqr_spec, encoders),
        ("kalman", kalman, encoders),
    ):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "case2-lqr.plan"
            cc.export_plan(path, design, plan.trajectory, plan.dynamics.tau, spec, cond)
            run = subprocess.run(
                [str(cc.CONTROLLER_DIR / "bench"), str(path)], capture_output=True, text=True, check=True
            )
        last = dict(f.split("=") for f in run.stdout.strip().splitlines()[-1].split())
        phi = phi_m if label == "platform" else [None] * len(q_m)
        for _ in range(2):  # the second pass is timed (the first warms the caches and kernels)
            law, python = Controller(spec, design, ref, cond), []
            for k in range(len(q_m)):
                t0 = time.perf_counter_ns()
                law.torque(k, q_m[k], phi[k])
                python.append(time.perf_counter_ns() - t0)
        py_us = np.array(python) * 1e-3
        c_median = float(last["median_us"])
        out[label] = {
            "c_median_us": c_median,
            "c_p999_us": float(last["p999_us"]),
            "python_median_us": float(np.median(py_us)),
            "python_p999_us": float(np.quantile(py_us, 0.999)),
            "ratio_python_to_c": float(np.median(py_us)) / c_median,
        }
    return out
