"""Element-wise math namespaces, so one kernel serves a batch (numpy) and a single sample (math).

The kernels in :mod:`geometry`, :mod:`kinematics` and :mod:`dynamics` use only ``xp.sin``,
``xp.cos``, ``xp.sqrt``, ``xp.atan2``, ``xp.maximum`` and arithmetic. Called with ``xp=numpy`` on
arrays they vectorise; called with ``xp=SCALAR`` on floats they avoid numpy's per-call overhead
(a controller calling the inverse dynamics once per tick needs this).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

SCALAR = SimpleNamespace(
    sin=math.sin, cos=math.cos, sqrt=math.sqrt, atan2=math.atan2, maximum=max, abs=abs
)
NUMPY = np
