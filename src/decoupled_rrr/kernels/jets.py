"""Truncated Taylor series in time ("jets") over numpy arrays, and the kernels of :mod:`.source` on them.

A :class:`Jet` holds the coefficients f_j = f^(j)(t0) / j! of f(t0 + h) = sum_j f_j h^j for
j < n, leading axis j, over any batch shape; +, -, *, /, ``**`` (integer), ``sin``, ``cos``,
``sqrt``, ``atan2``, ``maximum`` and ``minimum`` follow the usual recurrences. This module is
itself an ``xp`` for :mod:`.source` (the same names as numpy and :mod:`math`): :func:`source_on_jets`
runs that one source with ``xp`` bound here, so feeding x(t0 + h) = x + xd h + xdd h^2/2 + ...
gives every model quantity as a series in time.

Each jet also carries magnitudes m_j: the first-order change of f_j when every input and constant
is perturbed by its own size (a forward error bound divided by the unit roundoff, without its
second-order terms), so a coefficient made by cancellation has m_j >> |f_j|. A coefficient
**vanishes** when |f_j| <= tol m_j, a test free of units and of the time scale. Division a / b where b's first
k coefficients vanish is l'Hopital's rule to order k: if a's first k coefficients vanish too, the
quotient is (a_k + a_(k+1) h + ...) / (b_k + b_(k+1) h + ...) with k fewer coefficients;
otherwise it has a pole and its coefficients are inf; if b vanishes to every order held, the
quotient is unresolved (NaN: more derivatives are needed). The tolerances are :data:`DEN_TOL`
(relative, equal to ``singularities.SINGULAR_SINE``) and :data:`NUM_TOL`, changed with
:func:`tolerances`.

Examples
--------
>>> import numpy as np
>>> t = Jet([0.0, 1.0, 0.0])                    # t itself at t0 = 0, to order 2
>>> q = sin(t) / t                              # sin t / t -> 1 - t^2/6: l'Hopital to order 1
>>> [float(v) for v in q.c]
[1.0, 0.0]
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import importlib.util
import math

import numpy as np

from . import source

__all__ = ["Jet", "taylor", "derivatives", "sin", "cos", "sqrt", "atan2", "maximum", "minimum", "nan",
           "tolerances", "DEN_TOL", "NUM_TOL", "source_on_jets"]

nan = math.nan

DEN_TOL = 1e-9
"""Default relative tolerance under which a denominator's coefficient vanishes (as
``singularities.SINGULAR_SINE`` for an alignment sine)."""

NUM_TOL = 1e-7
"""Default relative tolerance under which a numerator's coefficient vanishes where its
denominator's does (the crossing condition's, as ``inverse_dynamics(condition_tol=...)``)."""

_TOL = contextvars.ContextVar("jet_tolerances", default=(DEN_TOL, NUM_TOL))


@contextlib.contextmanager
def tolerances(den: float = DEN_TOL, num: float = NUM_TOL):
    """Use these vanishing tolerances for the divisions inside the block (per thread / context)."""
    token = _TOL.set((float(den), float(num)))
    try:
        yield
    finally:
        _TOL.reset(token)


class Jet:
    """A truncated Taylor series: coefficients ``c`` and magnitudes ``m``, both (n, *batch).

    ``Jet(c)`` takes the coefficients (magnitudes |c|); ``len(jet)`` is n. Operations with plain
    numbers or arrays (of the batch shape) treat them as constants; two jets combine to the shorter
    length. Comparisons compare the values (coefficient 0) and give boolean arrays.
    """

    __slots__ = ("c", "m")
    __array_ufunc__ = None  # numpy defers to the reflected operators

    def __init__(self, c, m=None):
        self.c = np.asarray(c, dtype=float)
        self.m = np.abs(self.c) if m is None else m

    def __len__(self) -> int:
        return self.c.shape[0]

    def __repr__(self) -> str:
        return f"Jet({self.c!r})"

    @property
    def value(self) -> np.ndarray:
        """f(t0), the coefficient of h^0."""
        return self.c[0]

    # -- arithmetic -------------------------------------------------------------------------
    def __add__(self, other):
        if isinstance(other, Jet):
            n = min(len(self), len(other))
            (a, ma), (b, mb) = _aligned(self, other, n)
            return Jet(a + b, ma + mb)
        other = np.asarray(other, dtype=float)
        full = (len(self),) + np.broadcast_shapes(self.c.shape[1:], other.shape)
        c, m = np.broadcast_to(self.c, full).copy(), np.broadcast_to(self.m, full).copy()
        c[0] += other
        m[0] += np.abs(other)
        return Jet(c, m)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.c, self.m)

    def __pos__(self):
        return self

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.c * other, (self.m + np.abs(self.c)) * np.abs(other))
        n = min(len(self), len(other))
        (a, ma), (b, mb) = _aligned(self, other, n)
        return Jet(_cauchy(a, b, n), _cauchy(np.abs(a), mb, n) + _cauchy(ma, np.abs(b), n))

    __rmul__ = __mul__

    def __truediv__(self, other):
        if not isinstance(other, Jet):
            return Jet(self.c / other, (self.m + np.abs(self.c)) / np.abs(other))
        return _divide(self, other)

    def __rtruediv__(self, other):
        return _divide(_constant(other, len(self)), self)

    def __pow__(self, k: int):
        if not (isinstance(k, int) and k >= 1):
            raise TypeError("a Jet's power must be a positive integer")
        out = self
        for _ in range(k - 1):
            out = out * self
        return out

    def __abs__(self):
        return Jet(self.c * np.where(self.c[0] < 0, -1.0, 1.0), self.m)

    # -- comparisons on the value -----------------------------------------------------------
    def __lt__(self, other):
        return self.c[0] < _value(other)

    def __le__(self, other):
        return self.c[0] <= _value(other)

    def __gt__(self, other):
        return self.c[0] > _value(other)

    def __ge__(self, other):
        return self.c[0] >= _value(other)


def _value(v):
    return v.c[0] if isinstance(v, Jet) else v


def _constant(v, n: int) -> Jet:
    v = np.asarray(v, dtype=float)
    c = np.zeros((n,) + v.shape)
    c[0] = v
    return Jet(c)


def _aligned(a: Jet, b: Jet, n: int):
    """((c, m) of a, (c, m) of b) to n coefficients, broadcast to one batch shape."""
    shape = np.broadcast_shapes(a.c.shape[1:], b.c.shape[1:])

    def expand(v):
        v = v[:n]
        return np.broadcast_to(v.reshape(v.shape[:1] + (1,) * (len(shape) + 1 - v.ndim) + v.shape[1:]), (n,) + shape)

    return [(expand(v.c), expand(v.m)) for v in (a, b)]


def _cauchy(a, b, n):
    """Coefficients 0..n-1 of the product of two series (Cauchy product)."""
    out = np.zeros((n,) + np.broadcast_shapes(a.shape[1:], b.shape[1:]))
    for k in range(n):
        for j in range(k + 1):
            out[k] = out[k] + a[j] * b[k - j]
    return out


def _quotient(a, ma, b, mb, n):
    """q = a / b (arrays of coefficients, b[0] != 0) to n coefficients, with magnitudes."""
    shape = np.broadcast_shapes(a.shape[1:], b.shape[1:])
    q, mq = np.zeros((n,) + shape), np.zeros((n,) + shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(n):
            s, ms = a[k], ma[k]
            for j in range(1, k + 1):
                s = s - b[j] * q[k - j]
                ms = ms + mb[j] * np.abs(q[k - j]) + np.abs(b[j]) * mq[k - j]
            q[k] = s / b[0]
            mq[k] = (ms + mb[0] * np.abs(q[k])) / np.abs(b[0])
    return q, mq


def _divide(a: Jet, b: Jet) -> Jet:
    """a / b with l'Hopital's rule where b's leading coefficients vanish (module docstring)."""
    den_tol, num_tol = _TOL.get()
    n = min(len(a), len(b))
    (ac, am), (bc, bm) = _aligned(a, b, n)
    shape = ac.shape[1:]
    k = np.cumprod(np.abs(bc) <= den_tol * bm, axis=0).sum(axis=0)  # leading vanishing coefficients of b
    if not k.any():
        return Jet(*_quotient(ac, am, bc, bm, n))
    resolved = k < n
    length = n - int(k[resolved].max(initial=0))
    idx = np.minimum(k[None] + np.arange(length).reshape((-1,) + (1,) * len(shape)), n - 1)
    take = lambda v: np.take_along_axis(v, idx, axis=0)  # noqa: E731  (shift each element by its k)
    q, mq = _quotient(take(ac), take(am), take(bc), take(bm), length)
    a_vanish = np.cumprod(np.abs(ac) <= num_tol * am, axis=0).sum(axis=0) >= np.minimum(k, n)
    q = np.where(~a_vanish, np.inf, np.where(resolved, q, np.nan))  # a pole is known at any order held
    return Jet(q, np.where(np.isfinite(q), mq, np.inf))


