"""The C kernels (issue 24): generated from ``kernels/source.py`` by CasADi (``kernels/codegen.py``),
committed, built with the package and used by default. Held equal to the numpy backend bit for bit
(the joint angles to an ulp: libm's atan2), at random states and at singular and non-finite
samples; the committed C is what the source generates today."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import random_design, random_poses

from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import DynamicModel, inverse_dynamics, torques
from decoupled_rrr.dynamics.kernel import evaluate, prepared
from decoupled_rrr.kernels import backends, codegen, source
from decoupled_rrr.singularities import orientation_singularities

C = backends.compiled()
needs_c = pytest.mark.skipif(C is None, reason="the C kernels are not built (pip install -e .)")
Q_ROWS = [source.Output._fields.index(f"q{i}") for i in (1, 2, 3)]


def _state(rng, d, n):
    x = random_poses(rng, d, n, min_sine=0.02)
    return x, rng.normal(0, 1, (n, 3)) * [0.3, 0.3, 3.0], rng.normal(0, 1, (n, 3)) * [2.0, 2.0, 20.0]


def _singular_and_odd_samples():
    """Rows where the model divides by zero, overflows or gets non-finite input: exactly on leg 3's
    orientation singularity, at a leg's base (|P1P2| = 0), unreachable, overflowing rates, inf and NaN."""
    c0 = (-0.1, 0.45)
    phi_s = orientation_singularities(PAPER_DESIGN, c0).phi[0]
    base = PAPER_DESIGN.base[0]
    x = np.array(
        [
            [c0[0], c0[1], phi_s],
            [base[0], base[1], 0.3],
            [5.0, 5.0, 0.0],
            list(PAPER_START_POSE),
            list(PAPER_START_POSE),
            [np.inf, 0.45, 0.0],
            [np.nan, 0.45, 0.0],
            list(PAPER_START_POSE),
        ]
    )
    xd = np.tile([0.1, -0.2, 2.0], (len(x), 1))
    xd[3] = [1e200, 0.0, 0.0]  # squares overflow
    xd[7] = [0.0, 0.0, -np.inf]
    xdd = np.tile([0.5, 0.3, -1.0], (len(x), 1))
    xdd[4] = [np.nan, 0.0, 0.0]
    return x, xd, xdd


def _equal(a, b):
    """Element-wise: the same number, or both NaN."""
    return (a == b) | (np.isnan(a) & np.isnan(b))


def _assert_as_numpy(a, X, Xd, Xdd):
    """The C model and torque-only batches against the numpy backend on the same rows."""
    n = len(X)
    out = np.empty((source.N_OUT, n))
    C.model_batch(a, X, Xd, Xdd, out)
    with np.errstate(all="ignore"):
        ref = evaluate(a, X, Xd, Xdd, backend="numpy").rows
        t1, t2, t3, regular = source.torques_only(source.constants_from(a.tolist()), *X.T, *Xd.T, *Xdd.T)
    rest = np.ones(source.N_OUT, dtype=bool)
    rest[Q_ROWS] = False
    bad = ~_equal(out[rest], ref[rest])
    assert not bad.any(), [(source.Output._fields[np.nonzero(rest)[0][i]], j) for i, j in np.argwhere(bad)]
    q, q_ref = out[Q_ROWS], ref[Q_ROWS]
    assert (_equal(q, q_ref) | (np.abs(q - q_ref) <= np.spacing(np.abs(q_ref)))).all()  # atan2: an ulp
    tau = np.empty((n, 3))
    flagged = C.torques_batch(a, X, Xd, Xdd, tau)
    lim = source.INPUT_LIMIT
    finite = (np.abs(np.concatenate([X, Xd, Xdd], 1)) <= lim).all(1)
    expect = np.where((regular & finite)[:, None], np.stack([t1, t2, t3], -1), np.nan)
    assert flagged == int((~(regular & finite)).sum())
    assert _equal(tau, expect).all()
    return out, flagged


@needs_c
def test_c_batches_are_the_numpy_backend_bit_for_bit_at_random_states(rng):
    for _ in range(4):
        d = random_design(rng)
        _, a = prepared(d)
        out, _ = _assert_as_numpy(a, *_state(rng, d, 300))
        assert (out[-1] == 1.0).mean() > 0.9  # not vacuous: mostly regular samples


