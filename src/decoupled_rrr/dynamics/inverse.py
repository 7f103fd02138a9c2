"""Inverse dynamic model of all three actuators (Eqs. 3-4): tau = w_b - B^T lam, A^T lam = w_p.

The per-sample closed forms of w_b and w_p are in :func:`decoupled_rrr.kernels.source.model`
(one source, three backends); this module prepares a design's constants, runs the kernel over a
batch and takes the finite limit at samples exactly on a Type 2 singularity of either kind, leg 3's
or the five-bar's (Eq. 5 and its higher-order cases, via :func:`.crossing.singular_limit`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..design import Design
from ..display import html_table, numbers, short_repr
from ..errors import InputError, SingularityError, SingularityWarning
from ..geometry import unreachable_error
from ..kernels import backends, source
from ..singularities import SINGULAR_SINE
from .crossing import Type2Kind, residuals_of, singular_limit
from .kernel import Backend, compiled_backend, evaluate, prepared

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = ["InverseDynamics", "inverse_dynamics", "DynamicModel", "checked_motion"]


@dataclass(frozen=True, repr=False)
class InverseDynamics:
    """Result of :func:`inverse_dynamics`. Leading axes ``...`` are the samples'.

    Attributes
    ----------
    tau : ndarray, shape (..., 3)
        Actuator torques (N m). ``inf`` where ``crossable`` is False (never NaN).
    lam : ndarray, shape (..., 3)
        Lagrange multipliers of Eq. (3) (N/m with the constraints scaled as in :mod:`kinematics`).
    w_b, w_p : ndarray, shape (..., 3)
        Eq. (4) (N m; w_p in N, N, N m).
    q, qd, qdd : ndarray, shape (..., 3)
        Actuated joint motion (rad, rad/s, rad/s^2).
    residual : ndarray, shape (...)
        Leg 3's crossing-condition residual t_s^T w_p = w_p,3 (N m) with t_s = [0, 0, 1] (Eq. 5);
        the five-bar's (N) is ``dynamics.type2_residual(..., kind="five-bar")``.
    sine : ndarray, shape (...)
        sin of the angle from C B3 to A3 B3: zero at an orientation singularity (Type 2).
    fivebar_sine : ndarray, shape (...)
        sin of the angle from A1 C to A2 C: zero at the five-bar's Type 2 singularity.
    type1_sine : ndarray, shape (..., 3)
        sin of the angle from O_i A_i to A_i B_i: zero at a Type 1 singularity of leg i.
    singular : ndarray of bool, shape (...)
        Sample is at a Type 2 singularity of either kind (``|sine| < SINGULAR_SINE`` or
        ``|fivebar_sine| < SINGULAR_SINE``).
    crossable : ndarray of bool, shape (...)
        False where a singular sample violates Eq. (5) or its higher-order conditions (or needs
        more derivatives of the motion than given), or a leg is at a Type 1 singularity: there
        tau is ``inf``.
    """

    tau: np.ndarray
    lam: np.ndarray
    w_b: np.ndarray
    w_p: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    residual: np.ndarray
    sine: np.ndarray
    fivebar_sine: np.ndarray
    type1_sine: np.ndarray
    singular: np.ndarray
    crossable: np.ndarray

    def _rows(self) -> list[tuple[str, str]]:
        tau = np.asarray(self.tau).reshape(-1, 3)
        finite = np.isfinite(tau).all(axis=1)
        shape = np.shape(self.tau)[:-1]
        if shape == ():
            return [("samples", "1"), ("tau", numbers(tau[0], "N m"))]
        bad = int((~finite).sum())
        peak = numbers(np.abs(tau[finite]).max(axis=0), "N m") if finite.any() else "none finite"
        return [
            ("samples", " x ".join(map(str, shape))),
            ("peak |tau| of the finite samples" if bad else "peak |tau|", peak),
            ("singular samples", str(int(np.sum(self.singular)))),
            ("samples with tau infinite", str(bad)),
        ]

    def __repr__(self) -> str:
        """One line: how many samples, peak |tau| over the finite ones, singular and infinite samples."""
        return short_repr("InverseDynamics", [], "; ".join(f"{k} = {v}" for k, v in self._rows()))

    def _repr_html_(self) -> str:
        return html_table("InverseDynamics (Eqs. 3-4)", self._rows())


def inverse_dynamics(
    design: Design,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    *,
    xddd: ArrayLike | None = None,
    xdddd: ArrayLike | None = None,
    time: ArrayLike | None = None,
    condition_tol: float = 1e-7,
    backend: Backend | str | None = None,
) -> InverseDynamics:
    """Actuator torques of all three legs along a platform motion (Eqs. 1-4).

    Parameters
    ----------
    design : Design
    x, xd, xdd : array_like, shape (..., 3)
        Pose [x, y, phi] (m, rad), twist t = [xd, yd, phid] and its derivative; every entry finite
        and at most :data:`~decoupled_rrr.checks.MAX_MAGNITUDE` (1e100) in size, as for the jerk and
        the snap.
    xddd : array_like, shape (..., 3), optional
        Platform jerk (m/s^3, rad/s^3). Needed for the exact limit of tau at a sample exactly on a
        Type 2 singularity (either kind) that the motion crosses at non-zero speed.
    xdddd : array_like, shape (..., 3), optional
        Platform snap (m/s^4, rad/s^4), with ``xddd``. Needed where det A vanishes to order 2 in
        time (a motion that stops on the singularity and leaves it, or meets it tangentially):
        the limit at order k needs the motion's derivatives up to order k + 2.
    time : array_like, shape (N,), optional
        Sample times (s) of a trajectory (x of shape (N, 3)), strictly increasing. Without
        ``xddd``, a singular sample's limit then uses the jerk estimated from its neighbours'
        accelerations (first-order accurate in the sample spacing: at a knot of a C3 law the snap
        jumps, and with it the slope of lam_3; a :class:`~decoupled_rrr.errors.SingularityWarning`
        says so).
    condition_tol : float
        In (0, 1). A singular sample is crossable when t_s^T w_p and, at order k, its first k - 1 time
        derivatives are below condition_tol times their size (the first-order propagated size of
        the terms that make them, ``kernels.jets``); det A's factors' coefficients vanish below
        ``SINGULAR_SINE`` times theirs.
    backend : Backend or {"numpy", "compiled"}, optional
        Kernel backend (``kernels.backends``); None takes the C kernels where they are built.

    Returns
    -------
    InverseDynamics
        At a crossable singular sample tau is the finite limit, each sample's to its own order
        (:func:`.crossing.singular_limit`); 0 where every derivative given is zero (w_p = 0 there, so
        t_s^T w_p and its derivatives up to that order vanish: the limit of the motion that stays at
        rest; a rest with an acceleration, xd = 0 and xdd != 0, is a limit like any other, inf where
        t_s^T w_p != 0); the regular value at a sample flagged singular whose zero of det A is near
        its instant but not at it (a millisecond from a stop on the singularity). At a singular
        sample that is not crossable, tau is ``inf``, ``crossable`` False and a
        :class:`~decoupled_rrr.errors.SingularityWarning` names the first such sample, the kind of
        singularity and the residual. Never NaN: a design that is not a :class:`Design`, inputs of
        the wrong shape, not finite or too large (x, xd, xdd, xddd, xdddd, time not one increasing
        time per sample, condition_tol outside (0, 1)), unreachable poses and torques that overflow
        raise :class:`InputError` naming the argument and the sample.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> r = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 0], [0, 0, 1.0])
    >>> r.tau.shape, bool(r.crossable)
    ((3,), True)
    """
    x, xd, xdd, xddd, xdddd = checked_motion(design, x, xd, xdd, xddd, xdddd)
    if type(condition_tol) is not float or not 0.0 < condition_tol < 1.0:  # (the usual case: one test)
        condition_tol = checks.number("condition_tol", condition_tol, above=0, below=1)
    if time is not None:
        if x.ndim != 2:
            raise InputError(f"time is for a trajectory, x of shape (N, 3); x has shape {x.shape}")
        time = checks.times("time", time, len(x))
    shape = x.shape[:-1]
    X, Xd, Xdd = (a.reshape(-1, 3) for a in (x, xd, xdd))
    out = evaluate(prepared(design)[1], X, Xd, Xdd, backend=backend)
    rows = out.rows
    regular = rows[_REGULAR]
    if shape == () and regular[0] == 1.0:  # one regular sample: views of the kernel's column
        return _single(rows[:, 0])
    if regular.all():  # every leg reaches, nothing is near singular, tau is finite: nothing to fix
        return _result(
            rows,
            shape,
            np.ascontiguousarray(rows[_LAM : _LAM + 3].T),
            np.ascontiguousarray(rows[_TAU : _TAU + 3].T),
            np.zeros(shape, dtype=bool),
            np.ones(shape, dtype=bool),
        )
    h2 = out.h2
    if h2.min(initial=0.0) < 0:
        n, leg = np.argwhere(h2 < 0)[0]
        raise unreachable_error(design, X[n], leg=int(leg) + 1, sample=None if x.ndim == 1 else int(n))
    lam, tau = out.lam.copy(), out.tau.copy()
    singular = np.abs(np.column_stack([out.sine, out.fivebar_sine])).min(axis=1) < SINGULAR_SINE
    ok = np.abs(out.type1_sine).min(axis=1) >= SINGULAR_SINE
    order = np.zeros(len(X), dtype=int)  # at a sample left infinite: 0 the condition fails, -1 higher order
    fix = np.nonzero(singular & ok)[0]
    given = 2  # the highest derivative of the motion used at a singular sample
    if len(fix) and xddd is None:  # without the jerk, order 0 first: where the condition fails tau is inf
        # whatever the jerk, where the value is resolved (near, not on, the singularity) it is final; the
        # jerk is estimated only for the rest
        first = singular_limit(design, np.stack([X[fix], Xd[fix], Xdd[fix]]), condition_tol=condition_tol)
        fails, done = first.resolved == 0, first.resolved == 1
        ok[fix[fails]] = False
        lam[fix[done]], tau[fix[done]] = first.lam[done], first.tau[done]
        fix = fix[~fails & ~done]
    if len(fix):
        if xddd is not None:
            higher = [xddd.reshape(-1, 3)[fix]]
        else:
            pending = np.zeros(len(X), dtype=bool)
            pending[fix] = True
            higher = [_estimated_jerk(Xdd, time, fix, pending, x.ndim)]
        if xdddd is not None:
            higher.append(xdddd.reshape(-1, 3)[fix])
        motion = np.stack([X[fix], Xd[fix], Xdd[fix], *higher])
        given = len(motion) - 1
        limit = singular_limit(design, motion, condition_tol=condition_tol)
        at_rest = ~np.any(
            motion[1:] != 0, axis=(0, 2)
        )  # every derivative given 0: w_p = 0, static (docstring)
        good = at_rest | (limit.resolved == 1)
        lam[fix] = np.where(at_rest[:, None], 0.0, limit.lam)
        tau[fix] = np.where(at_rest[:, None], 0.0, limit.tau)
        ok[fix[~good]] = False
        order[fix] = np.where(good, 0, np.minimum(limit.resolved, 0))
    overflow = ok & ~np.isfinite(tau).all(axis=-1)
    if overflow.any():
        n = int(np.argmax(overflow))
        where = "" if x.ndim == 1 else f" at sample {n}"
        raise InputError(
            f"the torques overflow{where}: xd = {X_str(Xd[n])}, xdd = {X_str(Xdd[n])} are too large "
            "for double precision"
        )
    if not ok.all():
        tau[~ok] = np.inf
        lam[~ok] = np.inf
        n = int(np.argmax(~ok))
        where = "" if x.ndim == 1 else f" at {int((~ok).sum())} sample(s), first at sample {n}"
        why = _why_infinite(out, n, singular[n], order[n], given, residuals_of(design, out))
        warnings.warn(SingularityWarning(f"tau is infinite{where}: {why}"), stacklevel=2)

    return _result(rows, shape, lam, tau, singular.reshape(shape), ok.reshape(shape))


def checked_motion(
    design: Design,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    xddd: ArrayLike | None = None,
    xdddd: ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The arguments of :func:`inverse_dynamics` and :func:`~.torque_only.torques` checked once:
    ``design`` a :class:`Design`; x, xd, xdd and the optional jerk and snap float arrays of one
    shape (..., 3), finite and at most :data:`~decoupled_rrr.checks.MAX_MAGNITUDE` in size (beyond,
    the model's squares overflow); the snap only with the jerk. Errors name the argument and the
    sample. Returns ``(x, xd, xdd, xddd, xdddd)`` (None where not given)."""
    checks.instance("design", design, Design)
    if xdddd is not None and xddd is None:
        raise InputError("xdddd (the snap) needs xddd (the jerk) as well")
    big = checks.MAX_MAGNITUDE
    if (  # one sample of float arrays, all within bounds (a controller's call): one test, about 1 us
        xddd is None
        and type(x) is type(xd) is type(xdd) is np.ndarray
        and x.shape == xd.shape == xdd.shape == (3,)
        and x.dtype == xd.dtype == xdd.dtype == np.float64
        and sum(map(abs, x.tolist() + xd.tolist() + xdd.tolist())) <= big
    ):
        return x, xd, xdd, None, None
    x = checks.samples("x", x, limit=big)
    xd = checks.samples("xd", xd, shape=x.shape, limit=big)
    xdd = checks.samples("xdd", xdd, shape=x.shape, limit=big)
    jerk, snap = (
        None if v is None else checks.samples(n, v, shape=x.shape, limit=big)
        for n, v in (("xddd", xddd), ("xdddd", xdddd))
    )
    return x, xd, xdd, jerk, snap


