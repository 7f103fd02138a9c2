"""The piecewise polynomials a run tabulates (issue 13): the not-a-knot cubic spline of the torques
against scipy's CubicSpline (oracle), the uniform-grid evaluation against the plain one, and the
shared compiled model left as it was by a run that diverged."""

from __future__ import annotations

import numpy as np
import pytest

from decoupled_rrr.simulation.reference import Hermite, _cubic_spline, _Linear


def _random_samples(rng, n, k=3):
    t = np.cumsum(rng.uniform(0.5, 1.5, n))
    return t, rng.normal(size=(n, k))


@pytest.mark.parametrize("n", [2, 3, 4, 5, 40])
def test_cubic_spline_is_scipys_not_a_knot_spline(rng, n):
    from scipy.interpolate import CubicSpline

    t, y = _random_samples(rng, n)
    ours, theirs = _cubic_spline(t, y), CubicSpline(t, y, axis=0)
    tt = np.concatenate([np.linspace(t[0], t[-1], 501), t])
    for nu in range(3):
        np.testing.assert_allclose(ours(tt, nu), theirs(tt, nu), rtol=1e-12, atol=1e-11)


class _Counting(Hermite):
    """A quintic that counts the times it is evaluated at by a plain call."""

    calls = 0

    def __call__(self, t, nu=0):
        type(self).calls += np.size(t)
        return super().__call__(t, nu)


@pytest.mark.parametrize(
    ("start", "step", "count", "fast"),
    [
        (0.0, 0.2, 51, True),  # 5 steps an interval, ending on the last knot
        (0.1, 0.2, 51, True),  # half a step after the first knot (the step-hold midpoints)
        (0.0, 1.0, 11, True),  # one step an interval
        (0.0, 0.2, 60, True),  # past the last knot: clipped there
        (0.0, 0.2, 17, True),  # ending before the last knot
        (0.0, 0.001, 10, True),  # a short fine grid: only the interval it reaches is tabulated
        (0.0, 0.3, 34, False),  # a step that does not divide the spacing
        (0.5, 0.5, 20, False),  # starting a whole step late
    ],
)
def test_grid_is_the_plain_evaluation_on_uniform_knots(rng, start, step, count, fast):
    t = np.arange(11.0)
    y, yd, ydd = (rng.normal(size=(11, 4)) for _ in range(3))
    h = _Counting(t, y, yd, ydd)
    times = start + step * np.arange(count)
    _Counting.calls = 0
    got = h.grid(start, step, count)
    inner = min(count, 10 * round(1 / step)) if fast else 0
    assert _Counting.calls == count - inner  # only the tail past the knots is evaluated the plain way
    np.testing.assert_allclose(got, Hermite.__call__(h, times), rtol=1e-13, atol=1e-13)


def test_grid_on_uneven_knots_is_the_plain_evaluation(rng):
    t, y = _random_samples(rng, 12)
    spline = _cubic_spline(t, y)
    times = t[0] + 0.25 * np.arange(40)
    np.testing.assert_array_equal(spline.grid(t[0], 0.25, 40), spline(times))
    linear = _Linear(t, y)
    np.testing.assert_array_equal(
        linear.grid(t[0], 0.25, 40),
        np.stack([np.interp(np.clip(times, t[0], t[-1]), t, y[:, i]) for i in range(3)], 1),
    )


def test_a_diverging_run_leaves_the_shared_model_as_compiled(tmp_path, monkeypatch):
    """The default run steps the cached compiled model itself; the callback replay after a divergence
    turns the motors' delay off on a copy, so the next run still reads its control table."""
    pytest.importorskip("mujoco")
    from decoupled_rrr import simulation as sim
    from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    from decoupled_rrr.simulation import engine
    from decoupled_rrr.simulation.mjcf import build_mjcf, compiled_model
    from decoupled_rrr.trajectory import Trajectory

    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT in the working folder
    t = np.linspace(0.0, 0.1, 11)
    x = np.tile(PAPER_START_POSE, (11, 1))
    tr = Trajectory(time=t, x=x, xd=np.zeros_like(x), xdd=np.zeros_like(x))
    r = sim.simulate(PAPER_DESIGN, tr, np.outer(t / 0.1, [1e8, 0.0, 0.0]))
    assert not r.details["completed"]
    model = compiled_model(
        build_mjcf(PAPER_DESIGN, x[0], timestep=sim.DEFAULT_TIMESTEP, ctrl_table=engine.CHUNK)
    )
    np.testing.assert_allclose(model.actuator_delay, engine.table_delay(sim.DEFAULT_TIMESTEP), rtol=1e-12)


def test_joint_reference_is_unwrapped_as_numpy_does(rng):
    """The reference skips np.unwrap when no step reaches pi; either way it is np.unwrap's result."""
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.simulation.reference import joint_reference

    smooth = np.cumsum(rng.normal(0.0, 0.05, (300, 3)), axis=0)
    wrapped = (np.cumsum(rng.normal(0.0, 1.5, (300, 3)), axis=0) + np.pi) % (2 * np.pi) - np.pi
    for q in (smooth, wrapped):
        got = joint_reference(PAPER_DESIGN, None, q, q, q)[0]
        np.testing.assert_array_equal(got, np.unwrap(q, axis=0))
    assert np.ptp(joint_reference(PAPER_DESIGN, None, wrapped, wrapped, wrapped)[0]) > 2 * np.pi