# -- element-wise functions (the xp namespace of :mod:`.source`) -------------------------------------
def _trig(a: Jet):
    """(sin a, cos a) by s' = c a', c' = -s a'."""
    n = len(a)
    s, c = np.zeros_like(a.c), np.zeros_like(a.c)
    ms, mc = np.zeros_like(a.c), np.zeros_like(a.c)
    s[0], c[0] = np.sin(a.c[0]), np.cos(a.c[0])
    ms[0], mc[0] = np.abs(c[0]) * a.m[0], np.abs(s[0]) * a.m[0]
    for k in range(1, n):
        for j in range(1, k + 1):
            s[k] += j * a.c[j] * c[k - j] / k
            c[k] -= j * a.c[j] * s[k - j] / k
            ms[k] += j * (a.m[j] * np.abs(c[k - j]) + np.abs(a.c[j]) * mc[k - j]) / k
            mc[k] += j * (a.m[j] * np.abs(s[k - j]) + np.abs(a.c[j]) * ms[k - j]) / k
    return Jet(s, ms), Jet(c, mc)


def sin(a):
    return _trig(a)[0] if isinstance(a, Jet) else np.sin(a)


def cos(a):
    return _trig(a)[1] if isinstance(a, Jet) else np.cos(a)


def sqrt(a):
    """sqrt by r_k = (a_k - sum_{0<j<k} r_j r_{k-j}) / (2 r_0)."""
    if not isinstance(a, Jet):
        return np.sqrt(a)
    r, mr = np.zeros_like(a.c), np.zeros_like(a.c)
    with np.errstate(divide="ignore", invalid="ignore"):
        r[0] = np.sqrt(a.c[0])
        mr[0] = a.m[0] / (2 * r[0])
        for k in range(1, len(a)):
            s, ms = a.c[k], a.m[k]
            for j in range(1, k):
                s, ms = s - r[j] * r[k - j], ms + 2 * mr[j] * np.abs(r[k - j])
            r[k] = s / (2 * r[0])
            mr[k] = (ms + 2 * mr[0] * np.abs(r[k])) / (2 * r[0])
    return Jet(r, mr)