_ROW = {name: i for i, name in enumerate(source.Output._fields)}
_REGULAR, _LAM, _TAU = _ROW["regular"], _ROW["lam1"], _ROW["tau1"]


_TRIPLES = {
    "w_b": _ROW["wb1"],
    "w_p": _ROW["wp1"],
    "q": _ROW["q1"],
    "qd": _ROW["qd1"],
    "qdd": _ROW["qdd1"],
    "type1_sine": _ROW["type1_sine1"],
}
_SINGLES = {"residual": _ROW["wp3"], "sine": _ROW["sine"], "fivebar_sine": _ROW["fivebar_sine"]}


_FALSE, _TRUE = np.zeros((), dtype=bool), np.ones((), dtype=bool)
_FALSE.flags.writeable = _TRUE.flags.writeable = False
_COLUMN = (
    [(name, slice(i, i + 3)) for name, i in _TRIPLES.items()]
    + [(name, (i, ...)) for name, i in _SINGLES.items()]
    + [("tau", slice(_TAU, _TAU + 3)), ("lam", slice(_LAM, _LAM + 3))]
)


def _single(col) -> InverseDynamics:
    """The :class:`InverseDynamics` of one regular sample: views of its kernel column (N_OUT,); the
    flags are shared read-only 0-d arrays (not singular, crossable)."""
    out = object.__new__(InverseDynamics)
    d = out.__dict__
    for name, index in _COLUMN:
        d[name] = col[index]
    d["singular"], d["crossable"] = _FALSE, _TRUE
    return out


