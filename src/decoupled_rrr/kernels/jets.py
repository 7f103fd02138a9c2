"""Truncated Taylor series in time ("jets") over numpy arrays, and the kernels of :mod:`.source` on them.

A :class:`Jet` holds the coefficients f_j = f^(j)(t0) T^j / j! of f(t0 + T eta) = sum_j f_j eta^j
for j < n, leading axis j, over any batch shape (T is a time scale per sample, 1 s unless the
caller scales: ``taylor(values, scale=T)``); +, -, ``*``, /, ``**`` (integer), ``sin``, ``cos``,
``sqrt``, ``atan2``, ``maximum`` and ``minimum`` follow the usual recurrences. This module is
itself an ``xp`` for :mod:`.source` (the same names as numpy and :mod:`math`): :func:`source_on_jets`
runs that one source with ``xp`` bound here, so feeding x(t0 + h) = x + xd h + xdd h^2/2 + ...
gives every model quantity as a series in time.

Each jet also carries magnitudes m_j: the first-order change of f_j when every input and constant
is perturbed by its own size (a forward error bound divided by the unit roundoff, without its
second-order terms), so a coefficient made by cancellation has m_j >> |f_j|. A coefficient
**vanishes** when |f_j| <= tol max_i m_i, the largest magnitude of the series' coefficients: the
size of its terms over the time scale T, so a coefficient negligible at the motion's own scale
(a derivative of ~1e-45 beside O(1) ones) vanishes too, and the test is free of units.

Division a / b is per sample. Where b's first k coefficients vanish, b has a zero of order k at
h = 0 and the quotient is l'Hopital's rule to order k: if a's first k coefficients vanish too, it
is (a_k + a_(k+1) h + ...) / (b_k + b_(k+1) h + ...), whose last k coefficients are unknown (NaN);
otherwise it has a pole and its coefficients are inf; if b vanishes to every order held, the
quotient is unresolved (NaN: more derivatives are needed). A zero is taken at h = 0 only where it
is there at b's own scale: the root radius its lower coefficients imply, h* = max_(j<k)
(|b_j| / |b_k|)^(1/(k-j)), must be below :data:`NEAR_RATIO` times b's scale beyond order k,
min_(j>k) (|b_k| / |b_j|)^(1/(j-k)). Near a zero of higher multiplicity but not on it (b ~ (h + u)^4
a little away from a stop) that ratio is 1/4 or more whatever u, and the division is the regular
one, b_0 != 0. The tolerances are :data:`DEN_TOL` (equal to ``singularities.SINGULAR_SINE``) and
:data:`NUM_TOL`, changed with :func:`tolerances`.

Examples
--------
>>> import numpy as np
>>> t = Jet([0.0, 1.0, 0.0])                    # t itself at t0 = 0, to order 2
>>> q = sin(t) / t                              # sin t / t -> 1 - t^2/6: l'Hopital to order 1
>>> [float(v) for v in q.c]                     # the last coefficient needs t^3's: unknown
[1.0, 0.0, nan]
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import importlib.util
import math
import sys
import types

import numpy as np

from . import source

__all__ = [
    "Jet",
    "taylor",
    "derivatives",
    "time_scale",
    "sin",
    "cos",
    "sqrt",
    "atan2",
    "maximum",
    "minimum",
    "nan",
    "tolerances",
    "DEN_TOL",
    "NUM_TOL",
    "NEAR_RATIO",
    "source_on_jets",
]

nan = math.nan
"""NaN, the kernels' ``xp.nan`` (a constant series)."""

DEN_TOL = 1e-9
"""Default relative tolerance under which a denominator's coefficient vanishes (as
``singularities.SINGULAR_SINE`` for an alignment sine)."""

NUM_TOL = 1e-7
"""Default relative tolerance under which a numerator's coefficient vanishes where its
denominator's does (the crossing condition's, as ``inverse_dynamics(condition_tol=...)``)."""

