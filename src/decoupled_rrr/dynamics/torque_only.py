"""The torque-only path: tau of Eq. (3) alone, compiled, into a buffer the caller may reuse.

:func:`torques` runs :func:`decoupled_rrr.kernels.source.torques_only` (the same Eqs. 3-4 as the
full model, without the joint angles, the multipliers' storage or the singularity sines) over a
batch, in the C generated from that source (``kernels.codegen``; on every core from
:data:`PARALLEL_SAMPLES` samples, one Python thread each, the GIL released). A sample the kernel does not call
regular (a leg that does not reach, a sine within ``NEAR_SINGULAR_SINE`` of a singularity, a
torque or an input that is not finite) is handed to :func:`~.inverse.inverse_dynamics`, so the
answer there is the same finite limit, ``inf`` (with its warning) or error.
"""

from __future__ import annotations

import os
import threading
import warnings
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..design import Design
from ..errors import InputError, SingularityWarning
from ..kernels import source
from .inverse import inverse_dynamics
from .kernel import Backend, compiled_backend, prepared

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["torques", "PARALLEL_SAMPLES", "THREADS"]

PARALLEL_SAMPLES = 20_000
"""Batches of at least this many samples are cut into one slice per core (:data:`THREADS`), each run
by the compiled kernel without the GIL in its own Python thread (thread-safe and fork-safe: the
threads live for one call); smaller ones run on the calling thread (starting threads costs more)."""

THREADS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
"""Threads of a large batch: the cores this process may use."""


