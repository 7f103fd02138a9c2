"""The element-wise functions the kernels use, for plain floats (the ``xp`` of the scalar backend)."""

from math import atan2, cos, nan, sin, sqrt  # noqa: F401

maximum = max
minimum = min