def _result(rows, shape, lam, tau, singular, crossable) -> InverseDynamics:
    """The :class:`InverseDynamics` of the kernel's rows (N_OUT, N), samples in ``shape``, with the
    given lam and tau (N, 3) and flags (``shape``). Views of the rows where the shape allows (one
    sample, or a 1-D batch): a single sample's answer is a few microseconds of bookkeeping."""
    if shape == ():
        col = rows[:, 0]
        f = {name: col[i : i + 3] for name, i in _TRIPLES.items()} | {
            name: col[i, ...] for name, i in _SINGLES.items()
        }
    elif len(shape) == 1:
        rt = rows.T
        f = {name: rt[:, i : i + 3] for name, i in _TRIPLES.items()} | {
            name: rows[i] for name, i in _SINGLES.items()
        }
    else:
        f = {name: rows[i : i + 3].T.reshape(shape + (3,)) for name, i in _TRIPLES.items()} | {
            name: rows[i].reshape(shape) for name, i in _SINGLES.items()
        }
    out = object.__new__(InverseDynamics)  # the frozen dataclass's fields, without its per-field __setattr__
    out.__dict__.update(
        f,
        tau=tau.reshape(shape + (3,)),
        lam=lam.reshape(shape + (3,)),
        singular=singular,
        crossable=crossable,
    )
    return out


