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

__all__ = [
    "number",
    "integer",
    "vector",
    "is_number",
    "samples",
    "instance",
    "choice",
    "times",
    "MAX_MAGNITUDE",
]


def is_number(v) -> bool:
    """A real number that is not a bool (Python or numpy)."""
    return not isinstance(v, (bool, np.bool_)) and isinstance(v, numbers.Real)


def instance(name: str, v, kind: type, *, error: type[InputError] = InputError):
    """``v`` itself if it is a ``kind``, else an error naming the argument and what it got.

    >>> instance("design", None, int)
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: design must be an int, got None
    """
    if not isinstance(v, kind):
        got = repr(v) if v is None or isinstance(v, (str, int, float)) else f"a {type(v).__name__}"
        article = "an" if kind.__name__[:1].lower() in "aeiou" else "a"
        raise error(f"{name} must be {article} {kind.__name__}, got {got}")
    return v


def choice(name: str, v, kind, *, error: type[InputError] = InputError):
    """The member of the enum ``kind`` that ``v`` is or whose value ``v`` is, else an error listing them.

    >>> import enum
    >>> class Mode(str, enum.Enum):
    ...     A = "a"
    >>> choice("mode", "a", Mode) is Mode.A
    True
    >>> choice("mode", "b", Mode)
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: mode must be one of ['a'], got 'b'
    """
    if isinstance(v, kind):
        return v
    values = [m.value for m in kind]
    if isinstance(v, bool) or not isinstance(v, (str, int, float)) or v not in values:
        raise error(f"{name} must be one of {values}, got {v!r}")
    return kind(v)


def _g(v) -> str:
    return f"{float(v):g}"


def number(
    name: str, v, *, minimum=None, maximum=None, above=None, below=None, error: type[InputError] = InputError
) -> float:
    """A finite real number as float, optionally in bounds (``above``/``below`` strict)."""
    if (type(v) is not float and not is_number(v)) or not math.isfinite(v):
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


MAX_MAGNITUDE = 1e100
"""Largest |value| of a motion sample (pose, rate, acceleration, jerk, snap, SI units) that the
dynamic model takes (``samples(..., limit=MAX_MAGNITUDE)``): the model squares rates and
accelerations (and the limits at a singular instant multiply series of them), which overflows double
precision from about 1e154 on, and a value far below that can still make an intermediate term
infinite (``xdd = 1e308``). No robot's motion comes near 1e100."""


def samples(
    name: str,
    v,
    size: int = 3,
    *,
    shape: tuple | None = None,
    like: str = "x",
    finite: bool = True,
    limit: float | None = None,
    error: type[InputError] = InputError,
) -> np.ndarray:
    """``v`` as a float array of shape (..., size) (or exactly ``shape``, that of the argument
    ``like``), every entry finite (unless ``finite`` is False: the caller checks later) and, with
    ``limit``, of magnitude at most ``limit``; else an error naming the argument, the sample (index
    along the leading axes) and the component.

    >>> samples("pose", [[0.0, 0.4, 1.0], [0.0, float("nan"), 1.0]])
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: pose is not finite at sample 1, component 1 (nan)
    >>> samples("xd", [0.0, 0.0, 1e200], limit=MAX_MAGNITUDE)
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: xd is too large at component 2 (1e+200): the model overflows above 1e+100
    """
    if type(v) is np.ndarray and v.dtype == np.float64:
        a = v
    else:
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise error(
                f"{name} must be an array of numbers with shape (..., {size}), got {_short(v)}"
            ) from None
    if a.shape[-1:] != (size,):
        raise error(f"{name} must have shape (..., {size}), got shape {a.shape}")
    if shape is not None and a.shape != tuple(shape):
        raise error(f"{name} has shape {a.shape}, expected {tuple(shape)} like {like}")
    if not finite:
        return a
    bound = math.inf if limit is None else limit
    if a.size <= 12:  # a sample or a few: plain floats are faster than numpy's reductions
        total = sum(map(abs, a.ravel().tolist()))  # NaN and inf propagate; a false alarm is checked below
        ok = total <= bound if limit is not None else math.isfinite(total)
    else:
        ok = bool(np.abs(a).max() <= bound) if limit is not None else bool(np.isfinite(a).all())
    if not ok:
        flat = a.reshape(-1, size)
        nonfinite = ~np.isfinite(flat)
        bad = nonfinite if nonfinite.any() else np.abs(flat) > bound
        if not bad.any():  # a sum above the bound (or overflowing) of entries each within it
            return a
        n, k = np.argwhere(bad)[0]
        where = f"sample {n}, component {k}" if a.ndim > 1 else f"component {k}"
        if not math.isfinite(flat[n, k]):
            raise error(f"{name} is not finite at {where} ({flat[n, k]})")
        raise error(f"{name} is too large at {where} ({flat[n, k]:g}): the model overflows above {bound:g}")
    return a


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def times(name: str, v, n: int, *, error: type[InputError] = InputError) -> np.ndarray:
    """Sample times (s) for ``n`` samples: shape (n,), finite, strictly increasing; else an error
    naming the argument and the first sample that breaks the rule.

    >>> times("time", [0.0, 0.2, 0.1], 3)
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: time must increase strictly: time[2] = 0.1 s follows time[1] = 0.2 s
    """
    try:
        t = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be an array of sample times (s), got {_short(v)}") from None
    if t.shape != (n,):
        raise error(f"{name} must have shape ({n},), one time per sample, got shape {t.shape}")
    if not np.isfinite(t).all():
        k = int(np.argmax(~np.isfinite(t)))
        raise error(f"{name} is not finite at sample {k} ({t[k]})")
    steps = np.diff(t)
    if n > 1 and not (steps > 0).all():
        k = int(np.argmax(~(steps > 0))) + 1
        raise error(
            f"{name} must increase strictly: {name}[{k}] = {t[k]:g} s follows "
            f"{name}[{k - 1}] = {t[k - 1]:g} s"
        )
    return t
