"""Robots from files: the general model's inverse dynamics against Pinocchio's KKT, in the same run.

Both sides do the same work, from the task motion (x, xd, xdd) to the actuator torques:

* package: ``Robot.inverse_dynamics`` of ``decoupled_rrr.robots`` on 1e5 samples in one call
  (inverse geometry by the closed-form dyads, K qd = [0; xd], K qdd = [0; xdd] - gamma, the
  tree's Q, Phi_p^T lam = Q_p, tau = Q_a - Phi_a^T lam + friction; numpy over samples);
* baseline: the same robot's spanning tree in Pinocchio (``tests/test_robots_pinocchio.py``): the
  joint angles from the package's inverse geometry (batched, timed with the baseline), then per
  sample in a Python loop (Pinocchio has no batch API) the joint rates from its frame Jacobians
  and drifts, ``rnea`` and the n x n KKT solve. Timed on 2000 samples, its per-sample cost
  extrapolated.

Robots: the Scherbot five-bar (target: >= 20x the baseline per sample), the symmetric 3-RRR, and
the paper's robot read from ``examples/robots/decoupled_3rrr.toml`` through its fast path (the
hand-derived kernels: at ``dynamics.inverse_dynamics``'s speed) and through the general model.
Rounds alternate, best of each, so that the machine's load weighs on all alike.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from timing import best_of  # noqa: E402  (benchmarks/timing.py)

from decoupled_rrr.robots import load_robot  # noqa: E402

N_BATCH = 100_000
N_BASELINE = 2_000
TARGET = 20.0
SEED = 20180611
ROUNDS = 5
SPREAD = {"scherbot": [0.03, 0.03], "symmetric_3rrr": [0.05, 0.05, 0.4], "decoupled_3rrr": [0.1, 0.05, 3.0]}


def _states(robot, rng, spread):
    """N_BATCH regular states: N_BASELINE drawn and checked, then repeated with 1e-6 noise."""
    from test_robots_pinocchio import regular_states

    X, Xd, Xdd = regular_states(robot, rng, N_BASELINE, spread=np.array(spread), candidates=20 * N_BASELINE)
    reps = -(-N_BATCH // len(X))
    tile = lambda a: np.tile(a, (reps, 1))[:N_BATCH]  # noqa: E731
    X, Xd, Xdd = tile(X), tile(Xd), tile(Xdd)
    X = X + rng.normal(0, 1e-6, X.shape)
    return X, Xd, Xdd


def _one(name, rng) -> dict:
    from test_robots_pinocchio import PinocchioRobot

    robot = load_robot(ROOT / "examples" / "robots" / f"{name}.toml")
    X, Xd, Xdd = _states(robot, rng, SPREAD[name])
    res = robot.inverse_dynamics(X, Xd, Xdd, fast=False)
    assert res.crossable.all()
    base = PinocchioRobot(robot)
    Xb, Xdb, Xddb = X[:N_BASELINE], Xd[:N_BASELINE], Xdd[:N_BASELINE]
    ref = base.inverse_dynamics(res.q[:N_BASELINE], Xdb, Xddb)
    agreement = float((np.abs(res.tau[:N_BASELINE] - ref).max(-1) / np.abs(ref).max(-1)).max())

    def baseline():
        q = robot.inverse_geometry(Xb)
        return base.inverse_dynamics(q, Xdb, Xddb)

    t_general = t_base = t_fast = np.inf
    for _ in range(ROUNDS):
        t_general = min(t_general, best_of(lambda: robot.inverse_dynamics(X, Xd, Xdd, fast=False), 2)[0])
        t_base = min(t_base, best_of(baseline, 1)[0])
        if robot.fast_path:
            t_fast = min(t_fast, best_of(lambda: robot.inverse_dynamics(X, Xd, Xdd), 2)[0])
    per_base = t_base / N_BASELINE
    out = {
        "samples": N_BATCH,
        "general_seconds": t_general,
        "general_us_per_sample": 1e6 * t_general / N_BATCH,
        "baseline_us_per_sample": 1e6 * per_base,
        "ratio_general_vs_pinocchio": per_base * N_BATCH / t_general,
        "max_relative_torque_difference_vs_pinocchio": agreement,
        "coordinates": robot.model.tree.n,
        "closure_equations": robot.model.tree.m,
    }
    if robot.fast_path:
        from decoupled_rrr.dynamics import inverse_dynamics

        t_direct = min(
            best_of(lambda: inverse_dynamics(robot.design, X, Xd, Xdd), 3)[0] for _ in range(ROUNDS)
        )
        fast = robot.inverse_dynamics(X, Xd, Xdd)
        out.update(
            {
                "fast_path": robot.fast_path,
                "fast_path_us_per_sample": 1e6 * t_fast / N_BATCH,
                "dynamics_inverse_dynamics_us_per_sample": 1e6 * t_direct / N_BATCH,
                "fast_path_over_direct_call": t_fast / t_direct,
                "ratio_fast_path_vs_pinocchio": per_base * N_BATCH / t_fast,
                "max_relative_difference_general_vs_fast_path": float(
                    (np.abs(res.tau - fast.tau).max(-1) / np.abs(fast.tau).max(-1)).max()
                ),
            }
        )
    return out


def run() -> dict:
    try:
        import pinocchio  # noqa: F401
    except ImportError as exc:
        return {"error": f"baseline unavailable: {exc}"}
    rng = np.random.default_rng(SEED)
    out = {
        "baseline": "Pinocchio spanning tree + closures: Jacobians/drifts for joint rates, rnea, KKT solve, "
        "per sample",
        "baseline_timed_samples": N_BASELINE,
        "method": "numpy over samples: closed-form IGM, one batched LU of K for qd and qdd, Q over "
        "coordinate columns, Phi_p^T lam = Q_p",
    }
    for name in ("scherbot", "symmetric_3rrr", "decoupled_3rrr"):
        out[name] = _one(name, rng)
    ratio = out["scherbot"]["ratio_general_vs_pinocchio"]
    out["fivebar_target_ratio"] = TARGET
    out["fivebar_meets_target"] = bool(ratio >= TARGET)
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
