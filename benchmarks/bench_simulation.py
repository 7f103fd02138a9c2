"""Simulated seconds per wall second for the paper's 1.5 s motion (Case 2) in MuJoCo.

Measured: ``simulate`` (the package: the planned torque of every RK4 stage read by MuJoCo from its
control table, the steps in MuJoCo's ``rollout`` with the state and sensors recorded at every step,
errors computed afterwards; ``simulation.engine``) at the default step, against the BASELINE of the
same run: a raw ``mj_step`` loop on the same model and step with a constant ``ctrl``, no callback
and no recording. The two are timed alternately (best of 7 each), so that the machine's load
weighs on both alike. ``ratio_to_raw`` = package speed / raw speed, i.e. the share of the bare
engine's speed the package keeps (1.0 would be no overhead); ``ratio_to_raw_pairs`` the ratio of
each alternating pair, its spread. A third loop timed with them, MuJoCo's ``rollout`` of the same
plain model with a constant ``ctrl`` (the loop in C, sensors recorded), splits what remains: the C
loop against the Python one, and the control table's cost (each RK4 stage's read of the motors'
time-stamped history, a binary search, 12 a step) that the package's loop pays and a bare loop
does not. ``ratio_to_raw_cpu`` is the ratio of the best CPU times of the calling thread (the work
all runs there): it does not count the waits for a core that other processes cause. An accuracy
sweep over the step (both torque holds, and implicitfast at the default step) shows what each step
buys: the step the accuracy needs is the largest one whose loop-closure error stays below 1e-6 m
(the issue's requirement) and whose peak phi tracking error stays below 1e-3 rad.
"""

from __future__ import annotations

import os
import time

import numpy as np
from timing import best_of  # noqa: E402  (benchmarks/timing.py)

_best = best_of  # (seconds, result) of the best of ``repeat`` calls


