"""Three backends for the kernels of :mod:`.source`, all from its one source.

* ``NUMPY``: the module itself (``xp = numpy``), vectorised over arrays;
* ``SCALAR``: the same source executed with ``xp`` = :mod:`.scalar_math` (plain floats, no numpy
  call overhead: a controller's single sample);
* ``COMPILED``: that scalar copy compiled by numba (fused loops over a batch), or ``None`` when
  numba is not installed or compilation is disabled with ``DECOUPLED_RRR_NO_JIT=1``; the
  torque-only functions come from a second copy compiled with fast-math flags (:data:`FASTMATH`).
"""

from __future__ import annotations

import functools
import os
import sys
import types
from pathlib import Path

from . import scalar_math
from . import source as NUMPY

_FUNCTIONS = (
    "circle_intersection",
    "alignment_sine",
    "annulus_margin",
    "end_point_motion",
    "end_point_jerk",
    "leg_rates",
    "leg_jerk",
    "leg",
    "multipliers",
    "legs",
    "wrenches",
    "constants_from",
    "model",
    "model_batch",
)

_FAST = ("torques_only", "torque_row", "torques_batch", "torques_sample")
"""Compiled with fast-math flags that keep IEEE semantics for inf and NaN and do not approximate
sqrt, sin or cos (:data:`FASTMATH`), and without the GIL: the torque-only path. Each is compiled
from its own copy of the functions it calls, so the flags reach them too."""

FASTMATH = {"nsz", "arcp", "contract", "reassoc"}
"""LLVM fast-math flags of the torque-only path: no signed zeros, reciprocals, fused multiply-add,
reassociation. Not ``nnan``/``ninf`` (the kernel tests for inf and NaN) nor ``afn``."""


def _load(name: str, xp) -> types.ModuleType:
    path = Path(NUMPY.__file__)
    mod = types.ModuleType(name)
    mod.__file__ = str(path)
    sys.modules[name] = mod  # numba's cache re-imports a function's module by name
    exec(compile(path.read_text(), str(path), "exec"), mod.__dict__)
    mod.__dict__["xp"] = xp
    return mod


SCALAR = _load("decoupled_rrr.kernels._scalar", scalar_math)


def loaded() -> bool:
    """Whether :func:`compiled` has run in this process (numba imported and its kernels loaded, or
    found missing): from then on the compiled kernels cost nothing more to reach."""
    return compiled.cache_info().currsize > 0


@functools.cache
def compiled():
    """The numba-compiled backend, or None. Compiles on first use (a few seconds, then cached on
    disk); in a fresh process with the disk cache warm, importing numba and loading the kernels
    costs about 0.9 s (``benchmarks/bench_startup.py``)."""
    if os.environ.get("DECOUPLED_RRR_NO_JIT"):
        return None
    try:
        import numba
    except ImportError:
        return None
    mod = _load("decoupled_rrr.kernels._jit", scalar_math)
    for name in _FUNCTIONS:
        setattr(mod, name, numba.njit(cache=True, error_model="numpy")(getattr(mod, name)))
    fast = _load("decoupled_rrr.kernels._jit_fast", scalar_math)
    for name in _FUNCTIONS + _FAST:
        f = getattr(fast, name)
        f.__qualname__ = "fastmath_" + f.__qualname__  # numba's cache files are named by it: keep them apart
        # nogil: a batch may run in several Python threads at once (dynamics.torque_only)
        setattr(fast, name, numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH, nogil=True)(f))
    for name in _FAST:
        setattr(mod, name, getattr(fast, name))
    return mod