def X_str(v) -> str:
    """A 3-vector as plain numbers for a message: [1, -2.5, 3e+200]."""
    return "[" + ", ".join(f"{float(c):.6g}" for c in v) + "]"


def _why_infinite(out, n: int, singular: bool, order: int = 0, given: int = 2, residuals=None) -> str:
    """Why sample n's torque is infinite, in words: the singularity, its kind and (``residuals``: leg
    3's and the five-bar's t_s^T w_p, :func:`.crossing.residuals_of`) its residual. ``order`` is -1
    where the limit needs more than the ``given`` derivatives of the motion (up to x^(given))."""
    for k in range(3):
        if abs(out.type1_sine[n, k]) < SINGULAR_SINE:
            return f"leg {k + 1} is at a Type 1 singularity (O{k + 1}, A{k + 1}, B{k + 1} aligned)"
    if not singular:
        return "the model is singular there"
    leg3, fivebar = (np.full(n + 1, np.nan),) * 2 if residuals is None else residuals
    kinds = [
        (
            Type2Kind.LEG3,
            "the platform is at leg 3's orientation singularity (C, B3, A3 aligned)",
            f"{leg3[n]:.6g} N m",
            out.sine[n],
        ),
        (
            Type2Kind.FIVE_BAR,
            "the five-bar is at its Type 2 singularity (A1, C, A2 aligned)",
            f"{fivebar[n]:.6g} N",
            out.fivebar_sine[n],
        ),
    ]
    at = [(kind, text, res) for kind, text, res, sine in kinds if abs(sine) < SINGULAR_SINE]
    where = " and ".join(text for _, text, _ in at)
    residual = ", ".join(f"t_s^T w_p = {res} ({kind.value})" for kind, _, res in at)
    if order < 0:
        return (
            f"{where}; det A vanishes there to a higher order in time than the motion's derivatives up to "
            f"x^({given}) resolve (a motion that stops on the singularity needs the snap, xdddd) ({residual})"
        )
    return (
        f"{where}, where the crossing condition t_s^T w_p = 0 (Eq. 5) or a higher-order one fails "
        f"({residual})"
    )


