"""The crossing condition of a Type 2 singularity (Eqs. 5-6), for both kinds: t_s from ker A.

A = [[u1x, u1y, 0], [u2x, u2y, 0], [u3x, u3y, a33]] (``kinematics``) has det A = a33 det5 with
a33 = R cross(e, u3) and det5 = cross(u1, u2), so it is singular in two ways:

* **leg 3** (the orientation singularity, C, B3, A3 aligned): a33 = 0 and ker A is spanned by
  t_s = [0, 0, 1] (the third column of adj A, divided by det5);
* **five-bar** (A1, C, A2 aligned): det5 = 0 and ker A is spanned by t_s = (n, -u3.n / a33), with
  n = e_z x u1 / L21 the unit normal to u1 (the second column of adj A, divided by a33 L21).

Both vectors are defined at every pose (not only on the singularity) by these closed forms, and
they are smooth in the pose: n turns with u1 = C - A1, which is continuous along any motion in a
fixed working mode, so the sign of t_s is followed continuously along a motion by construction
(no flip to track). On the singularity A t_s = 0; near it, A t_s = det(A) v with v a unit axis
(the adjugate's identity A adj A = det A I). Multiplying A^T lam = w_p by t_s::

    (A t_s)^T lam = t_s^T w_p          (Eq. 5)

so a finite lam at the singular instant needs t_s^T w_p = 0 there (:func:`type2_residual`), and
the exact identities lam_3 = w_p,3 / a33 (leg 3) and lam_2 = L21 t_s^T w_p / det5 (five-bar) give
the higher-order conditions: where the vanishing factor has a zero of order k in time, the first
k - 1 time derivatives of t_s^T w_p must vanish as well (Briot, Pagis, Bouton, Martinet, Multibody
Syst. Dyn. 2016). :func:`singular_limit` takes that limit with truncated Taylor series (``kernels.jets``).
"""

from __future__ import annotations

import enum
from collections import namedtuple
from typing import TYPE_CHECKING

import numpy as np

from ..design import Design
from ..errors import InputError, SingularityError
from ..geometry import unreachable_error
from ..kernels import jets
from ..singularities import SINGULAR_SINE
from .kernel import check_samples, constants, evaluate, prepared

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "Type2Kind",
    "kernel_vector",
    "type2_kind",
    "type2_residual",
    "type2_acceleration",
    "crossing_residual",
    "crossing_acceleration",
    "fivebar_kernel",
    "singular_lam3",
    "Limit",
    "singular_limit",
    "motion_scale",
    "Type2Derivatives",
    "type2_derivatives",
    "residuals_of",
]


class Type2Kind(str, enum.Enum):
    """The two Type 2 singularities of the robot (the strings are those of a plan's summary)."""

    LEG3 = "leg 3"
    FIVE_BAR = "five-bar"


def fivebar_kernel(L21, ux1, uy1, ux3, uy3, a33):
    """The five-bar's t_s = (n, -u3.n / a33), n = e_z x u1 / L21, from A's entries (arithmetic only).

    Works on floats, arrays and the truncated series of ``kernels.jets`` alike (one formula for the
    vector and its time derivatives). Returns the three components (n_x, n_y, t_phi): n is unit
    (|u1| = L21), t_phi in rad/m.
    """
    nx, ny = -uy1 / L21, ux1 / L21
    return nx, ny, -(ux3 * nx + uy3 * ny) / a33


def _outputs(design: Design, x, xd=None, xdd=None):
    """The kernel at samples x (and xd, xdd; zeros if None), flattened to (N, 3); raises on bad input."""
    x = check_samples("x", x)
    xd = np.zeros_like(x) if xd is None else check_samples("xd", xd, x.shape)
    xdd = np.zeros_like(x) if xdd is None else check_samples("xdd", xdd, x.shape)
    X = x.reshape(-1, 3)
    out = evaluate(prepared(design)[1], X, xd.reshape(-1, 3), xdd.reshape(-1, 3), backend="numpy")
    h2 = out.h2
    if h2.min(initial=0.0) < 0:
        n, leg = np.argwhere(h2 < 0)[0]
        raise unreachable_error(design, X[n], leg=int(leg) + 1, sample=None if x.ndim == 1 else int(n))
    return x.shape[:-1], out


