"""The per-sample kernel of Eqs. (3)-(4) run over a batch: a design's constants, the outputs by name.

:func:`evaluate` returns an :class:`Outputs`: the kernel's :data:`~decoupled_rrr.kernels.source.Output`
fields as rows of one ``(N_OUT, N)`` array, read by name (``out.tau``, ``out.wp3``), never by position.

The backend (``backend=None``): the C kernels generated from ``kernels/source.py`` and built with
the package (``kernels.backends.compiled``), else numpy (plain floats up to :data:`SCALAR_SAMPLES`
samples). The backends agree to the last bit but for the joint angles' ``atan2``
(``tests/test_ckernels.py``).
"""

from __future__ import annotations

import enum
import functools
import os
import threading

import numpy as np

from .. import checks
from ..design import Design
from ..errors import InputError
from ..kernels import backends, source
from ..kernels.source import Constants, Output
from .parameters import reduced_parameters

__all__ = [
    "Backend",
    "constants",
    "flat_constants",
    "prepared",
    "evaluate",
    "orientation_sines",
    "Outputs",
    "check_samples",
    "compiled_backend",
    "PARALLEL_SAMPLES",
    "THREADS",
    "in_threads",
]


class Backend(str, enum.Enum):
    """Kernel backend: the C kernels, numpy arrays or plain floats (``kernels.backends``)."""

    NUMPY = "numpy"
    COMPILED = "compiled"
    SCALAR = "scalar"


SCALAR_SAMPLES = 13
"""Without the C kernels, up to this many samples run on plain floats (cheaper than numpy's fixed
cost of about 250 us a call, at about 20 us a sample)."""


PARALLEL_SAMPLES = 20_000
"""Batches of at least this many samples are cut into one slice per core (:data:`THREADS`), each run
by the C kernel without the GIL in its own Python thread (thread-safe and fork-safe: the threads live
for one call); smaller ones run on the calling thread (starting threads costs more)."""

THREADS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
"""Threads of a large batch: the cores this process may use."""


