"""The package's inverse dynamics against an independent engine: the robot built in Pinocchio.

Pinocchio sees the robot as a 7-joint tree with 4 loop-closure equations (``pinocchio_model``)
and solves the constrained inverse dynamics as a KKT system; its joint rates come from its own
frame Jacobians and drifts, not from the package's kinematics. Random seeded designs (lengths,
base positions, masses, inertias, centre-of-mass ratios including exact 0 and 1, working modes)
at random reachable regular poses with C moving and the platform turning (random xd, xdd).
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from pinocchio_model import ACTUATED, PinocchioRobot, build_model  # noqa: E402

from decoupled_rrr.design import Design  # noqa: E402
from decoupled_rrr.dynamics import inverse_dynamics, kinetic_energy  # noqa: E402
from decoupled_rrr.geometry import inverse_geometry  # noqa: E402
from decoupled_rrr.singularities import singularity_indicators  # noqa: E402

N_DESIGNS = 25
STATES_PER_DESIGN = 6
MIN_SINE = 0.15  # |sin| of every singularity indicator at the chosen poses
RTOL = 1e-9


def random_design(rng: np.random.Generator, k: int) -> Design:
    """A random physical design. Design k has one centre-of-mass ratio exactly 0 and one exactly 1
    (positions rotating with k over r1, r2, rp), and some inertias exactly 0."""
    L1, L2 = rng.uniform(0.2, 0.5, 3), rng.uniform(0.2, 0.5, 3)
    R = rng.uniform(0.05, 0.2)
    m1, m2, mp = rng.uniform(0.2, 2.0, 3), rng.uniform(0.2, 2.0, 3), rng.uniform(0.2, 2.0)
    ratios = rng.uniform(0.0, 1.0, 7)
    ratios[k % 7] = 0.0
    ratios[(k + 3) % 7] = 1.0
    r1, r2, rp = ratios[:3], ratios[3:6], ratios[6]
    I1 = m1 * L1**2 * rng.uniform(0.0, 0.15, 3)
    I2 = m2 * L2**2 * rng.uniform(0.0, 0.15, 3)
    I1[k % 3] = 0.0 if k % 2 else I1[k % 3]
    I2[(k + 1) % 3] = 0.0 if k % 3 == 0 else I2[(k + 1) % 3]
    # Ip is about C: the platform's inertia about its own centre of mass must be >= 0
    Ic = 0.0 if k % 4 == 0 else mp * R**2 * rng.uniform(0.0, 0.3)
    Ip = mp * (rp * R) ** 2 + Ic
    return Design(
        R=R,
        L1=tuple(L1),
        L2=tuple(L2),
        xO2=rng.uniform(0.05, 0.4),
        xO3=rng.uniform(-0.2, 0.3),
        yO3=rng.uniform(0.3, 0.8),
        m1=tuple(m1),
        m2=tuple(m2),
        I1=tuple(I1),
        I2=tuple(I2),
        r1=tuple(r1),
        r2=tuple(r2),
        mp=mp,
        Ip=Ip,
        rp=rp,
        working=tuple(int(s) for s in rng.choice([-1, 1], 3)),
    )


def regular_poses(rng, design: Design, n: int, candidates: int = 4000):
    """Up to n reachable poses where every singularity indicator has |sin| >= MIN_SINE."""
    x0 = 0.5 * design.xO2
    X = np.column_stack(
        [
            rng.uniform(x0 - 0.8, x0 + 0.8, candidates),
            rng.uniform(-0.8, 0.9, candidates),
            rng.uniform(-np.pi, np.pi, candidates),
        ]
    )
    X = X[inverse_geometry(design, X, mask=True).reachable.all(axis=-1)]
    if len(X) == 0:
        return X
    s = singularity_indicators(design, X)
    ok = (
        (np.abs(s.type1) >= MIN_SINE).all(-1)
        & (np.abs(s.fivebar) >= MIN_SINE)
        & (np.abs(s.orientation) >= MIN_SINE)
    )
    return X[ok][:n]


def _cases():
    rng = np.random.default_rng(20120611)
    cases, k = [], 0
    while len(cases) < N_DESIGNS:
        design = random_design(rng, k)
        k += 1
        X = regular_poses(rng, design, STATES_PER_DESIGN)
        if len(X) < STATES_PER_DESIGN:
            continue  # this design has too small a regular workspace; draw another
        n = len(X)
        Xd = np.column_stack([rng.normal(0, 0.5, (n, 2)), rng.normal(0, 3.0, n)])
        Xdd = np.column_stack([rng.normal(0, 3.0, (n, 2)), rng.normal(0, 20.0, n)])
        cases.append((design, X, Xd, Xdd))
    return cases


CASES = _cases()


@pytest.fixture(scope="module")
def solved():
    """For each case: (design, X, Xd, Xdd, package result, Pinocchio robot, Pinocchio result)."""
    out = []
    for design, X, Xd, Xdd in CASES:
        robot = PinocchioRobot(design)
        out.append(
            (
                design,
                X,
                Xd,
                Xdd,
                inverse_dynamics(design, X, Xd, Xdd),
                robot,
                robot.inverse_dynamics(X, Xd, Xdd),
            )
        )
    return out


def _rel_err(a, b, floor=1e-12):
    """max |a - b| over each sample, relative to that sample's max |b| (with an absolute floor)."""
    return np.max(np.abs(a - b), axis=-1) / np.maximum(np.max(np.abs(b), axis=-1), floor)