def _estimated_jerk(Xdd, time, fix, singular, ndim):
    """Platform jerk at the samples ``fix`` from the neighbouring accelerations (3-point, any spacing).

    For trajectories without jerk: the limit of tau at a singular sample needs d/dt of w_p,3, which
    needs the jerk. ``singular`` (N,) marks the samples that need such a limit (a neighbour must not
    be one). Raises :class:`SingularityError` when the sample times are missing or a sample has no
    such neighbour on each side; warns that the limit is estimated.
    """
    if not len(fix):
        return np.zeros((0, 3))
    if time is None or ndim != 2:
        raise SingularityError(
            f"sample {int(fix[0]) if ndim > 1 else 0} is exactly at a Type 2 singularity; the limit of "
            "tau there needs the platform jerk (xddd) or the sample times (time)"
        )
    t = np.asarray(time, dtype=float)
    out = np.empty((len(fix), 3))
    for i, n in enumerate(fix):
        if n == 0 or n + 1 >= len(t) or singular[n - 1] or singular[n + 1]:
            raise SingularityError(
                f"sample {n} is exactly singular and has no regular neighbours on both sides; "
                "give the platform jerk (xddd) for the exact limit"
            )
        h1, h2 = t[n] - t[n - 1], t[n + 1] - t[n]
        terms = np.array(
            [
                -h2 / (h1 * (h1 + h2)) * Xdd[n - 1],
                (h2 - h1) / (h1 * h2) * Xdd[n],
                h1 / (h2 * (h1 + h2)) * Xdd[n + 1],
            ]
        )
        jerk = terms.sum(axis=0)
        # a difference of equal accelerations (a rest between symmetric neighbours) is 0, not its rounding
        out[i] = np.where(np.abs(jerk) <= 4 * np.finfo(float).eps * np.abs(terms).sum(axis=0), 0.0, jerk)
    warnings.warn(
        SingularityWarning(
            f"{len(fix)} sample(s) lie exactly on a Type 2 singularity, first sample {int(fix[0])}, and "
            "no jerk is given: tau there uses a jerk estimated from the neighbouring accelerations (give "
            "the jerk for the exact limit)"
        ),
        stacklevel=3,
    )
    return out


