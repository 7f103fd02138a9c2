"""The per-sample kernel of Eqs. (3)-(4) run over a batch: a design's constants, the outputs by name.

:func:`evaluate` returns an :class:`Outputs`: the kernel's :data:`~decoupled_rrr.kernels.source.Output`
fields as rows of one ``(N_OUT, N)`` array, read by name (``out.tau``, ``out.wp3``), never by position.
"""

from __future__ import annotations

import enum
import functools

import numpy as np

from ..design import Design
from ..errors import InputError
from ..kernels import backends, source
from ..kernels.source import Constants, Output
from .parameters import reduced_parameters

__all__ = ["Backend", "constants", "evaluate", "Outputs", "check_samples"]


class Backend(str, enum.Enum):
    """Kernel backend: numba-compiled batches or numpy arrays (``kernels.backends``)."""

    NUMPY = "numpy"
    COMPILED = "compiled"


@functools.lru_cache(maxsize=64)
def constants(design: Design) -> Constants:
    """The kernel's :data:`Constants` of a design (cached: a design is frozen)."""
    p = reduced_parameters(design)
    O = design.base
    return Constants(
        Ox=tuple(map(float, O[:, 0])), Oy=tuple(map(float, O[:, 1])),
        L1=tuple(map(float, design.L1)), L2=tuple(map(float, design.L2)),
        gamma=tuple(float(s) for s in design.working), R=float(design.R),
        J=tuple(map(float, p.J)), K=tuple(map(float, p.K)),
        m_rp=p.m_rp, I_rp=p.I_rp, I_r3=p.I_r3, I_r4=p.I_r4,
    )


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
            return self.rows[k:k + 3].T
        raise AttributeError(name)


def evaluate(k: Constants, X, Xd, Xdd, *, backend: Backend | str | None = None) -> Outputs:
    """The kernel at samples X, Xd, Xdd of shape (N, 3).

    ``backend``: None (compiled if numba is installed, else numpy), or a :class:`Backend`.
    """
    backend = None if backend is None else Backend(backend)
    jit = backends.compiled() if backend in (None, Backend.COMPILED) else None
    if backend is Backend.COMPILED and jit is None:
        raise InputError("the compiled backend needs numba (pip install 'decoupled-rrr[fast]')")
    if jit is not None:
        out = np.empty((source.N_OUT, len(X)))
        jit.model_batch(k, X, Xd, Xdd, out)
        return Outputs(out)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = source.model(k, *X.T, *Xd.T, *Xdd.T)
    return Outputs(np.stack(np.broadcast_arrays(*r)))


def check_samples(name: str, v, shape=None) -> np.ndarray:
    """``v`` as a float array of shape (..., 3) (or exactly ``shape``), finite; else InputError naming it."""
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,):
        raise InputError(f"{name} must have shape (..., 3), got {v.shape}")
    if shape is not None and v.shape != shape:
        raise InputError(f"{name} has shape {v.shape}, expected {shape} like x")
    if not np.all(np.isfinite(v)):
        bad = np.argwhere(~np.isfinite(v.reshape(-1, 3)))[0]
        raise InputError(f"{name} is not finite at sample {int(bad[0])}, component {int(bad[1])}")
    return v