def _is_fivebar(out, kind) -> np.ndarray:
    """Per sample: True where t_s is the five-bar's (``kind``, or the nearer singularity if None)."""
    if kind is None:
        return np.abs(out.fivebar_sine) < np.abs(out.sine)
    return np.full(out.sine.shape, Type2Kind(kind) is Type2Kind.FIVE_BAR)


def _kernel(design: Design, out, kind) -> np.ndarray:
    """t_s (N, 3) from the kernel outputs (see :func:`kernel_vector`)."""
    ux, uy = out.ux, out.uy
    a33 = out.a33
    both = np.abs(out.sine) < SINGULAR_SINE  # at a33 = 0 the five-bar's t_phi is 0 (ker A is a plane)
    with np.errstate(divide="ignore", invalid="ignore"):
        nx, ny, tp = fivebar_kernel(
            design.L2[0], ux[:, 0], uy[:, 0], ux[:, 2], uy[:, 2], np.where(both, 1.0, a33)
        )
    five = np.stack([nx, ny, np.where(both, 0.0, tp)], -1)
    return np.where(_is_fivebar(out, kind)[:, None], five, [0.0, 0.0, 1.0])


def kernel_vector(design: Design, x: ArrayLike, *, kind: Type2Kind | str | None = None) -> np.ndarray:
    """t_s spanning ker A at the nearest Type 2 singularity (Eq. 5), at poses x.

    Parameters
    ----------
    design : Design
    x : array_like, shape (..., 3)
        Poses [x, y, phi] (m, m, rad).
    kind : Type2Kind or {"leg 3", "five-bar"}, optional
        Which singularity's vector; None takes, per sample, the nearer one (the smaller of the
        alignment sines |sin(C B3, A3 B3)| and |sin(A1 C, A2 C)|; see :func:`type2_kind`).

    Returns
    -------
    ndarray, shape (..., 3)
        A twist direction [xd, yd, phid]. Leg 3: exactly [0, 0, 1] (dimensionless: its phi part
        is 1). Five-bar: (n_x, n_y, -u3.n / a33) with n = e_z x u1 / L21 the unit normal to
        u1 = C - A1, so its C part is unit (dimensionless) and its phi part is in rad/m; its sign
        follows u1, hence is continuous along a motion. At a pose on both singularities at once
        (a33 = 0 too) ker A is a plane and the five-bar's vector is (n, 0).

    Both are the columns of adj A (scaled), so A t_s = det(A) v with v an axis: zero on the
    singularity, small near it.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> from decoupled_rrr.kinematics import kinematic_matrices
    >>> x = [0.05, 0.2, 1.0]
    >>> t_s = kernel_vector(PAPER_DESIGN, x, kind="five-bar")
    >>> A, _ = kinematic_matrices(PAPER_DESIGN, x)
    >>> bool(abs((A @ t_s)[2]) < 1e-15 and abs(np.hypot(*t_s[:2]) - 1) < 1e-12)
    True
    """
    shape, out = _outputs(design, x)
    return _kernel(design, out, kind).reshape(shape + (3,))


def type2_kind(design: Design, x: ArrayLike) -> np.ndarray:
    """The nearer Type 2 singularity at poses x (..., 3): an array (...) of ``"leg 3"`` / ``"five-bar"``."""
    shape, out = _outputs(design, x)
    return np.where(_is_fivebar(out, None), Type2Kind.FIVE_BAR.value, Type2Kind.LEG3.value).reshape(shape)