@needs_c
def test_c_batches_keep_numpys_inf_nan_and_regular_flag_at_singular_and_odd_samples():
    _, a = prepared(PAPER_DESIGN)
    X, Xd, Xdd = _singular_and_odd_samples()
    out, flagged = _assert_as_numpy(a, X, Xd, Xdd)
    regular = out[-1]
    assert regular.tolist() == [0.0] * len(X)  # every one of these rows needs the full model
    assert flagged == len(X)
    assert abs(out[source.Output._fields.index("lam3"), 0]) > 1e12  # not vacuous: w_p3 / a33, a33 ~ 0
    assert np.isnan(out[source.Output._fields.index("tau1"), 1])  # at the base: 0 / 0


@needs_c
def test_c_single_sample_is_the_numpy_kernel_or_none_where_not_regular(rng):
    d = random_design(rng)
    k, a = prepared(d)
    x, xd, xdd = _state(rng, d, 20)
    for j in range(20):
        t = source.torques_only(k, *x[j], *xd[j], *xdd[j])
        got = C.torques_sample(a, x[j], tuple(xd[j]), list(xdd[j]))  # an array, a tuple, a list
        assert (got is None) == (not t[3])
        if got is not None:
            assert got == tuple(float(v) for v in t[:3])
    X, Xd, Xdd = _singular_and_odd_samples()
    _, a = prepared(PAPER_DESIGN)
    assert all(C.torques_sample(a, X[j], Xd[j], Xdd[j]) is None for j in range(len(X)))
    good = (PAPER_START_POSE, (0.0, 0.0, 1.0), (0.0, 0.0, 0.5))
    assert C.torques_sample(a, *good) is not None
    for bad in ([1.0, 2.0], np.arange(3), ("a", 0.0, 0.0), np.zeros(4)):  # not three floats: None
        assert C.torques_sample(a, bad, good[1], good[2]) is None
    with pytest.raises(ValueError, match="k must be"):
        C.torques_sample(a[:5], *good)
    with pytest.raises(ValueError, match="out must be"):
        C.torques_batch(a, X, Xd, Xdd, np.empty((len(X), 2)))


@needs_c
def test_default_paths_run_the_c_kernels():
    """No backend argument: torques, inverse_dynamics and DynamicModel.torques give the C answer."""
    x, xd, xdd = np.array(PAPER_START_POSE), np.array([0.1, 0.0, 1.0]), np.array([0.0, 0.3, 0.5])
    _, a = prepared(PAPER_DESIGN)
    want = C.torques_sample(a, x, xd, xdd)
    assert tuple(torques(PAPER_DESIGN, x, xd, xdd).tolist()) == want
    assert tuple(inverse_dynamics(PAPER_DESIGN, x, xd, xdd).tau.tolist()) == want
    model = DynamicModel(PAPER_DESIGN)
    assert model.torques(x, xd, xdd) == want and model._c is C


def test_the_c_kernels_are_built():
    """``pip install -e .`` (``make install``) and the wheel build the extension; a checkout without it
    runs on numpy, slower (rebuild: ``pip install -e .`` or ``python setup.py build_ext --inplace``)."""
    if os.environ.get(backends.NO_C):
        pytest.skip(f"{backends.NO_C} is set: the C kernels are disabled on purpose")
    assert C is not None, "decoupled_rrr.kernels._ckernels is not built: run pip install -e ."


@pytest.mark.skipif(
    importlib.util.find_spec("casadi") is None, reason="regenerating the C needs casadi ([optimal])"
)
def test_the_committed_c_is_what_the_source_generates():
    import casadi

    if casadi.__version__ != codegen.CASADI_VERSION:
        pytest.skip(f"the committed C comes from casadi {codegen.CASADI_VERSION}, not {casadi.__version__}")
    files = codegen.generate()
    assert set(files) == {"drr_generated.c", "drr_generated.h", "drr_source.h"}
    for name, text in files.items():
        assert (codegen.GENERATED / name).read_text(encoding="utf-8") == text, (
            f"kernels/c/{name} is stale: run python -m decoupled_rrr.kernels.codegen"
        )
    assert "drr_torques_only" in files["drr_generated.c"]  # not vacuous