def in_threads(work, n: int) -> list:
    """``work(start, stop)`` over slices of ``range(n)``, one per thread from :data:`PARALLEL_SAMPLES`
    samples (the first on the calling thread); returns each slice's result, in order."""
    k = max(1, min(THREADS, n // (PARALLEL_SAMPLES // 2)))
    edges = [i * n // k for i in range(k + 1)]
    results: list = [None] * k

    def run(i):
        results[i] = work(edges[i], edges[i + 1])

    threads = [threading.Thread(target=run, args=(i,), daemon=True) for i in range(1, k)]
    for t in threads:
        t.start()
    run(0)
    for t in threads:
        t.join()
    return results


@functools.lru_cache(maxsize=64)
def constants(design: Design) -> Constants:
    """The kernel's :data:`Constants` of a design (cached: a design is frozen)."""
    p = reduced_parameters(design)
    O = design.base
    return Constants(
        Ox=tuple(map(float, O[:, 0])),
        Oy=tuple(map(float, O[:, 1])),
        L1=tuple(map(float, design.L1)),
        L2=tuple(map(float, design.L2)),
        gamma=tuple(float(s) for s in design.working),
        R=float(design.R),
        J=tuple(map(float, p.J)),
        K=tuple(map(float, p.K)),
        m_rp=p.m_rp,
        I_rp=p.I_rp,
        I_r3=p.I_r3,
        I_r4=p.I_r4,
    )


@functools.lru_cache(maxsize=256)
def flat_constants(k: Constants) -> np.ndarray:
    """``k`` as one flat read-only array (``kernels.source.constants_from`` reads it back): what the
    compiled batches take, cheaper to pass than the named tuple."""
    a = np.array([v for f in k for v in (f if isinstance(f, tuple) else (f,))], dtype=float)
    assert len(a) == source.N_CONSTANTS
    a.flags.writeable = False
    return a


_PREPARED: dict[int, tuple] = {}


def prepared(design: Design) -> tuple[Constants, np.ndarray]:
    """``(constants(design), flat_constants(...))``, found by the design's identity first: hashing a
    Design (all its fields) costs about 1 us, a per-sample caller's whole budget. The table holds
    the designs it has seen (at most 64, then it starts again), so an id is never reused while listed."""
    hit = _PREPARED.get(id(design))
    if hit is not None and hit[0] is design:
        return hit[1]
    k = constants(design)
    if len(_PREPARED) >= 64:
        _PREPARED.clear()
    value = (k, flat_constants(k))
    _PREPARED[id(design)] = (design, value)
    return value


_ROW = {name: i for i, name in enumerate(Output._fields)}


class Outputs:
    """Kernel outputs over N samples, by name: ``out.wp3`` has shape (N,), ``out.tau`` (N, 3).

    A triple name (``q, qd, qdd, wb, wp, lam, tau, ux, uy, b, h2, type1_sine``) gives the three
    legs' rows as columns of an (N, 3) array; every other field of ``Output`` gives one row.
    """

    def __init__(self, rows: np.ndarray):
        self.rows = rows

    def __getattr__(self, name: str) -> np.ndarray:
        if name in _ROW:
            return self.rows[_ROW[name]]
        if name + "1" in _ROW:
            k = _ROW[name + "1"]
            return self.rows[k : k + 3].T
        raise AttributeError(name)


def compiled_backend(backend: Backend | str | None):
    """The C kernels for ``backend`` (``kernels.backends.compiled``), or None for numpy or plain
    floats. None: the C kernels where they are built."""
    if backend is None:
        return backends.compiled()
    backend = Backend(backend)
    if backend is not Backend.COMPILED:
        return None
    c = backends.compiled()
    if c is None:
        raise InputError(
            "the compiled backend is not built (no C compiler at install, or DECOUPLED_RRR_NO_C is set)"
        )
    return c


def evaluate(k: Constants | np.ndarray, X, Xd, Xdd, *, backend: Backend | str | None = None) -> Outputs:
    """The kernel at samples X, Xd, Xdd of shape (N, 3).

    ``k``: the design's :data:`Constants` or their flat array (:func:`flat_constants`). ``backend``:
    None (the C kernels where built, see the module docstring), or a :class:`Backend`.
    """
    n = len(X)
    c = compiled_backend(backend)
    if c is not None:
        out = np.empty((source.N_OUT, n))
        args = (
            k if isinstance(k, np.ndarray) else flat_constants(k),
            np.ascontiguousarray(X, dtype=float),
            np.ascontiguousarray(Xd, dtype=float),
            np.ascontiguousarray(Xdd, dtype=float),
            out,
        )
        if n >= PARALLEL_SAMPLES and THREADS > 1:
            in_threads(lambda start, stop: c.model_batch(*args, start, stop), n)
        else:
            c.model_batch(*args)
        return Outputs(out)
    scalar = backend == Backend.SCALAR or (backend is None and n <= SCALAR_SAMPLES)
    k = source.constants_from(k.tolist()) if isinstance(k, np.ndarray) else k
    if scalar and (rows := _scalar_rows(k, X, Xd, Xdd)) is not None:
        return Outputs(rows)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = source.model(k, *X.T, *Xd.T, *Xdd.T)
    return Outputs(np.stack(np.broadcast_arrays(*r)))


def orientation_sines(design: Design, x) -> np.ndarray | None:
    """Leg 3's orientation sine at poses x (..., 3) by the C kernel (``kernels.source.orientation_sine``,
    the value of ``geometry.alignment_sines(...).orientation``, NaN where leg 1 or 3 does not reach);
    None where the C kernels are not built (the caller computes it with numpy)."""
    c = backends.compiled()
    if c is None:
        return None
    X = np.ascontiguousarray(checks.samples("pose", x))
    out = np.empty(X.shape[:-1])
    c.orientation_sine_batch(prepared(design)[1], X.reshape(-1, 3), out.reshape(-1))
    return out


def _scalar_rows(k: Constants, X, Xd, Xdd) -> np.ndarray | None:
    """The kernel on plain floats, sample by sample (as numpy gives it: inf or NaN where the model
    divides by zero); shape (N_OUT, N). None if an input is not finite (numpy's NaN rules then)."""
    data = np.concatenate([X, Xd, Xdd], 1)
    if not np.isfinite(data).all():
        return None
    out = np.empty((source.N_OUT, len(X)))
    for j, args in enumerate(data.tolist()):
        try:
            out[:, j] = backends.SCALAR.model(k, *args)
        except (ZeroDivisionError, ValueError, OverflowError):  # plain floats raise where numpy gives inf/NaN
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                out[:, j] = np.stack(
                    np.broadcast_arrays(*source.model(k, *np.asarray(args)[:, None]))
                ).ravel()
    return out


def check_samples(name: str, v, shape=None, *, finite: bool = True) -> np.ndarray:
    """``v`` as a float array of shape (..., 3) (or exactly ``shape``), finite (unless ``finite`` is
    False: the caller checks later); else InputError naming it (:func:`decoupled_rrr.checks.samples`)."""
    return checks.samples(name, v, shape=shape, finite=finite)