def type2_residual(
    design: Design, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike, *, kind: Type2Kind | str | None = None
) -> np.ndarray:
    """The crossing condition's residual t_s^T w_p (Eq. 5) with t_s of :func:`kernel_vector`.

    Parameters
    ----------
    x, xd, xdd : array_like, shape (..., 3)
        Pose, twist and its derivative (m, rad; per s, per s^2).
    kind : as in :func:`kernel_vector`.

    Returns
    -------
    ndarray, shape (...)
        N m for leg 3 (it is w_p,3, Eq. 6 with the moving-C term I_r4 (a_C . e_perp)); N for the
        five-bar (n . (w_p,1, w_p,2) - (u3.n / a33) w_p,3).

    w_p is affine in the acceleration xdd at any pose (Eq. 4) and t_s depends on the pose only, so
    the residual is affine in xdd: two evaluations give the acceleration along a direction that
    zeroes it (:func:`type2_acceleration`).

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> x = [-0.1, 0.45, 1.0]
    >>> bool(type2_residual(PAPER_DESIGN, x, [0, 0, 1.0], [0, 0, 2.0], kind="leg 3")
    ...      == crossing_residual(PAPER_DESIGN, x, [0, 0, 1.0], [0, 0, 2.0]))
    True
    """
    shape, out = _outputs(design, x, xd, xdd)
    return np.einsum("ni,ni->n", _kernel(design, out, kind), out.wp).reshape(shape)


def type2_acceleration(
    design: Design,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    direction: ArrayLike,
    *,
    kind: Type2Kind | str | None = None,
) -> np.ndarray:
    """The s that makes t_s^T w_p = 0 for the acceleration xdd + s direction (affine solve, Eq. 5).

    ``x, xd, xdd, direction`` have shape (..., 3) (``direction`` broadcasts: [0, 0, 1] for phidd, a
    unit tangent of C's path for the five-bar); returns s, shape (...), in the units of xdd per unit
    of ``direction``. Raises :class:`SingularityError` where the residual does not depend on s.
    """
    xdd = check_samples("xdd", xdd)
    step = np.broadcast_to(check_samples("direction", direction), xdd.shape)
    r0 = type2_residual(design, x, xd, xdd, kind=kind)
    slope = type2_residual(design, x, xd, xdd + step, kind=kind) - r0
    flat = np.atleast_1d(np.abs(slope)).ravel()
    if flat.size and flat.min() == 0.0:
        n = int(np.argmin(flat))
        along = step.reshape(-1, 3)[n]
        raise SingularityError(
            f"the crossing residual does not depend on the acceleration along {along}"
            f" at sample {n}: no acceleration along it meets t_s^T w_p = 0"
        )
    return -r0 / slope


def singular_lam3(design: Design, X: ArrayLike, Xd: ArrayLike, Xdd: ArrayLike, Xddd: ArrayLike) -> np.ndarray:
    """lam_3 at samples on leg 3's singularity, where w_p,3 = a33 = 0 (l'Hopital: (d w_p,3/dt) / (d a33/dt)).

    X, Xd, Xdd, Xddd have shape (N, 3); returns shape (N,). The third multiplier of
    :func:`singular_limit` (a platform at rest carries no load: 0); inf where the limit is not
    resolved by the jerk (a motion that stops on the singularity: give the snap to that function).
    """
    motion = np.stack([np.asarray(v, dtype=float) for v in (X, Xd, Xdd, Xddd)])
    at_rest = ~np.any(motion[1:] != 0, axis=(0, 2))
    limit = singular_limit(design, motion)
    return np.where(at_rest, 0.0, np.where(limit.resolved == 1, limit.lam[:, 2], np.inf))


def residuals_of(design: Design, out) -> tuple[np.ndarray, np.ndarray]:
    """(leg 3's, the five-bar's) t_s^T w_p, each (N,), from kernel outputs (``kernel.evaluate``)."""
    return out.wp3, np.einsum("ni,ni->n", _kernel(design, out, Type2Kind.FIVE_BAR), out.wp)


Limit = namedtuple("Limit", ["lam", "tau", "resolved"])
"""The finite limit at singular instants (:func:`singular_limit`): lam, tau (N, 3); ``resolved`` (N,)
is 1 where it is finite, 0 where the crossing condition fails (a pole: lam and tau inf), -1 where
the singularity is of higher order than the derivatives given allow (lam and tau NaN)."""


