"""Where a task path x(sigma) meets a robot's Type 2 singularities, and the crossing condition there.

:func:`path_crossings` finds every sigma where det Phi_p changes sign along the path (bracketing on a
grid, bisection to adjacent floats on the model); :func:`crossing_coefficients` gives, per crossing,
the exact quadratic form of the crossing residual t_s^T w = v_p^T Q_p = g + a sd^2 + c sdd in the
time law's speed sd and acceleration sdd (gravity in g), from which :mod:`decoupled_rrr.planning.robot_plans`
solves sdd.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, SingularityError, UnreachableError
from .robot_spec import TaskPath

__all__ = [
    "path_crossings",
    "residual_terms",
    "residual_at",
    "time_crossings",
    "illinois_roots",
    "crossing_coefficients",
    "assembly_modes",
    "signed_type2",
    "SEARCH_SAMPLES",
]

SEARCH_SAMPLES = 1001
"""Samples of sigma in [0, 1] on which the Type 2 crossings are bracketed (two crossings closer
than 1/1000 of the path would be missed)."""


# --- the path's singularities --------------------------------------------------------------------
def _model_at(robot, path: TaskPath, sigma):
    """(x (N, d), kinematics) at path parameters sigma (N,); unreachable raises naming sigma."""
    x = path.evaluate(sigma)[0]
    try:
        q = robot.model.inverse_geometry(x)
    except InputError as exc:
        raise UnreachableError(
            f"the task path leaves the workspace of robot {robot.name!r}: {exc}", leg=0, sample=None
        ) from None
    if not np.all(np.isfinite(q)):
        k = int(np.argmax(~np.isfinite(q).all(-1)))
        raise UnreachableError(
            f"the task path leaves the workspace of robot {robot.name!r} at sigma = {sigma[k]:.6g}, "
            f"x = {np.round(x[k], 6).tolist()}",
            leg=0,
            sample=k,
        )
    return x, robot.model.kinematics(q)


def _det_p(robot, path: TaskPath, sigma) -> np.ndarray:
    """det Phi_p (N,) along the path: changes sign at each Type 2 crossing."""
    from ..robots.model import det

    _, kin = _model_at(robot, path, np.asarray(sigma, dtype=float))
    return det(kin.Phi_q[:, :, robot.model.tree.passive])


def path_crossings(robot, path: TaskPath, *, samples: int = SEARCH_SAMPLES) -> np.ndarray:
    """sigma at every Type 2 crossing of the path (det Phi_p changes sign), sorted, shape (k,).

    Sign changes on ``samples`` values of sigma are refined by the Illinois method (regula falsi
    that halves a stalled end's value; superlinear, always bracketed), all brackets at once, until
    the estimate moves by less than 4 units in its last place. A path that starts,
    ends or rests (a polyline vertex) on a Type 2 singularity, or meets a Type 1 one, is refused.
    """
    from ..robots.model import SINGULAR_RATIO, hadamard_ratio

    grid = np.union1d(np.linspace(0.0, 1.0, samples), path.vertices())
    x, kin = _model_at(robot, path, grid)
    r1 = hadamard_ratio(kin.K)
    if np.any(r1 < 1e3 * SINGULAR_RATIO):
        k = int(np.argmin(r1))
        raise SingularityError(
            f"the task path meets a Type 1 singularity of robot {robot.name!r} near sigma = {grid[k]:.6g}, "
            f"x = {np.round(x[k], 6).tolist()}"
        )
    from ..robots.model import det

    D = det(kin.Phi_q[:, :, robot.model.tree.passive])
    r2 = hadamard_ratio(kin.Phi_q[:, :, robot.model.tree.passive])
    rests = np.isin(grid, np.concatenate([[0.0, 1.0], path.vertices()]))
    if np.any(rests & (r2 < 1e-6)):
        k = int(np.argmax(rests & (r2 < 1e-6)))
        raise SingularityError(
            f"the task path rests on a Type 2 singularity of robot {robot.name!r} at sigma = {grid[k]:.6g}, "
            f"x = {np.round(x[k], 6).tolist()}: start, end and polyline vertices must be off it"
        )
    change = np.nonzero(D[:-1] * D[1:] < 0)[0]  # det Phi_p changes sign between change and change + 1
    if not len(change):
        return np.zeros(0)
    sig = illinois_roots(
        lambda v: _det_p(robot, path, v), grid[change], grid[change + 1], D[change], D[change + 1]
    )
    near_rest = np.min(np.abs(sig[:, None] - path.vertices()[None, :]), axis=1, initial=np.inf) < 1e-9
    if near_rest.any():
        raise SingularityError(
            f"the task path crosses a Type 2 singularity of robot {robot.name!r} at a polyline vertex "
            f"(sigma = {sig[np.argmax(near_rest)]:.6g}), where it rests: move the vertex off the curve"
        )
    return sig


def time_crossings(robot, pose, t_grid) -> np.ndarray:
    """The instants (s) at which a motion's det Phi_p changes sign, shape (k,): bracketed on
    ``t_grid`` (M,) and refined as :func:`path_crossings` does; ``pose(t)`` gives x (N, d) at times
    t (N,). For a task whose coordinates follow separate time laws (:mod:`.robot_two_laws`)."""
    from ..robots.model import det

    def D(t):
        x = pose(np.asarray(t, dtype=float))
        kin = robot.model.kinematics(robot.model.inverse_geometry(x))
        return det(kin.Phi_q[:, :, robot.model.tree.passive])

    t_grid = np.asarray(t_grid, dtype=float)
    d = D(t_grid)
    change = np.nonzero(d[:-1] * d[1:] < 0)[0]
    if not len(change):
        return np.zeros(0)
    return illinois_roots(D, t_grid[change], t_grid[change + 1], d[change], d[change + 1])


def illinois_roots(f, a, b, fa, fb, *, iterations: int = 60) -> np.ndarray:
    """Roots of f (a function of arrays (k,) -> (k,)) in the brackets [a, b] (fa fb < 0), shape (k,)."""
    a, b, fa, fb = (np.array(v, dtype=float) for v in (a, b, fa, fb))
    side = np.zeros(len(a), dtype=int)
    c = 0.5 * (a + b)
    active = np.ones(len(a), dtype=bool)
    for _ in range(iterations):
        if not active.any():
            break
        i = np.nonzero(active)[0]
        new = (a[i] * fb[i] - b[i] * fa[i]) / (fb[i] - fa[i])
        inside = (new > np.minimum(a[i], b[i])) & (new < np.maximum(a[i], b[i]))
        new = np.where(inside, new, 0.5 * (a[i] + b[i]))
        fc = f(new)
        done = (np.abs(new - c[i]) <= 4 * np.spacing(np.abs(new))) | (fc == 0)
        c[i] = new
        same_b = np.sign(fc) == np.sign(fb[i])
        # the end that stays for a second time in a row has its value halved (Illinois)
        fa[i] = np.where(same_b & (side[i] == -1), 0.5 * fa[i], fa[i])
        fb[i] = np.where(~same_b & (side[i] == 1), 0.5 * fb[i], fb[i])
        b[i], fb[i] = np.where(same_b, new, b[i]), np.where(same_b, fc, fb[i])
        a[i], fa[i] = np.where(~same_b, new, a[i]), np.where(~same_b, fc, fa[i])
        side[i] = np.where(same_b, -1, 1)
        active[i[done]] = False
    return c


def residual_terms(robot, path: TaskPath, sigma, sd, sdd):
    """(r, scale, t_s, loops) of the crossing condition at path parameters sigma with speed sd and
    acceleration sdd (each (k,)): r = v_p^T Q_p (N m), scale = |Q| (every joint's generalised
    force: the size r is compared with), t_s (k, d), loops (k, L)."""
    X = path.evaluate(sigma)
    _, kin = _model_at(robot, path, sigma)
    xd = X[1] * sd[:, None]
    xdd = X[2] * (sd**2)[:, None] + X[1] * sdd[:, None]
    return _residual(robot, kin, xd, xdd)


def residual_at(robot, x, xd, xdd):
    """(r, scale, t_s, loops) of the crossing condition (as :func:`residual_terms`) at task states
    x, xd, xdd (k, d) each (m, rad and their rates)."""
    m = robot.model
    return _residual(robot, m.kinematics(m.inverse_geometry(np.asarray(x, dtype=float))), xd, xdd)


def _residual(robot, kin, xd, xdd):
    m = robot.model
    lu = m.factor(kin)
    qd = m.joint_rates(kin, xd, lu)
    qdd = m.joint_accelerations(kin, qd, xdd, lu)
    Q = m.generalized_forces(kin, qd, qdd)
    _, v_p, t_s, loops = m.type2(kin)
    return np.einsum("ni,ni->n", v_p, Q[:, m.tree.passive]), np.linalg.norm(Q, axis=-1), t_s, loops


def crossing_coefficients(robot, path: TaskPath, sigma) -> np.ndarray:
    """(g, a, c) per crossing, shape (3, k): the residual t_s^T w = g + a sd^2 + c sdd at sigma_k.

    Exact (up to rounding): Q is affine in qdd and quadratic in qd, qd is linear in sd and qdd affine
    in sdd and quadratic in sd. A crossing whose c vanishes (the acceleration along the path does not
    move the residual) is refused naming it.
    """
    sigma = np.asarray(sigma, dtype=float)
    k = len(sigma)
    z, one = np.zeros(k), np.ones(k)
    r, sc, *_ = residual_terms(
        robot, path, np.tile(sigma, 3), np.concatenate([z, z, one]), np.concatenate([z, one, z])
    )
    (r00, r01, r10), (s00, s01, s10) = r.reshape(3, k), sc.reshape(3, k)
    g, c, a = r00, r01 - r00, r10 - r00
    small = np.abs(c) <= 1e-12 * np.maximum(np.maximum(s00, s01), s10)
    if small.any():
        j = int(np.argmax(small))
        x = path.evaluate(sigma[j])[0][0]
        raise SingularityError(
            f"crossing {j + 1} of {k} (sigma = {sigma[j]:.6g}, x = {np.round(x, 6).tolist()}): the crossing "
            "condition t_s^T w = 0 does not depend on the acceleration along the path there "
            f"(coefficient {c[j]:.3g}), so no time law can impose it: move the path"
        )
    return np.stack([g, a, c])


def assembly_modes(robot, x) -> list[str]:
    """The robot file's assembly mode at task poses x (N, d) (in the default working mode): the name
    of the mode whose sign pattern the configuration has, else the pattern itself (``"q31+ B2- B3+"``,
    the signs of sin at the joints the modes name); "" for a file without assembly modes."""
    modes = robot.description.assembly_modes
    if not modes:
        return [""] * len(x)
    m = robot.model
    joints = list(dict.fromkeys(j for mode in modes for j, _ in mode.signs))
    signs = np.sign(m.mode_sines(m.inverse_geometry(np.asarray(x, dtype=float)), joints))
    out = []
    for row in signs:
        have = dict(zip(joints, row, strict=True))
        name = next((md.name for md in modes if all(have[j] == sg for j, sg in md.signs)), None)
        out.append(name or " ".join(f"{j}{'+' if have[j] > 0 else '-'}" for j in joints))
    return out


def signed_type2(robot, x) -> np.ndarray:
    """det Phi_p over the product of its columns' norms (signed; 0 on a Type 2 singularity), (N,):
    the Type 2 indicator (:func:`~decoupled_rrr.robots.model.hadamard_ratio`) with det's sign."""
    from ..robots.model import det, hadamard_ratio

    m = robot.model
    kin = m.kinematics(m.inverse_geometry(x))
    Pp = kin.Phi_q[:, :, m.tree.passive]
    d = det(Pp)
    return np.sign(d) * hadamard_ratio(Pp, d)
