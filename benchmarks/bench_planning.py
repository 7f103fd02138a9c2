"""Planning speed: the paper's Case 2, the optimised plan against the number of turns, and the spin.

Baselines in the same run:

* Case 2 against a plain implementation of it (each segment's 8 x 8 Hermite system solved with
  numpy, then the torques sample by sample with the scalar model in a Python loop): what the
  vectorised planner buys (issue 4: Case 2 < 10 ms, optimised plan < 1 s);
* the optimal plan of N turns with C fixed (1.5 s per turn, 301 samples per turn) against the
  crossing method's plan of the same motion (linear in turns) and against its own 1-turn cost
  (issue 13: 10 turns <= 1 s, 50 turns <= 5 s, cost per turn flat within 2x from 1 to 50 turns);
* a 1000-turn continuous spin (``MotionSpec(spin=True)``, one period planned and repeated), planned
  with its torques, against the crossing method's rest-to-rest plan of the same 1000 turns
  (issue 13: <= 2 s).
"""

from __future__ import annotations

import math
from math import factorial

import numpy as np
from timing import best_of, best_wall_and_cpu  # noqa: E402  (benchmarks/timing.py)

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics import DynamicModel, crossing_acceleration
from decoupled_rrr.planning import Method, MotionSpec, plan_motion, plan_paper, plan_turn
from decoupled_rrr.singularities import orientation_singularities

C0 = (-0.1, 0.45)
TURNS = (1, 2, 5, 10, 50)
SPIN_TURNS = 1000


_best = best_of  # (seconds, result) of the best of ``repeat`` calls


def _midpoints(n):
    return (np.arange(n) + 0.5) * 1.5 / n


def plain_case2(samples: int = 1501):
    """Case 2 the plain way: explicit Hermite solves and a per-sample torque loop."""
    d = PAPER_DESIGN
    phi_s = orientation_singularities(d, C0).phi
    knots = np.array([0.0, 0.5, 1.0, 1.5])
    phis = np.array([math.pi / 2, phi_s[0], phi_s[1], math.pi / 2 + 2 * math.pi])
    data = [(phis[0], 0.0, 0.0, 0.0)]
    for k in (1, 2):
        v = phis[k] - phis[k - 1]
        a = float(crossing_acceleration(d, [C0[0], C0[1], phis[k]], [0, 0, v], [0, 0, 0]))
        data.append((phis[k], v, a, 0.0))
    data.append((phis[3], 0.0, 0.0, 0.0))
    coeffs = []
    for k in range(3):
        h = knots[k + 1] - knots[k]
        M = np.zeros((8, 8))
        rhs = np.zeros(8)
        for dd in range(4):
            M[dd, dd] = factorial(dd)
            rhs[dd] = data[k][dd]
            for m in range(dd, 8):
                M[4 + dd, m] = factorial(m) / factorial(m - dd) * h ** (m - dd)
            rhs[4 + dd] = data[k + 1][dd]
        coeffs.append(np.linalg.solve(M, rhs))
    model = DynamicModel(d)
    t = _midpoints(samples)  # the plain loop has no limit at a singular instant: avoid the knots
    tau = np.empty((samples, 3))
    for n, tn in enumerate(t):
        k = min(int(tn / 0.5), 2)
        tau_ = tn - knots[k]
        c = coeffs[k]
        p = sum(c[m] * tau_**m for m in range(8))
        v = sum(m * c[m] * tau_ ** (m - 1) for m in range(1, 8))
        a = sum(m * (m - 1) * c[m] * tau_ ** (m - 2) for m in range(2, 8))
        tau[n] = model.torques((C0[0], C0[1], p), (0.0, 0.0, v), (0.0, 0.0, a))
    return tau


def _turn(turns, method):
    return plan_turn(
        PAPER_DESIGN,
        C0,
        method=method,
        turns=turns,
        duration=1.5 * turns,
        phi_start=math.pi / 2,
        samples=301 * turns,
        max_iter=300,
    )