def singular_limit(design: Design, derivatives: ArrayLike, *, condition_tol: float = jets.NUM_TOL) -> Limit:
    """lam and tau (Eq. 3) at samples on a Type 2 singularity of either kind, as limits in time.

    ``derivatives`` has shape (K + 1, N, 3): the pose x and its first K time derivatives (xd, xdd,
    xddd, ...) at each sample. The model (``kernels.source.model``) runs on truncated Taylor series
    x(t0 + h) = sum_j x^(j) h^j / j! (``kernels.jets``), h in units of the sample's own time scale
    (:func:`motion_scale`): where the vanishing factor of det A (a33 for leg 3, det5 for the
    five-bar) has a zero of order k in time, lam = num / den is the ratio of the first non-vanishing
    coefficients, which is finite if the first k coefficients of the numerator vanish, i.e. t_s^T w_p
    and its first k - 1 time derivatives (Briot et al. 2016). The numerator then needs the motion up
    to x^(k+2): K >= k + 2 (the jerk for a crossing at non-zero speed, also the snap for a motion
    that stops on the singularity). A coefficient vanishes below ``kernels.jets.DEN_TOL`` (den) or
    ``condition_tol`` (num) times the largest magnitude of its series' coefficients at that time
    scale. Each sample is its own: its order, its shortened series. A sample near the singularity but
    not on it (the factor's zero a little away, e.g. close to a stop on it) gets the regular value
    num / den there (``kernels.jets.NEAR_RATIO``).
    """
    with jets.tolerances(jets.DEN_TOL, condition_tol):
        out, _ = _model_on_jets(design, derivatives)
    lam = np.stack([out.lam1.value, out.lam2.value, out.lam3.value], -1)
    tau = np.stack([out.tau1.value, out.tau2.value, out.tau3.value], -1)
    both = np.concatenate([lam, tau], -1)  # a pole gives inf (and inf - inf NaN downstream of it)
    resolved = np.where(np.isinf(both).any(-1), 0, np.where(np.isnan(both).any(-1), -1, 1))
    return Limit(lam, tau, resolved)


def motion_scale(design: Design, derivatives) -> np.ndarray:
    """The motion's own time scale T (s) at each sample: the shortest time in which one term
    x^(j) T^j / j! of its Taylor series alone moves C by R or turns phi by 1 rad, rounded to a power
    of 2 (scaling by it is exact); 1 at a sample at rest. ``derivatives`` (K + 1, N, 3) as in
    :func:`singular_limit`; returns shape (N,).

    On this scale the series' coefficients of every order are comparable, so one that is negligible
    beside the others (a speed of 1e-45 m/s where the snap is 1 m/s^4) vanishes (``kernels.jets``).
    """
    return jets.time_scale(design.R, _checked(derivatives))


def _checked(derivatives) -> np.ndarray:
    """The motion's derivatives as a float array (K + 1, N, 3), K >= 2, finite; else InputError."""
    d = np.asarray(derivatives, dtype=float)
    if d.ndim != 3 or d.shape[0] < 3 or d.shape[2] != 3:
        raise InputError(f"the motion's derivatives must have shape (K + 1, N, 3) with K >= 2, got {d.shape}")
    if not np.isfinite(d).all():
        j, n, i = np.argwhere(~np.isfinite(d))[0]
        raise InputError(f"derivative {j} of the motion is not finite at sample {n}, component {i}")
    return d


def _model_on_jets(design: Design, derivatives):
    """``kernels.source.model`` on the series of the motion ``derivatives`` (K + 1, N, 3), in units of
    each sample's time scale; returns (the Output of jets, the scale T (N,))."""
    d = _checked(derivatives)
    T = motion_scale(design, d)
    x, xd, xdd = jets.taylor(d, T), jets.taylor(d[1:], T), jets.taylor(d[2:], T)
    part = lambda j, i: jets.Jet(j.c[..., i], j.m[..., i])  # noqa: E731  (component i of a jet of (N, 3))
    with np.errstate(all="ignore"):
        out = jets.source_on_jets().model(
            constants(design), *[part(j, i) for j in (x, xd, xdd) for i in range(3)]
        )
    return out, T