def run() -> dict:
    import mujoco
    from mujoco import rollout

    from decoupled_rrr import simulation as sim
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.planning import Method, plan_paper

    plan = plan_paper(PAPER_DESIGN, method=Method.CROSSING)
    tr, dy = plan.trajectory, plan.dynamics
    T = float(tr.time[-1] - tr.time[0])
    dt = sim.DEFAULT_TIMESTEP

    def package(**kw):
        return sim.simulate(PAPER_DESIGN, tr, dy.tau, q_ref=dy.q, qd_ref=dy.qd, qdd_ref=dy.qdd, **kw)

    load_before = os.getloadavg()[0]
    model = sim.load_model(PAPER_DESIGN, tr.x[0], timestep=dt)
    data = mujoco.MjData(model)
    n = int(round(T / dt))

    def raw():
        sim.assembled_state(model, data, PAPER_DESIGN, tr.x[0], tr.xd[0])
        data.ctrl[:] = dy.tau[len(tr) // 2]
        step = mujoco.mj_step
        for _ in range(n):
            step(model, data)

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0, warm = np.empty((1, mujoco.mj_stateSize(model, spec))), np.empty((1, model.nv))
    held, sensors = np.tile(dy.tau[len(tr) // 2], (1, n, 1)), np.empty((1, n, model.nsensordata))
    runner = rollout.Rollout(nthread=0)

    def rolled():
        sim.assembled_state(model, data, PAPER_DESIGN, tr.x[0], tr.xd[0])
        mujoco.mj_getState(model, data, state0[0], spec)
        warm[0] = data.qacc_warmstart
        runner.rollout(
            [model],
            [data],
            state0,
            held,
            skip_checks=True,
            nstep=n,
            initial_warmstart=warm,
            state=None,
            sensordata=sensors,
        )

    def timed(fn):  # (wall s, this thread's CPU s, result): the CPU time does not count waiting for a core
        w0, c0 = time.perf_counter(), time.thread_time()
        out = fn()
        return time.perf_counter() - w0, time.thread_time() - c0, out

    res = package(dt=dt)  # warm up
    walls = {"package": [], "loop": [], "raw": [], "rollout": []}
    cpus = {"package": [], "raw": [], "rollout": []}
    for _ in range(7):  # alternately, so that the load weighs on all alike
        for name, fn in (("package", lambda: package(dt=dt)), ("raw", raw), ("rollout", rolled)):
            w, c, out = timed(fn)
            walls[name].append(w)
            cpus[name].append(c)
            if name == "package":
                res = out
                walls["loop"].append(res.details["wall_seconds"])  # the stepping alone, recording included
    runner.close()
    wall_pkg, wall_loop, wall_raw, wall_roll = (min(walls[k]) for k in ("package", "loop", "raw", "rollout"))
    pairs = [r / p for r, p in zip(walls["raw"], walls["package"], strict=True)]
    wall_pd, res_pd = _best(lambda: package(dt=dt, feedback=(200.0, 10.0)))
    wall_step, res_step = _best(lambda: package(dt=dt, hold=sim.ControlHold.STEP))

    sweep = []
    for h in (1e-3, 5e-4, 2e-4, 1e-4):
        for hold in (sim.ControlHold.STAGE, sim.ControlHold.STEP):
            w, r = _best(lambda h=h, hold=hold: package(dt=h, hold=hold), repeat=1)
            sweep.append(
                {
                    "dt": h,
                    "hold": hold.value,
                    "integrator": "RK4",
                    "peak_phi_error": r.peak_phi_error,
                    "peak_closure_error": r.peak_closure_error,
                    "crossings_made": r.crossings_made,
                    "sim_seconds_per_wall_second": T / w,
                }
            )
    w, r = _best(lambda: package(dt=dt, integrator=sim.Integrator.IMPLICITFAST), repeat=1)
    sweep.append(
        {
            "dt": dt,
            "hold": "stage",
            "integrator": "implicitfast",
            "peak_phi_error": r.peak_phi_error,
            "peak_closure_error": r.peak_closure_error,
            "crossings_made": r.crossings_made,
            "sim_seconds_per_wall_second": T / w,
        }
    )
    ok = [
        s
        for s in sweep
        if s["integrator"] == "RK4"
        and s["hold"] == "stage"
        and s["peak_closure_error"] < 1e-6
        and s["peak_phi_error"] < 1e-3
    ]
    needed = max(ok, key=lambda s: s["dt"]) if ok else None

    return {
        "motion": "paper Case 2 (plan_paper, Method.CROSSING): C fixed, phi 90 -> 450 deg in 1.5 s, 2 "
        "crossings",
        "timestep": dt,
        "steps": n,
        "sim_seconds_per_wall_second": T / wall_pkg,
        "sim_seconds_per_wall_second_pd": T / wall_pd,
        "sim_seconds_per_wall_second_step_hold": T / wall_step,
        "baseline_raw_mj_step_sim_seconds_per_wall_second": T / wall_raw,
        "ratio_to_raw": wall_raw / wall_pkg,
        "ratio_meaning": "package speed / raw mj_step loop speed on the same model and step (1.0 = no "
        "overhead)",
        "ratio_to_raw_pairs": pairs,
        "ratio_to_raw_pairs_min_median_max": [min(pairs), float(np.median(pairs)), max(pairs)],
        "ratio_to_raw_cpu": min(cpus["raw"]) / min(cpus["package"]),
        "ratio_cpu_meaning": "the same ratio of the best CPU times of the calling thread (where all the work "
        "runs): "
        "immune to waiting for a core while other processes run, not to sharing one",
        "rollout_ratio_to_raw_cpu": min(cpus["raw"]) / min(cpus["rollout"]),
        "loop_ratio_to_raw": wall_raw / wall_loop,
        "loop_ratio_meaning": "the same with the package's stepping loop alone (recording included; without "
        "the "
        "set-up of its tables and reference and the evaluation of the run)",
        "rollout_ratio_to_raw": wall_raw / wall_roll,
        "rollout_meaning": "MuJoCo's rollout of the plain model, constant ctrl, sensors recorded / the raw "
        "mj_step "
        "loop (> 1: the loop in C saves Python's call per step)",
        "loop_ratio_to_rollout": wall_roll / wall_loop,
        "loop_to_rollout_meaning": "the package's stepping loop / that rollout: the rest is the control "
        "table (MuJoCo "
        "reads each motor's time-stamped history at every RK4 stage, a binary search over "
        "its samples, 12 a step) and the refills of its chunks",
        "wall_seconds_package_loop": wall_loop,
        "wall_seconds_rollout": wall_roll,
        "wall_seconds_alternating": walls,
        "cpu_seconds_alternating": cpus,
        "wall_seconds_package": wall_pkg,
        "wall_seconds_raw": wall_raw,
        "peak_phi_error": res.peak_phi_error,
        "peak_phi_error_pd": res_pd.peak_phi_error,
        "peak_phi_error_step_hold": res_step.peak_phi_error,
        "peak_closure_error": res.peak_closure_error,
        "crossings_made": res.crossings_made,
        "largest_step_meeting_accuracy": None if needed is None else needed["dt"],
        "speed_at_that_step": None if needed is None else needed["sim_seconds_per_wall_second"],
        "accuracy_sweep": sweep,
        "load_average_1min": [load_before, os.getloadavg()[0]],
        "target_ratio_to_raw": 0.9,
        "meets_target": bool(wall_raw / wall_pkg >= 0.9),
        "note": "best of 7 alternating (package, raw, rollout) or of 3 wall times; other processes on the "
        "machine make "
        "them noisy",
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
