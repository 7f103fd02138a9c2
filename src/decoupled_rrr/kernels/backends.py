"""Three backends for the kernels of :mod:`.source`, all from its one source.

* ``NUMPY``: the module itself (``xp = numpy``), vectorised over arrays;
* ``SCALAR``: the same source executed with ``xp`` = :mod:`.scalar_math` (plain floats, no numpy
  call overhead: a single sample where the C kernels are missing);
* ``COMPILED`` (:func:`compiled`): the C generated from the source by :mod:`.codegen` and built with
  the package (the extension ``_ckernels``, ``setup.py``): batches without the GIL and single
  samples, loaded like any extension (no JIT). None where the package was installed without a C
  compiler (a warning says so, once) or with ``DECOUPLED_RRR_NO_C=1`` (numpy then, for tests).

The C backend is held equal to the numpy one by ``tests/test_ckernels.py``: the same bits for every
output but the joint angles (libm's ``atan2`` and numpy's may differ by an ulp).
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import os
import sys
import types
import warnings
from collections.abc import Callable

from . import scalar_math
from . import source as NUMPY

EXTENSION = "decoupled_rrr.kernels._ckernels"
"""The C kernels' extension module (``setup.py`` builds it from ``kernels/c``)."""

NO_C = "DECOUPLED_RRR_NO_C"
"""Environment variable: set to 1, the C kernels are not loaded (numpy and plain floats only)."""


def _load(name: str, xp) -> types.ModuleType:
    """:mod:`.source` executed once more as module ``name`` with ``xp`` bound to ``xp`` (through the
    import system, so its cached bytecode serves: no compile at start-up)."""
    spec = importlib.util.spec_from_file_location(name, NUMPY.__file__)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    mod.__dict__["xp"] = xp
    return mod


@functools.cache
def scalar() -> types.ModuleType:
    """The ``SCALAR`` backend (``backends.SCALAR``): :mod:`.source` on plain floats, made on first use,
    not at import (a command on the C kernels never needs it: ``decoupled-rrr plan``)."""
    return _load("decoupled_rrr.kernels._scalar", scalar_math)


def __getattr__(name: str) -> types.ModuleType:
    if name == "SCALAR":  # PEP 562: the plain-float copy of the source, made on first use
        return scalar()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@functools.cache
def compiled() -> types.ModuleType | None:
    """The C kernels (``decoupled_rrr.kernels._ckernels``: ``model_batch``, ``torques_batch``,
    ``torques_sample``), or None where they were not built (a ``RuntimeWarning`` then, once per
    process) or are disabled by :data:`NO_C`."""
    if os.environ.get(NO_C):
        return None
    try:
        c = importlib.import_module(EXTENSION)
    except ImportError as e:
        warnings.warn(
            f"decoupled_rrr: the C kernels are not built ({e}); running on numpy, several times slower "
            "(reinstall with a C compiler: pip install --force-reinstall decoupled-rrr)",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    return c


def flat(k: NUMPY.Constants):
    """The constants ``k`` as the flat float64 array the C kernels take (:func:`.source.constants_from`
    reads it back)."""
    import numpy as np

    return np.array([v for f in k for v in (f if isinstance(f, tuple) else (f,))], dtype=float)


class _OneSample:
    """:func:`.source.model` at one sample, ``model(k, x, y, phi, xd, yd, phid, xdd, ydd, phidd)``, in C;
    the flat constants of the last ``k`` seen are kept (a controller calls it with one ``k``)."""

    def __init__(self, c: types.ModuleType):
        self._c, self._k, self._a = c, None, None

    def __call__(self, k, *sample: float) -> NUMPY.Output:
        if k is not self._k:
            self._k, self._a = k, flat(k)
        return NUMPY.Output._make(self._c.model_sample(self._a, *sample))


def one_sample_model() -> Callable[..., NUMPY.Output]:
    """:func:`.source.model` for single samples of plain floats (a controller's tick): the C kernel
    where built, else the plain-float copy (``SCALAR``); same arguments, an :data:`.source.Output`."""
    c = compiled()
    return scalar().model if c is None else _OneSample(c)