Type2Derivatives = namedtuple("Type2Derivatives", ["t_s", "residual"])
"""Time derivatives along a motion (:func:`type2_derivatives`): t_s (K + 1, N, 3) and t_s^T w_p (K - 1, N)."""


def type2_derivatives(
    design: Design, derivatives: ArrayLike, *, kind: Type2Kind | str | None = None
) -> Type2Derivatives:
    """t_s (:func:`kernel_vector`) and t_s^T w_p (:func:`type2_residual`) with their time derivatives.

    ``derivatives`` has shape (K + 1, N, 3): the pose and its first K time derivatives (xd, xdd,
    xddd, ...) at each of N samples. Returns ``t_s`` (K + 1, N, 3): t_s and d^j t_s / dt^j, and
    ``residual`` (K - 1, N): t_s^T w_p and its first K - 2 time derivatives (w_p needs xdd, so the
    j-th derivative needs x^(j+2); units of the residual per s^j). The higher-order conditions of a
    singularity where det A vanishes to order k are residual[j] = 0 for j < k. At a singular pose
    residual[j] is affine in x^(j+2): two evaluations give the jerk (j = 1) that meets it.
    """
    out, T = _model_on_jets(design, derivatives)
    X, Xd, Xdd = np.asarray(derivatives, dtype=float)[:3]
    fivebar = _is_fivebar(evaluate(prepared(design)[1], X, Xd, Xdd, backend="numpy"), kind)
    with np.errstate(divide="ignore", invalid="ignore"):  # the five-bar's t_phi is inf where a33 = 0
        nx, ny, tp = fivebar_kernel(design.L2[0], out.ux1, out.uy1, out.ux3, out.uy3, out.a33)
        f = fivebar[None]
        one = np.zeros((len(nx), 1))
        one[0] = 1.0  # leg 3's t_phi = 1 as a series
        t_s = np.stack([np.where(f, nx.c, 0.0), np.where(f, ny.c, 0.0), np.where(f, tp.c, one)], -1)
        res = np.where(f, (nx * out.wp1 + ny * out.wp2 + tp * out.wp3).c, out.wp3.c)
    return Type2Derivatives(jets.derivatives(jets.Jet(t_s), T[:, None]), jets.derivatives(jets.Jet(res), T))


def crossing_residual(design: Design, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike) -> np.ndarray:
    """t_s^T w_p with t_s = [0, 0, 1] (Eq. 5; Eq. 6 with the moving-C term I_r4 (a_C . e_perp)).

    Leg 3's case of :func:`type2_residual`. Shapes (..., 3) in, (...) out, N m.
    """
    return type2_residual(design, x, xd, xdd, kind=Type2Kind.LEG3)


def crossing_acceleration(design: Design, x: ArrayLike, xd: ArrayLike, xdd: ArrayLike) -> np.ndarray:
    """phidd that makes t_s^T w_p = 0 at a singular pose, for the given xd and C's acceleration.

    Leg 3's case of :func:`type2_acceleration` along [0, 0, 1]: at an orientation singularity
    qdd_3 does not depend on phidd (u3 is parallel to e), so w_p,3 is affine in phidd with slope
    I_rp. The phidd component of ``xdd`` is ignored. Shapes (..., 3) in, (...) out, rad/s^2.

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN
    >>> from decoupled_rrr.singularities import orientation_singularities
    >>> phi_s = orientation_singularities(PAPER_DESIGN, (-0.1, 0.45)).phi[0]
    >>> x = [-0.1, 0.45, phi_s]
    >>> a = crossing_acceleration(PAPER_DESIGN, x, [0, 0, 1.0], [0, 0, 0])
    >>> bool(abs(crossing_residual(PAPER_DESIGN, x, [0, 0, 1.0], [0, 0, float(a)])) < 1e-12)
    True
    """
    xdd0 = np.array(xdd, dtype=float)
    xdd0[..., 2] = 0.0
    return type2_acceleration(design, x, xd, xdd0, [0.0, 0.0, 1.0], kind=Type2Kind.LEG3)
