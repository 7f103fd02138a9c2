"""Three backends for the kernels of :mod:`.source`, all from its one source.

* ``NUMPY``: the module itself (``xp = numpy``), vectorised over arrays;
* ``SCALAR``: the same source executed with ``xp`` = :mod:`.scalar_math` (plain floats, no numpy
  call overhead: a controller's single sample);
* ``COMPILED``: that scalar copy compiled by numba (fused loops over a batch), or ``None`` when
  numba is not installed or compilation is disabled with ``DECOUPLED_RRR_NO_JIT=1``.
"""

from __future__ import annotations

import functools
import os
import sys
import types
from pathlib import Path

from . import scalar_math
from . import source as NUMPY

_FUNCTIONS = ("circle_intersection", "alignment_sine", "annulus_margin", "end_point_motion", "end_point_jerk", "leg_rates", "leg_jerk", "leg",
              "multipliers", "model", "model_batch")


def _load(name: str, xp) -> types.ModuleType:
    path = Path(NUMPY.__file__)
    mod = types.ModuleType(name)
    mod.__file__ = str(path)
    sys.modules[name] = mod  # numba's cache re-imports a function's module by name
    exec(compile(path.read_text(), str(path), "exec"), mod.__dict__)
    mod.xp = xp
    return mod


SCALAR = _load("decoupled_rrr.kernels._scalar", scalar_math)


@functools.cache
def compiled():
    """The numba-compiled backend, or None. Compiles on first use (a few seconds, then cached)."""
    if os.environ.get("DECOUPLED_RRR_NO_JIT"):
        return None
    try:
        import numba
    except ImportError:
        return None
    mod = _load("decoupled_rrr.kernels._jit", scalar_math)
    for name in _FUNCTIONS:
        setattr(mod, name, numba.njit(cache=True, error_model="numpy")(getattr(mod, name)))
    return mod
