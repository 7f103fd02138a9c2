"""The one set of value checks behind every input: API arguments, design fields, file keys.

Each check returns the value converted (float, int, tuple) or raises
:class:`~decoupled_rrr.errors.InputError` (or the caller's subclass) that starts with the value's
name: ``"turns must be a finite number, got nan"``. :class:`~decoupled_rrr.io.toml_schema.Table`
adds the file and the section to the same messages.

Examples
--------
>>> number("duration", 1.5, above=0)
1.5
>>> number("turns", float("nan"))
Traceback (most recent call last):
...
decoupled_rrr.errors.InputError: turns must be a finite number, got nan
>>> integer("samples", 3.5)
Traceback (most recent call last):
...
decoupled_rrr.errors.InputError: samples must be an integer, got 3.5
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import InputError

__all__ = ["number", "integer", "vector", "is_number", "samples"]


def is_number(v) -> bool:
    """A real number that is not a bool (Python or numpy)."""
    return not isinstance(v, (bool, np.bool_)) and isinstance(v, numbers.Real)


def _g(v) -> str:
    return f"{float(v):g}"


def number(
    name: str, v, *, minimum=None, maximum=None, above=None, below=None, error: type[InputError] = InputError
) -> float:
    """A finite real number as float, optionally in bounds (``above``/``below`` strict)."""
    if not is_number(v) or not math.isfinite(v):
        raise error(f"{name} must be a finite number, got {v!r}")
    v = float(v)
    if minimum is not None and v < minimum:
        raise error(f"{name} must be >= {_g(minimum)}, got {_g(v)}")
    if maximum is not None and v > maximum:
        raise error(f"{name} must be <= {_g(maximum)}, got {_g(v)}")
    if above is not None and not v > above:
        raise error(f"{name} must be > {_g(above)}, got {_g(v)}")
    if below is not None and not v < below:
        raise error(f"{name} must be < {_g(below)}, got {_g(v)}")
    return v


def integer(name: str, v, *, minimum=None, maximum=None, error: type[InputError] = InputError) -> int:
    """An integer (not a float, not a bool), optionally in [minimum, maximum]."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
        raise error(f"{name} must be an integer, got {v!r}")
    v = int(v)
    if minimum is not None and v < minimum:
        raise error(f"{name} must be >= {minimum}, got {v}")
    if maximum is not None and v > maximum:
        raise error(f"{name} must be <= {maximum}, got {v} (raise the limit only if you have the memory)")
    return v


def vector(
    name: str,
    v,
    n: int | None = None,
    *,
    min_count: int = 0,
    above=None,
    minimum=None,
    error: type[InputError] = InputError,
) -> tuple:
    """A sequence of finite numbers (exactly ``n``, or at least ``min_count``) as a tuple of floats."""
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__len__"):
        raise error(f"{name} must be a list of {n or 'some'} numbers, got {v!r}")
    count = n if n is not None else (f"at least {min_count}" if min_count else "some")
    if (
        (n is not None and len(v) != n)
        or len(v) < min_count
        or not all(is_number(x) and math.isfinite(x) for x in v)
    ):
        raise error(f"{name} must be a list of {count} numbers, all finite, got {list(v)!r}")
    return tuple(
        number(f"{name}[{k}]", x, above=above, minimum=minimum, error=error) for k, x in enumerate(v)
    )


def samples(name: str, v, size: int = 3, *, error: type[InputError] = InputError) -> np.ndarray:
    """``v`` as a float array of shape (..., size), every entry finite; else an error naming the
    argument, the sample (index along the leading axes) and the component.

    >>> samples("pose", [[0.0, 0.4, 1.0], [0.0, float("nan"), 1.0]])
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: pose is not finite at sample 1, component 1 (nan)
    """
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be an array of numbers with shape (..., {size}), got {v!r}") from None
    if a.shape[-1:] != (size,):
        raise error(f"{name} must have shape (..., {size}), got shape {a.shape}")
    if not np.isfinite(a).all():
        flat = a.reshape(-1, size)
        n, k = np.argwhere(~np.isfinite(flat))[0]
        where = f"sample {n}, component {k}" if a.ndim > 1 else f"component {k}"
        raise error(f"{name} is not finite at {where} ({flat[n, k]})")
    return a