NEAR_RATIO = 0.01
"""Largest ratio of a denominator's root radius to its scale beyond the vanishing order at which its
zero is taken at h = 0 (module docstring): on a zero it is the relative offset of the instant
(~1e-13 at a bisected crossing, (unit roundoff)^(1/k) at an exact stop of order k), near one of
multiplicity m it is at least (m - 1) / (2 m) >= 1/4."""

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
    """A truncated Taylor series: coefficients ``c`` and magnitudes ``m``, both ``(n, *batch)``.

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
            (a, ma), (b, mb) = _aligned(self, other)
            return _jet(a + b, ma + mb)
        c, m = self.c, self.m
        if not isinstance(other, float):
            other = np.asarray(other, dtype=float)
            if other.ndim > c.ndim - 1 or np.broadcast_shapes(c.shape[1:], other.shape) != c.shape[1:]:
                full = (len(self),) + np.broadcast_shapes(c.shape[1:], other.shape)
                c, m = np.broadcast_to(c, full), np.broadcast_to(m, full)
        c, m = c.copy(), m.copy()
        c[0] += other
        m[0] += abs(other)
        return _jet(c, m)

    __radd__ = __add__

    def __neg__(self):
        return _jet(-self.c, self.m)

    def __pos__(self):
        return self

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if not isinstance(other, Jet):
            return _jet(self.c * other, (self.m + np.abs(self.c)) * abs(other))
        (a, ma), (b, mb) = _aligned(self, other)
        return _jet(*_product(a, ma, b, mb))

    __rmul__ = __mul__

    def __truediv__(self, other):
        if not isinstance(other, Jet):
            return _jet(self.c / other, (self.m + np.abs(self.c)) / abs(other))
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
        sign = np.where(self.c[0] < 0, -1.0, 1.0)
        return _jet(self.c * sign, self.m)

    # -- comparisons on the value -----------------------------------------------------------
    def __lt__(self, other):
        return self.c[0] < _value(other)

    def __le__(self, other):
        return self.c[0] <= _value(other)

    def __gt__(self, other):
        return self.c[0] > _value(other)

    def __ge__(self, other):
        return self.c[0] >= _value(other)


def _jet(c, m) -> Jet:
    """A Jet of the arrays c and m as they are (no conversion: the operations' own results)."""
    out = object.__new__(Jet)
    out.c = c
    out.m = m
    return out


def _value(v):
    return v.c[0] if isinstance(v, Jet) else v


def _constant(v, n: int) -> Jet:
    v = np.asarray(v, dtype=float)
    c = np.zeros((n,) + v.shape)
    c[0] = v
    return Jet(c)


def _expand(v, n: int, shape):
    """The first n coefficients of v (n', *b) broadcast to (n, *shape) (b broadcasting to shape)."""
    v = v[:n]
    return np.broadcast_to(
        v.reshape(v.shape[:1] + (1,) * (len(shape) + 1 - v.ndim) + v.shape[1:]), (len(v),) + shape
    )


def _aligned(a: Jet, b: Jet, n: int | None = None):
    """((c, m) of a, (c, m) of b) to n coefficients (default the shorter length), one batch shape."""
    n = min(len(a), len(b)) if n is None else n
    if a.c.shape[1:] == b.c.shape[1:]:  # the common case: one batch, at most a length to cut
        return (a.c[:n], a.m[:n]), (b.c[:n], b.m[:n])
    shape = np.broadcast_shapes(a.c.shape[1:], b.c.shape[1:])
    return [(_expand(v.c, n, shape), _expand(v.m, n, shape)) for v in (a, b)]


@functools.cache
def _antidiagonals(n: int):
    """For the Cauchy product of two series of n coefficients: the flat indices i n + j of the pairs
    with i + j < n, grouped by i + j, and where each group starts (for ``np.add.reduceat``)."""
    i, j = np.divmod(np.arange(n * n), n)
    keep = i + j < n
    flat, order = np.arange(n * n)[keep], np.argsort((i + j)[keep], kind="stable")
    return flat[order], np.searchsorted((i + j)[keep][order], np.arange(n))


def _product(a, ma, b, mb):
    """(c, m) of the product of two series (coefficients and magnitudes (n, *batch) each): the Cauchy
    product c_k = sum_(i+j=k) a_i b_j, and m_k = sum_(i+j=k) |a_i| mb_j + ma_i |b_j|. Each sum takes
    only its own pairs, so a NaN coefficient (an unknown one) reaches only the coefficients above it."""
    n = a.shape[0]
    if n <= 2:  # written out: most products of the limit's numerators are this short
        aa, ab = np.abs(a), np.abs(b)
        if n == 1:
            return a * b, aa * mb + ma * ab
        c, m = np.empty_like(a), np.empty_like(a)
        c[0], m[0] = a[0] * b[0], aa[0] * mb[0] + ma[0] * ab[0]
        c[1] = a[0] * b[1] + a[1] * b[0]
        m[1] = aa[0] * mb[1] + ma[0] * ab[1] + aa[1] * mb[0] + ma[1] * ab[0]
        return c, m
    flat, starts = _antidiagonals(n)
    lead = (n, 1) + a.shape[1:]
    pairs = np.empty((2, n) + b.shape)
    np.multiply(a.reshape(lead), b, out=pairs[0])
    np.multiply(np.abs(a).reshape(lead), mb, out=pairs[1])
    pairs[1] += ma.reshape(lead) * np.abs(b)
    sums = np.add.reduceat(pairs.reshape((2, n * n) + b.shape[1:])[:, flat], starts, axis=1)
    return sums[0], sums[1]


def _quotient(a, ma, b, mb, n):
    """q = a / b (arrays of coefficients, b[0] != 0) to n coefficients, with magnitudes."""
    shape = np.broadcast_shapes(a.shape[1:], b.shape[1:])
    q, mq = np.zeros((n,) + shape), np.zeros((n,) + shape)
    ab = np.abs(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in range(n):
            s, ms = a[k], ma[k]
            if k:
                s = s - np.einsum("j...,j...->...", b[1 : k + 1], q[k - 1 :: -1])
                ms = (
                    ms
                    + np.einsum("j...,j...->...", mb[1 : k + 1], np.abs(q[k - 1 :: -1]))
                    + np.einsum("j...,j...->...", ab[1 : k + 1], mq[k - 1 :: -1])
                )
            q[k] = s / b[0]
            mq[k] = (ms + mb[0] * np.abs(q[k])) / ab[0]
    return q, mq


def _vanishing(c, m, tol):
    """Per sample, how many leading coefficients of a series (c, m: (n, *batch)) vanish:
    |c_j| <= tol max_i m_i over the finite magnitudes (an unknown, NaN, coefficient never does)."""
    size = np.where(np.isfinite(m), m, 0.0).max(axis=0)
    return np.cumprod(np.abs(c) <= tol * size, axis=0).sum(axis=0)


def _apparent(c, k):
    """Per sample: True where the k leading vanishing coefficients of a denominator's series c (nb,
    *batch) put its zero near h = 0 but not at it (the root radius of its lower part beyond
    :data:`NEAR_RATIO` times its scale above order k, module docstring) and c_0 != 0."""
    nb = len(c)
    ac = np.abs(c)
    kk = np.minimum(k, nb - 1)
    ck = np.take_along_axis(ac, kk[None], axis=0)[0]
    radius, scale = np.zeros(ck.shape), np.full(ck.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(nb):
            radius = np.where(j < k, np.fmax(radius, (ac[j] / ck) ** (1.0 / np.maximum(k - j, 1))), radius)
            scale = np.where(j > k, np.fmin(scale, (ck / ac[j]) ** (1.0 / np.maximum(j - k, 1))), scale)
        return (k >= 1) & (k < nb) & (c[0] != 0) & np.isfinite(radius) & (radius > NEAR_RATIO * scale)


def _divide(a: Jet, b: Jet) -> Jet:
    """a / b with l'Hopital's rule, per sample, where b has a zero at h = 0 (module docstring)."""
    den_tol, num_tol = _TOL.get()
    n = min(len(a), len(b))
    (ac, am), (bc, bm) = _aligned(a, b, n)
    shape = ac.shape[1:]
    bfc, bfm = (
        (b.c, b.m) if b.c.shape[1:] == shape else (_expand(b.c, len(b), shape), _expand(b.m, len(b), shape))
    )
    k = _vanishing(bfc, bfm, den_tol)
    if k.any():
        k = np.where(_apparent(bfc, k), 0, k)
    if not k.any():
        return _jet(*_quotient(ac, am, bc, bm, n))
    # shift each sample by its own k: (a_k + ...) / (b_k + ...), unknown (NaN) past coefficient n - 1
    j = np.arange(n).reshape((-1,) + (1,) * len(shape)) + k[None]
    known, idx = j < n, np.minimum(j, n - 1)

    def take(v, fill):
        return np.where(known, np.take_along_axis(v, idx, axis=0), fill)

    q, mq = _quotient(take(ac, nan), take(am, np.inf), take(bc, nan), take(bm, np.inf), n)
    ka = _vanishing(ac, am, num_tol)
    lead = np.take_along_axis(ac, np.minimum(ka, n - 1)[None], axis=0)[0]
    pole = (ka < np.minimum(k, n)) & np.isfinite(lead)  # a pole is known at any order held
    q = np.where(pole, np.inf, q)
    return _jet(q, np.where(np.isfinite(q), mq, np.inf))


# -- element-wise functions (the xp namespace of :mod:`.source`) -------------------------------------
def _trig(a: Jet):
    """(sin a, cos a) by s' = c a', c' = -s a'."""
    n = len(a)
    s, c = np.zeros_like(a.c), np.zeros_like(a.c)
    ms, mc = np.zeros_like(a.c), np.zeros_like(a.c)
    s[0], c[0] = np.sin(a.c[0]), np.cos(a.c[0])
    ms[0], mc[0] = np.abs(c[0]) * a.m[0], np.abs(s[0]) * a.m[0]
    dot = functools.partial(np.einsum, "j...,j...->...")  # sum over the leading axis
    for k in range(1, n):
        w = (np.arange(1, k + 1) / k).reshape((-1,) + (1,) * (a.c.ndim - 1))
        da, dm = w * a.c[1 : k + 1], w * a.m[1 : k + 1]
        s[k] = dot(da, c[k - 1 :: -1])
        c[k] = -dot(da, s[k - 1 :: -1])
        ms[k] = dot(dm, np.abs(c[k - 1 :: -1])) + dot(np.abs(da), mc[k - 1 :: -1])
        mc[k] = dot(dm, np.abs(s[k - 1 :: -1])) + dot(np.abs(da), ms[k - 1 :: -1])
    return _jet(s, ms), _jet(c, mc)


def sin(a):
    """sin of a :class:`Jet` (its series, with ``cos``'s, by the recurrence of ``_trig``) or of an
    array (numpy's)."""
    return _trig(a)[0] if isinstance(a, Jet) else np.sin(a)


def cos(a):
    """cos of a :class:`Jet` (its series, with ``sin``'s) or of an array (numpy's)."""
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
            if k > 1:
                s = s - np.einsum("j...,j...->...", r[1:k], r[k - 1 : 0 : -1])
                ms = ms + 2 * np.einsum("j...,j...->...", mr[1:k], np.abs(r[k - 1 : 0 : -1]))
            r[k] = s / (2 * r[0])
            mr[k] = (ms + 2 * mr[0] * np.abs(r[k])) / (2 * r[0])
    return _jet(r, mr)


def _d(a: Jet) -> Jet:
    """d/dh of a series: coefficients (j + 1) f_(j+1)."""
    w = np.arange(1, len(a)).reshape((-1,) + (1,) * (a.c.ndim - 1))
    return _jet(a.c[1:] * w, a.m[1:] * w)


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
    return _jet(
        np.concatenate([theta0[None] + 0 * rate.c[:1], rate.c / w]),
        np.concatenate([np.abs(theta0)[None] + 0 * rate.m[:1], rate.m / w]),
    )


def _pick(first, a, b):
    if not isinstance(a, Jet) and not isinstance(b, Jet):
        return np.where(first, a, b)
    n = min(len(v) for v in (a, b) if isinstance(v, Jet))
    a, b = (v if isinstance(v, Jet) else _constant(v, n) for v in (a, b))
    (ac, am), (bc, bm) = _aligned(a, b, n)
    return _jet(np.where(first, ac, bc), np.where(first, am, bm))


def maximum(a, b):
    """Element-wise the larger of a and b by their values (order-0 coefficients): the whole series
    of the one picked (no branch on values: both are evaluated)."""
    return _pick(_value(a) >= _value(b), a, b)


def minimum(a, b):
    """Element-wise the smaller of a and b by their values, the whole series of the one picked."""
    return _pick(_value(a) <= _value(b), a, b)


# -- series of a motion -------------------------------------------------------------------------------
def _powers(n: int, ndim: int, scale):
    """T^j / j! for j < n, shaped (n, 1, ...) against a batch of ``ndim`` axes; ``scale`` T broadcasts
    against the leading batch axes (None: T = 1)."""
    j = np.arange(n).reshape((-1,) + (1,) * ndim)
    fact = np.array([math.factorial(i) for i in range(n)], dtype=float).reshape(j.shape)
    if scale is None:
        return 1.0 / fact
    T = np.asarray(scale, dtype=float)
    return T.reshape((1,) + T.shape + (1,) * (ndim - T.ndim)) ** j / fact


def taylor(values, scale=None) -> Jet:
    """The jet of f(t0 + T eta) in eta from f and its derivatives ``values`` = (f, f', f'', ...) at t0.

    ``values``: a sequence of arrays of one shape (or an array (n, ...)); coefficient j is
    f^(j) T^j / j!. ``scale`` T (s): None (T = 1 s) or an array broadcasting against the leading
    axes of f (one time scale per sample; a power of 2 keeps the coefficients exact).
    """
    v = np.asarray(values, dtype=float)
    return Jet(v * _powers(len(v), v.ndim - 1, scale))


def derivatives(f: Jet, scale=None) -> np.ndarray:
    """f and its time derivatives at t0, shape ``(n, *batch)``: j! times coefficient j, divided by T^j
    (the inverse of :func:`taylor` with the same ``scale``)."""
    return f.c / _powers(len(f), f.c.ndim - 1, scale)


def time_scale(size: float, derivatives) -> np.ndarray:
    """A motion's own time scale T (s) per sample, the ``scale`` of
    :func:`~decoupled_rrr.kernels.jets.taylor`: the shortest time in which one term x^(j) T^j / j!
    of its series alone moves the point by ``size`` (m) or turns phi by 1 rad, rounded to a power of
    2 (scaling by it is exact); 1 at a sample at rest. ``derivatives`` (K + 1, N, d): x, xd, xdd,
    ... with d = 2 (x, y) or 3 (x, y, phi); returns (N,). The scale of
    :func:`decoupled_rrr.dynamics.crossing.motion_scale` (size R) and of
    :func:`decoupled_rrr.robots.limits.motion_scale` (a robot file's size)."""
    d = np.asarray(derivatives, dtype=float)[1:]
    K = len(d)
    size_j = np.abs(d[..., :2]).max(-1) / size  # (K, N), size or rad per s^j
    if d.shape[-1] > 2:
        size_j = np.maximum(size_j, np.abs(d[..., 2]))
    j = np.arange(1, K + 1).reshape(-1, 1)
    fact = np.array([math.factorial(i) for i in range(1, K + 1)], dtype=float).reshape(-1, 1)
    with np.errstate(divide="ignore", over="ignore"):
        T = ((fact / size_j) ** (1.0 / j)).min(axis=0, initial=np.inf)
    exponent = np.clip(np.round(np.log2(np.where(np.isfinite(T) & (T > 0), T, 1.0))), -900 // K, 900 // K)
    return np.ldexp(1.0, exponent.astype(int))


@functools.cache
def source_on_jets() -> types.ModuleType:
    """:mod:`.source` executed once more with ``xp`` bound to this module: its kernels on jets (cached:
    run once per process, through the import system, so that its cached bytecode serves: no compile
    at run time, ~10 ms of ``decoupled-rrr plan``)."""
    spec = importlib.util.spec_from_file_location("decoupled_rrr.kernels._jets_source", source.__file__)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.__dict__["xp"] = sys.modules[__name__]
    return mod
