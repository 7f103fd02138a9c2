"""Inverse dynamics: the package's batch and single-sample paths against a Pinocchio KKT baseline.

Both sides do the same work, from the platform motion (x, xd, xdd) to the three actuator torques:

* package, with no backend argument (the C kernels generated from ``kernels/source.py``, built
  with the package): :func:`decoupled_rrr.dynamics.inverse_dynamics` on 1e5 samples in one call
  (batch, the full model), :func:`decoupled_rrr.torques` on the same samples into a reused buffer
  (the torque-only path), and :meth:`DynamicModel.torques` / ``inverse_dynamics`` / ``torques`` on
  one sample (latency);
* baseline: the robot as a 7-joint Pinocchio tree with 4 loop-closure equations
  (``tests/pinocchio_model.py``): the joint angles from the package's inverse geometry (batched,
  timed with the baseline), then per sample in a Python loop (Pinocchio has no batch API) the
  joint velocities and accelerations from frame Jacobians and drifts, ``rnea`` and the 7 x 7 KKT
  solve. It is timed on 2000 samples and its per-sample cost extrapolated to the batch.

The samples are random regular poses of the paper's design (Section 3.2) with C moving and the
platform turning. The three are timed in alternating rounds (best of each), so that the machine's
load weighs on all alike; the torque-only path is also timed on one thread. Targets (issue 24):
torque-only throughput >= 400 x the baseline's (the full model was to reach 300 x, issue 13), one
sample through ``inverse_dynamics`` <= 3 us, ``DynamicModel.torques`` <= 1 us.

Also the rest-to-rest optimal plan of 1000 turns with C fixed (issue 24: <= 2 s), against the
crossing method's plan of the same motion in the same run.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from timing import best_of, best_wall_and_cpu  # noqa: E402  (benchmarks/timing.py)

from decoupled_rrr.design import PAPER_DESIGN  # noqa: E402
from decoupled_rrr.dynamics import DynamicModel, inverse_dynamics, torques  # noqa: E402
from decoupled_rrr.dynamics.kernel import PARALLEL_SAMPLES, THREADS, constants, flat_constants  # noqa: E402
from decoupled_rrr.geometry import inverse_geometry  # noqa: E402
from decoupled_rrr.kernels import backends  # noqa: E402
from decoupled_rrr.singularities import singularity_indicators  # noqa: E402

N_BATCH = 100_000
N_BASELINE = 2_000
THROUGHPUT_TARGET = 300.0
TORQUE_ONLY_TARGET = 400.0
LATENCY_TARGET_US = 3.0
MODEL_LATENCY_TARGET_US = 1.0
PLAN_TURNS = 1000
PLAN_TARGET_SECONDS = 2.0
SEED = 20120611
ROUNDS = 7


def samples(design, n, rng, *, min_sine=0.1):
    """n random reachable poses away from singularities, with random twists and accelerations."""
    found, count = [], 0
    while count < n:
        m = 4 * n
        X = np.column_stack(
            [rng.uniform(-0.45, 0.55, m), rng.uniform(-0.2, 0.66, m), rng.uniform(-np.pi, np.pi, m)]
        )
        X = X[inverse_geometry(design, X, mask=True).reachable.all(-1)]
        s = singularity_indicators(design, X)
        ok = (
            (np.abs(s.type1) >= min_sine).all(-1)
            & (np.abs(s.fivebar) >= min_sine)
            & (np.abs(s.orientation) >= min_sine)
        )
        found.append(X[ok])
        count += int(ok.sum())
    X = np.concatenate(found)[:n]
    Xd = np.column_stack([rng.normal(0, 0.3, (n, 2)), rng.normal(0, 3.0, n)])
    Xdd = np.column_stack([rng.normal(0, 2.0, (n, 2)), rng.normal(0, 20.0, n)])
    return X, Xd, Xdd


def _best(fn, repeats):
    """Best wall time of ``repeats`` calls, s."""
    return best_of(fn, repeats)[0]


def _latency_us(fn, *, inner=200, outer=100):
    """Median over ``outer`` repeats of the mean time of ``inner`` calls, us."""
    per = []
    for _ in range(outer):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        per.append((time.perf_counter() - t0) / inner)
    return 1e6 * statistics.median(per)


def _plan_1000_turns() -> dict:
    """The rest-to-rest plan of PLAN_TURNS turns (C fixed, 100 samples a turn), optimal and crossing."""
    from decoupled_rrr.planning import Method, MotionSpec, plan_motion

    n = PLAN_TURNS
    spec = dict(turns=n, duration=1.5 * n, samples=100 * n + 1)
    plan_motion(PAPER_DESIGN, MotionSpec(turns=2, duration=3.0, samples=201, method=Method.OPTIMAL))  # warm
    opt_s, opt_cpu, opt = best_wall_and_cpu(
        lambda: plan_motion(PAPER_DESIGN, MotionSpec(method=Method.OPTIMAL, **spec)), 3
    )
    cross_s, cross_cpu, _ = best_wall_and_cpu(lambda: plan_motion(PAPER_DESIGN, MotionSpec(**spec)), 3)
    return {
        "plan_rest_to_rest_turns": n,
        "plan_rest_to_rest_optimal_seconds": opt_s,
        "plan_rest_to_rest_optimal_cpu_seconds": opt_cpu,
        "plan_rest_to_rest_baseline": "the crossing method's rest-to-rest plan of the same turns and samples",
        "plan_rest_to_rest_crossing_cpu_seconds": cross_cpu,
        "plan_rest_to_rest_optimal_vs_crossing": opt_s / cross_s,
        "plan_rest_to_rest_optimal_target_seconds": PLAN_TARGET_SECONDS,
        "plan_rest_to_rest_optimal_meets_target": bool(opt_s <= PLAN_TARGET_SECONDS),
        "plan_rest_to_rest_crossing_seconds": cross_s,
        "plan_rest_to_rest_crossings": len(opt.singular_times),
    }


def run() -> dict:
    design = PAPER_DESIGN
    rng = np.random.default_rng(SEED)
    X, Xd, Xdd = samples(design, N_BATCH, rng)

    # --- package (full model, torque-only) and the Pinocchio KKT baseline, timed in alternating rounds
    res = inverse_dynamics(design, X, Xd, Xdd)
    assert res.crossable.all()
    out = np.empty_like(X)
    torques(design, X, Xd, Xdd, out=out)
    torque_agreement = float((np.abs(out - res.tau).max(-1) / np.abs(res.tau).max(-1)).max())
    try:
        from pinocchio_model import PinocchioRobot

        robot = PinocchioRobot(design)
    except ImportError as exc:
        return {"error": f"baseline unavailable: {exc}"}
    Xb, Xdb, Xddb = X[:N_BASELINE], Xd[:N_BASELINE], Xdd[:N_BASELINE]
    base = robot.inverse_dynamics(Xb, Xdb, Xddb)  # warm-up, and the agreement check below
    t_batch = t_torques = t_torques_1 = t_base = c_torques = np.inf
    jit = backends.compiled()
    a = flat_constants(constants(design))
    for _ in range(ROUNDS):  # alternately, so that the machine's load weighs on all alike
        t_batch = min(t_batch, _best(lambda: inverse_dynamics(design, X, Xd, Xdd), 2))
        w, c, _ = best_wall_and_cpu(lambda: torques(design, X, Xd, Xdd, out=out), 3)
        t_torques, c_torques = min(t_torques, w), min(c_torques, c)
        t_torques_1 = min(t_torques_1, _best(lambda: jit.torques_batch(a, X, Xd, Xdd, out), 3))  # one thread
        t_base = min(t_base, _best(lambda: robot.inverse_dynamics(Xb, Xdb, Xddb), 1))
    pkg_throughput = N_BATCH / t_batch
    torque_throughput = N_BATCH / t_torques
    base_per_sample = t_base / N_BASELINE
    base_throughput = 1.0 / base_per_sample
    scale = np.maximum(np.abs(base.tau).max(-1), 1e-12)
    agreement = float((np.abs(res.tau[:N_BASELINE] - base.tau).max(-1) / scale).max())

    # --- single sample --------------------------------------------------------------------
    model = DynamicModel(design)
    x1, xd1, xdd1 = (tuple(map(float, a[0])) for a in (X, Xd, Xdd))
    xa, xda, xdda = X[0].copy(), Xd[0].copy(), Xdd[0].copy()
    assert np.allclose(model.torques(x1, xd1, xdd1), res.tau[0], rtol=1e-12, atol=1e-14)
    lat_model = _latency_us(lambda: model.torques(x1, xd1, xdd1), inner=500)
    lat_id = _latency_us(lambda: inverse_dynamics(design, xa, xda, xdda), inner=100)
    out1 = np.empty(3)
    lat_torques = _latency_us(lambda: torques(design, xa, xda, xdda, out=out1), inner=200)

    ratio = pkg_throughput / base_throughput
    torque_ratio = torque_throughput / base_throughput
    torque_ratio_1 = N_BATCH / t_torques_1 / base_throughput
    return {
        "design": "PAPER_DESIGN (Section 3.2), random regular poses, C moving and platform turning",
        "batch_samples": N_BATCH,
        "package_batch_seconds": t_batch,
        "package_batch_samples_per_s": pkg_throughput,
        "package_batch_us_per_sample": 1e6 * t_batch / N_BATCH,
        "baseline": "Pinocchio tree + 4 loop closures: Jacobians/drifts for joint rates, rnea, KKT solve",
        "baseline_timed_samples": N_BASELINE,
        "baseline_us_per_sample": 1e6 * base_per_sample,
        "baseline_samples_per_s": base_throughput,
        "baseline_extrapolated_batch_seconds": base_per_sample * N_BATCH,
        "throughput_ratio_vs_pinocchio": ratio,
        "throughput_ratio_target": THROUGHPUT_TARGET,
        "throughput_ratio_meets_target": bool(ratio >= THROUGHPUT_TARGET),
        "max_relative_torque_error_vs_pinocchio": agreement,
        "torque_only_batch_seconds": t_torques,
        "torque_only_batch_us_per_sample": 1e6 * t_torques / N_BATCH,
        "torque_only_throughput_ratio_vs_pinocchio": torque_ratio,
        "torque_only_throughput_ratio_target": TORQUE_ONLY_TARGET,
        "torque_only_meets_target": bool(torque_ratio >= TORQUE_ONLY_TARGET),
        "torque_only_speedup_vs_full_model": t_batch / t_torques,
        "torque_only_threads": f"{THREADS} threads (one slice each) from {PARALLEL_SAMPLES} samples",
        "torque_only_batch_cpu_seconds": c_torques,
        "torque_only_two_thread_speedup_vs_one": t_torques_1 / t_torques,
        "torque_only_one_thread_us_per_sample": 1e6 * t_torques_1 / N_BATCH,
        "torque_only_one_thread_ratio_vs_pinocchio": torque_ratio_1,
        "torque_only_max_relative_difference_vs_full_model": torque_agreement,
        "single_sample_dynamic_model_torques_us": lat_model,
        "single_sample_inverse_dynamics_us": lat_id,
        "single_sample_torques_us": lat_torques,
        "single_sample_target_us": LATENCY_TARGET_US,
        "single_sample_dynamic_model_target_us": MODEL_LATENCY_TARGET_US,
        "single_sample_dynamic_model_meets_target": bool(lat_model <= MODEL_LATENCY_TARGET_US),
        "single_sample_inverse_dynamics_meets_target": bool(lat_id <= LATENCY_TARGET_US),
        "single_sample_dynamic_model_speedup_vs_pinocchio": base_per_sample * 1e6 / lat_model,
        **_plan_1000_turns(),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