def test_cases_cover_the_brief():
    designs = [c[0] for c in CASES]
    assert sum(len(c[1]) for c in CASES) >= 100
    ratios = np.array([d.r1 + d.r2 + (d.rp,) for d in designs])
    # every ratio is exactly 0 in some design and exactly 1 in another
    assert ((ratios == 0).any(axis=0) & (ratios == 1).any(axis=0)).all()
    assert any(min(d.I1 + d.I2) == 0 for d in designs)
    assert len({d.working for d in designs}) > 1
    for _, _X, Xd, Xdd in CASES:
        assert np.all(np.abs(Xd[:, :2]) > 0) and np.all(np.abs(Xdd[:, :2]) > 0)  # C moves


def test_tree_is_assembled_at_the_package_joint_angles(solved):
    """Frames end22 = C and end23 = B3, and the platform frame at the pose, in Pinocchio's own FK."""
    for _design, X, _, _, _, robot, res in solved:
        for q, x in zip(res.q, X, strict=False):
            assert np.max(np.abs(robot.constraint_residual(q))) < 1e-12
            p = robot.platform_pose(q)
            assert np.allclose(p[:2], x[:2], rtol=0, atol=1e-12)
            assert abs(np.angle(np.exp(1j * (p[2] - x[2])))) < 1e-12


def test_joint_state_satisfies_constraints(solved):
    """Jc v = 0, and finite differences of the constraint along (v, a) vanish to second order."""
    h = 1e-5
    for _design, _X, _Xd, _Xdd, _, robot, res in solved[:5]:
        for q, v, a in zip(res.q, res.v, res.a, strict=False):
            assert np.max(np.abs(robot.constraint_jacobian(q) @ v)) < 1e-12 * max(1.0, np.max(np.abs(v)))
            g = [robot.constraint_residual(q + s * h * v + 0.5 * (s * h) ** 2 * a) for s in (-1.0, 1.0)]
            # central second difference ~ d2/dt2 of the residual = 0 (up to O(h^2) and rounding)
            second = (g[0] + g[1] - 2 * robot.constraint_residual(q)) / h**2
            assert np.max(np.abs(second)) < 1e-4 * max(1.0, np.max(np.abs(a)))