def test_without_the_c_kernels_the_package_runs_on_numpy_and_says_so_once():
    code = r"""
import json, sys, warnings
sys.modules["decoupled_rrr.kernels._ckernels"] = None  # as if built without a compiler
import numpy as np
from decoupled_rrr import PAPER_DESIGN, PAPER_START_POSE
from decoupled_rrr.dynamics import DynamicModel, inverse_dynamics, torques
x, xd, xdd = np.array(PAPER_START_POSE), np.array([0.1, 0.0, 1.0]), np.array([0.0, 0.3, 0.5])
with warnings.catch_warnings(record=True) as w:
    warnings.simplefilter("always")
    tau = [torques(PAPER_DESIGN, x, xd, xdd).tolist(), list(DynamicModel(PAPER_DESIGN).torques(x, xd, xdd))]
    tau += [inverse_dynamics(PAPER_DESIGN, x, xd, xdd).tau.tolist(),
            torques(PAPER_DESIGN, x, xd, xdd).tolist()]
print(json.dumps({"tau": tau, "warnings": [str(m.message) for m in w]}))
"""
    env = {k: v for k, v in os.environ.items() if k != backends.NO_C}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(out["warnings"]) == 1 and "C kernels are not built" in out["warnings"][0], out["warnings"]
    want = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0.1, 0.0, 1.0], [0.0, 0.3, 0.5]).tau
    for tau in out["tau"]:
        np.testing.assert_allclose(tau, want, rtol=1e-14, atol=1e-16)


@needs_c
def test_c_orientation_sine_is_the_inverse_geometrys_bit_for_bit(rng):
    """The crossing search's sine (``planning.crossings.orientation_sine``) in C: the numbers of
    ``geometry.alignment_sines`` of the masked inverse geometry, NaN where leg 1 or 3 does not reach."""
    from decoupled_rrr.geometry import alignment_sines, inverse_geometry
    from decoupled_rrr.planning.crossings import orientation_sine

    for d in (PAPER_DESIGN, random_design(rng)):
        X = np.column_stack(
            [rng.uniform(-0.6, 0.7, 4000), rng.uniform(-0.3, 0.8, 4000), rng.uniform(-7, 7, 4000)]
        )
        with np.errstate(all="ignore"):
            ref = alignment_sines(d, inverse_geometry(d, X, mask=True)).orientation
        got = orientation_sine(d, X)
        assert _equal(got, ref).all()
        assert 0.1 < np.isnan(ref).mean() < 0.9  # not vacuous: reachable and unreachable poses
    assert orientation_sine(PAPER_DESIGN, X.reshape(2, 2000, 3)).shape == (2, 2000)


@needs_c
def test_a_large_batch_in_threads_is_the_one_thread_batch(rng):
    """From PARALLEL_SAMPLES samples the model runs in one slice per core (``kernel.in_threads``,
    the GIL released): the same rows as one call over all of them."""
    from decoupled_rrr.dynamics.kernel import PARALLEL_SAMPLES, THREADS, in_threads

    n = PARALLEL_SAMPLES + 7
    X, Xd, Xdd = (np.tile(v, (n // 50 + 1, 1))[:n] for v in _state(rng, PAPER_DESIGN, 50))
    X = X + rng.normal(0, 1e-3, X.shape)
    _, a = prepared(PAPER_DESIGN)
    one = np.empty((source.N_OUT, n))
    C.model_batch(a, X, Xd, Xdd, one)
    assert _equal(evaluate(a, X, Xd, Xdd).rows, one).all()
    slices = in_threads(lambda i, j: (i, j), n)
    assert len(slices) == min(THREADS, 2) and slices[0][0] == 0 and slices[-1][1] == n  # each row once
    assert all(s[1] == u[0] for s, u in zip(slices, slices[1:], strict=False))
    with pytest.raises(ValueError, match="out of range"):
        C.model_batch(a, X, Xd, Xdd, one, 5, n + 1)


def test_a_batch_of_one_sample_keeps_its_batch_shape():
    """x of shape (1, 3) was taken for one sample by the C single-sample path (its buffer is three
    doubles too): inverse_dynamics gave 0-d flags and torques a (3,) answer, breaking Robot's fast path."""
    x = np.array([PAPER_START_POSE])
    xd, xdd = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])
    r = inverse_dynamics(PAPER_DESIGN, x, xd, xdd)
    assert r.tau.shape == (1, 3) and r.singular.shape == (1,) and r.crossable.shape == (1,)
    one = inverse_dynamics(PAPER_DESIGN, x[0], xd[0], xdd[0])
    assert one.tau.shape == (3,) and np.array_equal(r.tau[0], one.tau)
    t = torques(PAPER_DESIGN, x, xd, xdd)
    assert t.shape == (1, 3) and np.array_equal(t[0], one.tau)