def _in_threads(batch, a, X, Xd, Xdd, O) -> int:
    """``batch`` over row slices of X, Xd, Xdd, O, one per thread (the first on the calling thread);
    returns the sum of the flagged counts."""
    n = len(X)
    k = max(1, min(THREADS, n // (PARALLEL_SAMPLES // 2)))
    edges = [i * n // k for i in range(k + 1)]
    flagged = [0] * k

    def work(i):
        s = slice(edges[i], edges[i + 1])
        flagged[i] = batch(a, X[s], Xd[s], Xdd[s], O[s])

    threads = [threading.Thread(target=work, args=(i,), daemon=True) for i in range(1, k)]
    for t in threads:
        t.start()
    work(0)
    for t in threads:
        t.join()
    return sum(flagged)


def _buffer(out, shape) -> np.ndarray:
    if not isinstance(out, np.ndarray) or out.dtype != np.float64 or out.shape != shape:
        raise InputError(
            f"out must be a float64 array of shape {shape} like x, got "
            f"{type(out).__name__ if not isinstance(out, np.ndarray) else f'{out.dtype} {out.shape}'}"
        )
    if not (out.flags.c_contiguous and out.flags.writeable):
        raise InputError("out must be a writeable C-contiguous array")
    return out


def torques(
    design: Design,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    xddd: ArrayLike | None = None,
    out: np.ndarray | None = None,
    *,
    xdddd: ArrayLike | None = None,
    backend: Backend | str | None = None,
) -> np.ndarray:
    """Actuator torques (N m) along a platform motion, and nothing else; shape (..., 3) like x.

    The compiled torque-only path of :func:`~.inverse.inverse_dynamics` (same Eqs. 3-4, same
    values to rounding): use it where only tau is needed (a controller's feedforward, a long plan);
    ``inverse_dynamics`` gives the joint motion, multipliers and singularity flags too.

    Parameters
    ----------
    design : Design
    x, xd, xdd : array_like, shape (..., 3)
        Pose, twist and its derivative, as for ``inverse_dynamics``.
    xddd : array_like, shape (..., 3), optional
        Platform jerk, for the exact limit at a sample exactly on an orientation singularity
        (without it such a sample raises, as ``inverse_dynamics`` does without ``time``).
    out : ndarray, shape (..., 3), optional
        A float64 C-contiguous array to write the torques into (and return): reuse it across calls
        to allocate nothing.
    xdddd : array_like, shape (..., 3), optional
        Platform snap, with ``xddd``: for a sample where det A vanishes to second order (a motion
        that stops on a Type 2 singularity and leaves it), as for ``inverse_dynamics``.
    backend : Backend or {"numpy", "compiled"}, optional
        None: the C kernels where they are built (``kernels.backends``), else numpy.

    Returns
    -------
    ndarray
        tau, the finite limit at a crossable singular sample, ``inf`` where the motion cannot cross
        (with a :class:`~decoupled_rrr.errors.SingularityWarning`); never NaN. A design that is not
        a :class:`Design`, inputs of the wrong shape, not finite or above
        :data:`~decoupled_rrr.checks.MAX_MAGNITUDE` in size (the jerk and snap included, at every
        sample), unreachable poses and overflowing torques raise :class:`InputError` naming the
        argument and the sample.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> tau = torques(PAPER_DESIGN, [PAPER_START_POSE], [[0, 0, 1.0]], [[0, 0, 0.5]])
    >>> r = inverse_dynamics(PAPER_DESIGN, [PAPER_START_POSE], [[0, 0, 1.0]], [[0, 0, 0.5]])
    >>> tau.shape, bool(np.allclose(tau, r.tau, rtol=1e-12, atol=1e-15))
    ((1, 3), True)
    """
    checks.instance("design", design, Design)
    # the shapes here; the values of x, xd, xdd by the kernel itself (a sample not finite or above
    # MAX_MAGNITUDE is flagged, and the full model's error names it); the jerk and snap in full now,
    # not only where a sample is singular
    x = np.ascontiguousarray(checks.samples("x", x, finite=False))
    xd = np.ascontiguousarray(checks.samples("xd", xd, shape=x.shape, finite=False))
    xdd = np.ascontiguousarray(checks.samples("xdd", xdd, shape=x.shape, finite=False))
    big = checks.MAX_MAGNITUDE
    if xdddd is not None and xddd is None:
        raise InputError("xdddd (the snap) needs xddd (the jerk) as well")
    if xddd is not None:
        xddd = checks.samples("xddd", xddd, shape=x.shape, limit=big)
    if xdddd is not None:
        xdddd = checks.samples("xdddd", xdddd, shape=x.shape, limit=big)
    out = np.empty(x.shape) if out is None else _buffer(out, x.shape)
    X, Xd, Xdd, O = (a.reshape(-1, 3) for a in (x, xd, xdd, out))
    k, a = prepared(design)
    jit = compiled_backend(backend)
    if jit is not None:
        if len(X) >= PARALLEL_SAMPLES and THREADS > 1:
            flagged = _in_threads(jit.torques_batch, a, X, Xd, Xdd, O)
        else:
            flagged = jit.torques_batch(a, X, Xd, Xdd, O)
    else:
        with np.errstate(all="ignore"):
            t1, t2, t3, regular = source.torques_only(k, *X.T, *Xd.T, *Xdd.T)
        O[:] = np.stack(np.broadcast_arrays(t1, t2, t3), -1)
        lim = source.INPUT_LIMIT
        bad = ~(
            regular & (np.abs(X) <= lim).all(1) & (np.abs(Xd) <= lim).all(1) & (np.abs(Xdd) <= lim).all(1)
        )
        O[bad] = np.nan
        flagged = int(bad.sum())
    if flagged:
        _full_model_where_flagged(design, x, xd, xdd, (xddd, xdddd), X, Xd, Xdd, O, backend)
    return out


def _full_model_where_flagged(design, x, xd, xdd, higher, X, Xd, Xdd, O, backend) -> None:
    """The full model's tau at the samples the kernel flagged (NaN rows of ``O``), in place. An error
    or a warning there is raised again by the full model on the whole input, so that it names the
    right sample."""
    bad = np.nonzero(np.isnan(O[:, 0]))[0]
    rows = {  # the jerk and snap of the flagged samples (checked by the caller)
        name: None if v is None else v.reshape(-1, 3)[bad]
        for name, v in zip(("xddd", "xdddd"), higher, strict=True)
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error", SingularityWarning)
        try:
            r = inverse_dynamics(
                design, X[bad], Xd[bad], Xdd[bad], xddd=rows["xddd"], xdddd=rows["xdddd"], backend=backend
            )
        except (InputError, SingularityWarning):
            r = None
    if r is None:
        O[:] = inverse_dynamics(
            design, x, xd, xdd, xddd=higher[0], xdddd=higher[1], backend=backend
        ).tau.reshape(-1, 3)
    else:
        O[bad] = r.tau