class DynamicModel:
    """The inverse dynamics of one design with its constants prepared once (model/data split).

    ``model.torques(x, xd, xdd)`` on one sample runs the torque-only kernel
    (``kernels.source.torques_only``) in C (``kernels.codegen``; plain floats where the C kernels
    are not built), for a controller calling it once per tick (under a microsecond); a sample it
    does not call regular gets the answer of :func:`inverse_dynamics`. Batches go through
    :func:`inverse_dynamics` or :func:`~.torque_only.torques`.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> model = DynamicModel(PAPER_DESIGN)
    >>> tau = model.torques(PAPER_START_POSE, (0.0, 0.0, 1.0), (0.0, 0.0, 0.5))
    >>> r = inverse_dynamics(PAPER_DESIGN, PAPER_START_POSE, [0, 0, 1.0], [0, 0, 0.5])
    >>> bool(np.allclose(tau, r.tau, rtol=1e-13, atol=1e-15))
    True
    """

    def __init__(self, design: Design, *, backend: str | None = None):
        self.design = design
        self._k, self._a = prepared(design)
        self._c = compiled_backend(backend)
        if self._c is not None:
            self.torques = self._torques_c  # type: ignore[method-assign]  # one call less a sample

    def torques(
        self,
        x: Sequence[float] | np.ndarray,
        xd: Sequence[float] | np.ndarray,
        xdd: Sequence[float] | np.ndarray,
    ) -> tuple[float, float, float]:
        """tau (N m) at one sample; each argument a sequence of 3 floats."""
        try:
            t1, t2, t3, regular = backends.SCALAR.torques_only(
                self._k,
                float(x[0]),
                float(x[1]),
                float(x[2]),
                float(xd[0]),
                float(xd[1]),
                float(xd[2]),
                float(xdd[0]),
                float(xdd[1]),
                float(xdd[2]),
            )
        except ZeroDivisionError:  # plain floats: a leg exactly stretched or unreachable
            regular = False
        if not regular:  # unreachable, near a singularity or not finite: the batch path's answer (or error)
            return tuple(inverse_dynamics(self.design, x, xd, xdd).tau.tolist())
        return t1, t2, t3

    def _torques_c(
        self,
        x: Sequence[float] | np.ndarray,
        xd: Sequence[float] | np.ndarray,
        xdd: Sequence[float] | np.ndarray,
    ) -> tuple[float, float, float]:
        """:meth:`torques` in C: None from the kernel where the sample is not regular, or an argument
        is not three floats (then the batch path's answer, or its error)."""
        tau = self._c.torques_sample(self._a, x, xd, xdd)
        if tau is None:
            return tuple(inverse_dynamics(self.design, x, xd, xdd).tau.tolist())
        return tau