def _d(a: Jet) -> Jet:
    """d/dh of a series: coefficients (j + 1) f_(j+1)."""
    w = np.arange(1, len(a)).reshape((-1,) + (1,) * (a.c.ndim - 1))
    return Jet(a.c[1:] * w, a.m[1:] * w)


def atan2(y, x):
    """atan2 by theta' = (x y' - y x') / (x^2 + y^2), integrated from atan2(y_0, x_0)."""
    if not isinstance(y, Jet) and not isinstance(x, Jet):
        return np.arctan2(y, x)
    n = min(len(v) for v in (y, x) if isinstance(v, Jet))
    y, x = (v if isinstance(v, Jet) else _constant(v, n) for v in (y, x))
    theta0 = np.arctan2(y.c[0], x.c[0])
    if n == 1:
        return Jet(theta0[None])
    rate = (x * _d(y) - y * _d(x)) / (x * x + y * y)
    w = np.arange(1, n).reshape((-1,) + (1,) * (rate.c.ndim - 1))
    return Jet(np.concatenate([theta0[None] + 0 * rate.c[:1], rate.c / w]),
               np.concatenate([np.abs(theta0)[None] + 0 * rate.m[:1], rate.m / w]))


def _pick(first, a, b):
    if not isinstance(a, Jet) and not isinstance(b, Jet):
        return np.where(first, a, b)
    n = min(len(v) for v in (a, b) if isinstance(v, Jet))
    a, b = (v if isinstance(v, Jet) else _constant(v, n) for v in (a, b))
    (ac, am), (bc, bm) = _aligned(a, b, n)
    return Jet(np.where(first, ac, bc), np.where(first, am, bm))


def maximum(a, b):
    return _pick(_value(a) >= _value(b), a, b)


def minimum(a, b):
    return _pick(_value(a) <= _value(b), a, b)


# -- series of a motion -------------------------------------------------------------------------------
def taylor(values) -> Jet:
    """The jet of f(t0 + h) from f and its derivatives ``values`` = (f, f', f'', ...) at t0.

    ``values``: a sequence of arrays of one shape (or an array (n, ...)); coefficient j is f^(j) / j!.
    """
    v = np.asarray(values, dtype=float)
    return Jet(v / np.array([math.factorial(j) for j in range(len(v))]).reshape((-1,) + (1,) * (v.ndim - 1)))


def derivatives(f: Jet) -> np.ndarray:
    """f and its time derivatives at t0, shape (n, *batch): j! times coefficient j (inverse of :func:`taylor`)."""
    return f.c * np.array([math.factorial(j) for j in range(len(f))]).reshape((-1,) + (1,) * (f.c.ndim - 1))


@functools.cache
def source_on_jets():
    """:mod:`.source` executed once more with ``xp`` bound to this module: its kernels on jets."""
    spec = importlib.util.spec_from_file_location("decoupled_rrr.kernels._jets_source", source.__file__)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.xp = importlib.import_module(__name__)
    return mod
