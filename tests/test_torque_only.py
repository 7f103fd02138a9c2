"""The torque-only compiled path (issue 13): ``decoupled_rrr.torques`` and ``DynamicModel.torques``
give the full model's torques (same kernel source, in C), the same finite limit or inf
at singular samples, the same errors, and write into a buffer the caller reuses."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import random_design, random_poses

import decoupled_rrr
from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import DynamicModel, crossing_acceleration, inverse_dynamics, torques
from decoupled_rrr.errors import InputError, SingularityError, SingularityWarning, UnreachableError
from decoupled_rrr.kernels import backends, source
from decoupled_rrr.singularities import SINGULAR_SINE, orientation_singularities

C0 = (-0.1, 0.45)
PHI_S = orientation_singularities(PAPER_DESIGN, C0).phi


def _state(rng, d, n):
    x = random_poses(rng, d, n, min_sine=0.05)
    return x, rng.normal(0, 1, (n, 3)) * [0.3, 0.3, 3.0], rng.normal(0, 1, (n, 3)) * [2.0, 2.0, 20.0]


def _rel(a, b):
    return np.max(np.abs(a - b) / np.maximum(np.abs(b).max(-1, keepdims=True), 1e-12))


def test_exported_at_the_top_level():
    assert decoupled_rrr.torques is torques and decoupled_rrr.DynamicModel is DynamicModel
    assert "torques" in decoupled_rrr.__all__ and "DynamicModel" in decoupled_rrr.__all__


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_equals_the_full_model_at_random_states(rng, backend):
    if backend == "compiled" and backends.compiled() is None:
        pytest.skip("the C kernels are not built")
    for _ in range(6):
        d = random_design(rng)
        x, xd, xdd = _state(rng, d, 200)
        ref = inverse_dynamics(d, x, xd, xdd)
        assert _rel(torques(d, x, xd, xdd, backend=backend), ref.tau) < 1e-12
        model = DynamicModel(d, backend=backend)
        one = np.array([model.torques(x[k], xd[k], xdd[k]) for k in range(10)])
        assert _rel(one, ref.tau[:10]) < 1e-12


def test_shapes_and_the_reusable_buffer(rng):
    x, xd, xdd = _state(rng, PAPER_DESIGN, 12)
    ref = inverse_dynamics(PAPER_DESIGN, x, xd, xdd).tau
    out = np.empty((12, 3))
    got = torques(PAPER_DESIGN, x, xd, xdd, out=out)
    assert got is out and _rel(out, ref) < 1e-12
    out[:] = 0.0
    torques(PAPER_DESIGN, x, xd, xdd, out=out)  # written again in place
    assert _rel(out, ref) < 1e-12
    assert torques(PAPER_DESIGN, x[0], xd[0], xdd[0]).shape == (3,)
    grid = torques(PAPER_DESIGN, x.reshape(3, 4, 3), xd.reshape(3, 4, 3), xdd.reshape(3, 4, 3))
    assert grid.shape == (3, 4, 3) and _rel(grid.reshape(-1, 3), ref) < 1e-12
    for bad in (
        np.empty((12, 3), dtype=np.float32),
        np.empty((11, 3)),
        np.empty((3, 12)).T,
        [[0.0] * 3] * 12,
    ):
        with pytest.raises(InputError, match="out must be"):
            torques(PAPER_DESIGN, x, xd, xdd, out=bad)
    with pytest.raises(InputError, match="xd has shape"):
        torques(PAPER_DESIGN, x, xd[:5], xdd)


def _at_crossing(phi_s, v=2.0, n_regular=4):
    """Samples of a crossing motion: the singular instant first, then regular neighbours."""
    x0 = np.array([C0[0], C0[1], phi_s])
    a = float(crossing_acceleration(PAPER_DESIGN, x0, [0, 0, v], [0, 0, 0]))
    t = np.concatenate([[0.0], np.linspace(1e-3, 1e-2, n_regular)])[:, None]
    j = np.array([0.0, 0.0, 3.0])
    x = x0 + np.array([0, 0, v]) * t + np.array([0, 0, a]) * t**2 / 2 + j * t**3 / 6
    xd = np.array([0, 0, v]) + np.array([0, 0, a]) * t + j * t**2 / 2
    xdd = np.array([0, 0, a]) + j * t
    return x, xd, xdd, np.broadcast_to(j, x.shape).copy()


def test_singular_samples_get_the_full_models_limit_or_inf():
    for phi_s in PHI_S:
        x, xd, xdd, xddd = _at_crossing(phi_s)
        ref = inverse_dynamics(PAPER_DESIGN, x, xd, xdd, xddd=xddd)
        assert ref.singular[0] and ref.crossable.all()
        np.testing.assert_array_equal(torques(PAPER_DESIGN, x, xd, xdd, xddd=xddd)[0], ref.tau[0])
        assert _rel(torques(PAPER_DESIGN, x, xd, xdd, xddd=xddd), ref.tau) < 1e-12
        # without the jerk the exactly singular sample is the same error as the full model's
        with pytest.raises(SingularityError, match="jerk"):
            torques(PAPER_DESIGN, x, xd, xdd)
    # a crossing that violates Eq. 5: inf with the full model's warning, naming the same sample
    x = np.array([[C0[0], C0[1], PHI_S[0]], PAPER_START_POSE])
    xd, xdd = np.array([[0, 0, 2.0], [0, 0, 1.0]]), np.zeros((2, 3))
    with pytest.warns(SingularityWarning, match="first at sample 0"):
        tau = torques(PAPER_DESIGN, x, xd, xdd, xddd=np.zeros((2, 3)))
    assert np.isinf(tau[0]).all() and np.isfinite(tau[1]).all() and not np.isnan(tau).any()
    model = DynamicModel(PAPER_DESIGN)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularityWarning)
        assert np.isinf(model.torques(x[0], xd[0], [0, 0, 0])).all()


def test_samples_near_the_flag_band_equal_the_full_model():
    """Just outside and inside the band where the kernel defers to the full model: the same torques
    (to rounding, which the singularity amplifies), never NaN."""
    assert source.NEAR_SINGULAR_SINE >= SINGULAR_SINE
    phi_s = PHI_S[0]
    for dphi in (1e-6, 1e-8, 3e-9, 1.5e-9, 1e-9, 5e-10):
        x = np.array([[C0[0], C0[1], phi_s + dphi], [C0[0], C0[1], phi_s - dphi]])
        xd, xdd = np.array([[0, 0, 1.0]] * 2), np.array([[0, 0, 0.3]] * 2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)
            ref = inverse_dynamics(PAPER_DESIGN, x, xd, xdd, xddd=np.zeros((2, 3)))
            got = torques(PAPER_DESIGN, x, xd, xdd, xddd=np.zeros((2, 3)))
        # near a singularity tau ~ 1 / sine and rounding is amplified as much: equal to that
        np.testing.assert_allclose(got, ref.tau, rtol=max(1e-12, 1e-15 / dphi))
        assert not np.isnan(got).any()


def test_errors_name_the_same_sample_as_the_full_model():
    x = np.tile(PAPER_START_POSE, (5, 1))
    xd, xdd = np.zeros((5, 3)), np.zeros((5, 3))
    bad = xd.copy()
    bad[3, 1] = np.nan
    with pytest.raises(InputError, match="xd is not finite at sample 3, component 1"):
        torques(PAPER_DESIGN, x, bad, xdd)
    far = x.copy()
    far[2, :2] = (2.0, 2.0)
    with pytest.raises(UnreachableError) as exc:
        torques(PAPER_DESIGN, far, xd, xdd)
    with pytest.raises(UnreachableError) as ref:
        inverse_dynamics(PAPER_DESIGN, far, xd, xdd)
    assert str(exc.value) == str(ref.value) and exc.value.sample == 2
    with pytest.raises(InputError, match="overflow"):
        torques(PAPER_DESIGN, x, np.full((5, 3), 1e200), xdd)
    with pytest.raises(InputError):
        DynamicModel(PAPER_DESIGN).torques(far[2], xd[2], xdd[2])


def test_inverse_dynamics_fast_path_equals_its_careful_path(rng):
    """A batch with one singular sample takes the careful path for all: the regular samples agree
    with the same samples alone (fast path) exactly."""
    x, xd, xdd, xddd = _at_crossing(PHI_S[1])
    both = inverse_dynamics(PAPER_DESIGN, x, xd, xdd, xddd=xddd)
    alone = inverse_dynamics(PAPER_DESIGN, x[1:], xd[1:], xdd[1:])
    for field in (
        "tau",
        "lam",
        "w_b",
        "w_p",
        "q",
        "qd",
        "qdd",
        "residual",
        "sine",
        "type1_sine",
        "crossable",
    ):
        np.testing.assert_array_equal(getattr(both, field)[1:], getattr(alone, field), err_msg=field)
    one = inverse_dynamics(PAPER_DESIGN, x[1], xd[1], xdd[1])
    assert one.tau.shape == (3,) and one.residual.shape == () and one.singular.shape == ()
    np.testing.assert_array_equal(one.tau, alone.tau[0])


def test_a_large_batch_shares_its_rows_among_threads_with_the_same_answer(rng):
    from decoupled_rrr.dynamics.torque_only import PARALLEL_SAMPLES

    n = PARALLEL_SAMPLES + 5
    x, xd, xdd = _state(rng, PAPER_DESIGN, n)
    xs, xds, xdds, xddds = _at_crossing(PHI_S[0])
    x[777], xd[777], xdd[777] = xs[0], xds[0], xdds[0]  # one exactly singular sample inside
    xddd = np.zeros((n, 3))
    xddd[777] = xddds[0]
    ref = inverse_dynamics(PAPER_DESIGN, x, xd, xdd, xddd=xddd)
    assert ref.singular[777] and ref.crossable.all()
    got = torques(PAPER_DESIGN, x, xd, xdd, xddd=xddd)
    assert _rel(got, ref.tau) < 1e-12 and not np.isnan(got).any()
    np.testing.assert_array_equal(got[777], ref.tau[777])
