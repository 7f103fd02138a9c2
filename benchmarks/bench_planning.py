"""Planning speed: the paper's Case 2 and the optimised plan of the same motion.

Baseline in the same run: a plain implementation of Case 2 (each segment's 8 x 8 Hermite system
solved with numpy, then the torques sample by sample with the scalar model in a Python loop), so
the ratio says what the vectorised planner buys. Targets (issue 4): Case 2 < 10 ms, optimised
plan < 1 s.
"""

from __future__ import annotations

import math
import time
from math import factorial

import numpy as np

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.dynamics import DynamicModel, crossing_acceleration
from decoupled_rrr.planning import Method, plan_paper
from decoupled_rrr.singularities import orientation_singularities


def _best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def _midpoints(n):
    return (np.arange(n) + 0.5) * 1.5 / n


def plain_case2(samples: int = 1501):
    """Case 2 the plain way: explicit Hermite solves and a per-sample torque loop."""
    d = PAPER_DESIGN
    C = (-0.1, 0.45)
    phi_s = orientation_singularities(d, C).phi
    knots = np.array([0.0, 0.5, 1.0, 1.5])
    phis = np.array([math.pi / 2, phi_s[0], phi_s[1], math.pi / 2 + 2 * math.pi])
    data = [(phis[0], 0.0, 0.0, 0.0)]
    for k in (1, 2):
        v = phis[k] - phis[k - 1]
        a = float(crossing_acceleration(d, [C[0], C[1], phis[k]], [0, 0, v], [0, 0, 0]))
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
        tau[n] = model.torques((C[0], C[1], p), (0.0, 0.0, v), (0.0, 0.0, a))
    return tau


def run() -> dict:
    plan_paper()  # warm up (kernel compilation, imports)
    case2_s, case2 = _best(lambda: plan_paper(method=Method.CROSSING), 10)
    plain_s, plain_tau = _best(plain_case2, 3)
    opt_s, opt = _best(lambda: plan_paper(method=Method.OPTIMAL), 2)
    from decoupled_rrr.dynamics import inverse_dynamics

    tr = case2.motion.evaluate(_midpoints(1501))
    agree = float(np.max(np.abs(inverse_dynamics(PAPER_DESIGN, tr.x, tr.xd, tr.xdd).tau - plain_tau)))
    return {
        "case2_plan_seconds": case2_s,
        "case2_target_seconds": 0.010,
        "case2_meets_target": case2_s < 0.010,
        "baseline": "plain Case 2: numpy Hermite solves + per-sample scalar torque loop, 1501 samples (both singular instants excluded)",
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
    }