def test_actuated_rates_match_package(solved):
    """Pinocchio's actuated v, a (from its own Jacobians and drifts) equal the package's qd, qdd."""
    worst = 0.0
    for _, _, _, _, ref, _, res in solved:
        worst = max(
            worst, _rel_err(ref.qd, res.v[:, ACTUATED]).max(), _rel_err(ref.qdd, res.a[:, ACTUATED]).max()
        )
    assert worst < RTOL


def test_torques_match_pinocchio_kkt(solved):
    worst = 0.0
    for design, X, _, _, ref, _, res in solved:
        assert ref.crossable.all() and not ref.singular.any()
        err = _rel_err(ref.tau, res.tau)
        worst = max(worst, err.max())
        assert err.max() < RTOL, (design, X[np.argmax(err)], ref.tau[np.argmax(err)], res.tau[np.argmax(err)])
    print(f"max relative torque error vs Pinocchio KKT: {worst:.3e}")


def test_torque_only_path_matches_pinocchio_kkt(solved):
    """decoupled_rrr.torques (the compiled torque-only kernel, fast-math flags) and DynamicModel.torques
    keep the full model's agreement with Pinocchio, and equal the full model to ~1e-12."""
    from decoupled_rrr import DynamicModel, torques

    worst = 0.0
    for design, X, Xd, Xdd, ref, _, res in solved:
        tau = torques(design, X, Xd, Xdd)
        worst = max(worst, _rel_err(tau, res.tau).max())
        assert _rel_err(tau, res.tau).max() < RTOL
        assert _rel_err(tau, ref.tau).max() < 1e-12
        model = DynamicModel(design)
        one = np.array([model.torques(X[k], Xd[k], Xdd[k]) for k in range(len(X))])
        assert _rel_err(one, ref.tau).max() < 1e-12
    print(f"max relative torque error of the torque-only path vs Pinocchio KKT: {worst:.3e}")


def test_kinetic_energy_matches_pinocchio(solved):
    for design, X, Xd, _, _, robot, res in solved:
        T_pin = np.array([robot.kinetic_energy(q, v) for q, v in zip(res.q, res.v, strict=False)])
        T_pkg = kinetic_energy(design, X, Xd)
        assert np.all(T_pin > 0)
        assert np.allclose(T_pkg, T_pin, rtol=RTOL, atol=1e-15)
        # and Pinocchio's own kinetic-energy algorithm agrees with 0.5 v^T M v
        T_alg = [
            pin.computeKineticEnergy(robot.model, robot.data, q, v)
            for q, v in zip(res.q, res.v, strict=False)
        ]
        assert np.allclose(T_alg, T_pin, rtol=1e-12)


def test_every_parameter_moves_the_torques(solved):
    """The comparison is sharp: changing any mass parameter by 1 % changes Pinocchio's torques at
    these states by far more than the tolerance, so no parameter is ignored by both sides.

    Ip goes up and the others down, so that the changed design stays valid (ratios <= 1 and
    Ip >= mp (rp R)^2)."""
    design, X, Xd, Xdd, _, robot, base = solved[1]
    for name in ("m1", "m2", "I1", "I2", "r1", "r2", "mp", "Ip", "rp"):
        v = getattr(design, name)
        factor = 1.01 if name == "Ip" else 0.99
        if isinstance(v, tuple):
            k = int(np.argmax(v))  # the largest entry is never an exact 0
            changed = list(v)
            changed[k] = v[k] * factor
            changed = tuple(changed)
        else:
            changed = v * factor
        other = PinocchioRobot(design.replace(**{name: changed})).inverse_dynamics(X, Xd, Xdd)
        assert _rel_err(other.tau, base.tau).max() > 1e3 * RTOL, name


def test_negative_platform_inertia_is_rejected():
    d = Design()
    with pytest.raises(ValueError, match="centre of mass"):  # the design itself refuses it now
        build_model(d.replace(Ip=0.5 * d.mp * (d.rp * d.R) ** 2))