def _turns() -> dict:
    rows = []
    for n in TURNS:
        opt_s, opt = _best(lambda n=n: _turn(n, Method.OPTIMAL), 3 if n <= 10 else 2)
        cross_s, cross = _best(lambda n=n: _turn(n, Method.CROSSING), 3)
        rows.append(
            {
                "turns": n,
                "optimal_seconds": opt_s,
                "optimal_seconds_per_turn": opt_s / n,
                "crossing_seconds": cross_s,
                "optimal_vs_crossing_time_ratio": opt_s / cross_s,
                "evaluations": opt.optimiser["evaluations"],
                "parameters": opt.optimiser["parameters"],
                "segments_evaluated": opt.optimiser["segments_evaluated"],
                "optimal_peak_tau": float(opt.peak_tau.max()),
                "crossing_peak_tau": float(cross.peak_tau.max()),
                "min_crossing_speed": float(opt.crossing_speeds.min()),
                "unbounded": bool(opt.unbounded),
            }
        )
    per_turn = np.array([r["optimal_seconds_per_turn"] for r in rows])
    for r in rows:
        r["per_turn_vs_1_turn"] = r["optimal_seconds_per_turn"] / per_turn[0]
    by = {r["turns"]: r for r in rows}
    return {
        "optimal_vs_turns": rows,
        "optimal_10_turns_seconds": by[10]["optimal_seconds"],
        "optimal_10_turns_target_seconds": 1.0,
        "optimal_50_turns_seconds": by[50]["optimal_seconds"],
        "optimal_50_turns_target_seconds": 5.0,
        "per_turn_cost_max_over_min": float(per_turn.max() / per_turn.min()),
        "per_turn_cost_max_vs_1_turn": float(per_turn.max() / per_turn[0]),
        "per_turn_cost_meaning": "optimal seconds per turn, max over 1..50 turns / the 1-turn plan's (<= 2: "
        "flat "
        "or falling; the min is the 50-turn plan's, whose periodic core costs no more per turn)",
        "turns_meet_targets": bool(
            by[10]["optimal_seconds"] <= 1.0
            and by[50]["optimal_seconds"] <= 5.0
            and per_turn.max() / per_turn[0] <= 2.0
        ),
    }


def _spin() -> dict:
    n = SPIN_TURNS
    spec = dict(turns=n, duration=1.5 * n, samples=100 * n + 1)
    spin_s, spin_cpu, spin = best_wall_and_cpu(
        lambda: plan_motion(PAPER_DESIGN, MotionSpec(spin=True, **spec)), 3
    )
    opt_s, opt_cpu, opt = best_wall_and_cpu(
        lambda: plan_motion(PAPER_DESIGN, MotionSpec(spin=True, method=Method.OPTIMAL, **spec)), 2
    )
    rest_s, rest_cpu, rest = best_wall_and_cpu(lambda: plan_motion(PAPER_DESIGN, MotionSpec(**spec)), 1)
    return {
        "spin_crossing_cpu_seconds": spin_cpu,
        "spin_optimal_cpu_seconds": opt_cpu,
        "spin_baseline_cpu_seconds": rest_cpu,
        "spin_turns": n,
        "spin_samples": len(spin.trajectory),
        "spin_crossing_seconds": spin_s,
        "spin_optimal_seconds": opt_s,
        "spin_target_seconds": 2.0,
        "spin_meets_target": bool(max(spin_s, opt_s) <= 2.0),
        "spin_baseline": f"crossing method, rest to rest, the same {n} turns and samples",
        "spin_baseline_seconds": rest_s,
        "spin_crossing_speedup_vs_baseline": rest_s / spin_s,
        "spin_optimal_speedup_vs_baseline": rest_s / opt_s,
        "spin_crossings": len(spin.singular_times),
        "spin_unbounded": bool(spin.unbounded or opt.unbounded),
        "spin_max_condition_residual": float(max(spin.max_condition_residual, opt.max_condition_residual)),
        "spin_crossing_peak_tau": float(spin.peak_tau.max()),
        "spin_optimal_peak_tau": float(opt.peak_tau.max()),
        "baseline_peak_tau": float(rest.peak_tau.max()),
        "spin_mean_speed": spin.spin["mean_speed"],
    }


def run() -> dict:
    plan_paper()  # warm up (kernel compilation, imports)
    _turn(2, Method.OPTIMAL)
    case2_s, case2 = _best(lambda: plan_paper(method=Method.CROSSING), 10)
    plain_s, plain_tau = _best(plain_case2, 3)
    opt_s, opt = _best(lambda: plan_paper(method=Method.OPTIMAL), 3)
    from decoupled_rrr.dynamics import inverse_dynamics

    tr = case2.motion.evaluate(_midpoints(1501))
    agree = float(np.max(np.abs(inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd).tau - plain_tau)))
    return {
        "case2_plan_seconds": case2_s,
        "case2_target_seconds": 0.010,
        "case2_meets_target": case2_s < 0.010,
        "baseline": "plain Case 2: numpy Hermite solves + per-sample scalar torque loop, 1501 samples (both "
        "singular instants excluded)",
        "baseline_seconds": plain_s,
        "case2_speedup_vs_plain": plain_s / case2_s,
        "case2_vs_plain_max_abs_tau_difference": agree,
        "optimal_plan_seconds": opt_s,
        "optimal_target_seconds": 1.0,
        "optimal_meets_target": opt_s < 1.0,
        "optimal_evaluations": opt.optimiser["evaluations"],
        "optimal_evaluations_per_second": opt.optimiser["evaluations_per_second"],
        "case2_peak_tau": case2.peak_tau.tolist(),
        "optimal_peak_tau": opt.peak_tau.tolist(),
        "peak_reduction_factor": float(case2.peak_tau.max() / opt.peak_tau.max()),
        **_turns(),
        **_spin(),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
