"""Where a robot under gravity can hold itself: the static-torque map and the Type 2 curve on it.

At rest (xd = xdd = 0) the general model's efforts are the gravity load alone (friction is zero at
zero speed): tau = Q_a - Phi_a^T lam with Q = -g(q) and Phi_p^T lam = Q_p (Eqs. 3-4 of the paper,
any robot: :mod:`decoupled_rrr.robots.model`). :func:`static_torque_map` evaluates max_i |tau_i|
over a grid of the task point in the default working mode; :func:`draw_static_torque` shades where
it is within each limit and draws the forward (Type 2) singularity curve, the zero contour of the
signed Hadamard ratio of Phi_p, on which the static torque has a pole unless gravity is reciprocal
to t_s. ``docs/make_figures.py`` draws the Scherbot's (``docs/robots.md``).

Examples
--------
>>> import numpy as np
>>> from decoupled_rrr.robots import load_robot
>>> robot = load_robot("examples/robots/scherbot.toml")  # doctest: +SKIP
>>> m = static_torque_map(robot, np.linspace(0.0, 0.12, 7), np.linspace(0.02, 0.12, 6))  # doctest: +SKIP
>>> m.tau_max.shape  # doctest: +SKIP
(6, 7)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SingularityWarning
from ..robots.model import hadamard_ratio

__all__ = ["StaticTorqueMap", "static_torque_map", "draw_static_torque"]


@dataclass(frozen=True)
class StaticTorqueMap:
    """The static torque of a 2-DOF robot's task point over a grid.

    Attributes
    ----------
    x, y : ndarray, shapes (nx,), (ny,)
        The grid of the task point, m.
    tau_max : ndarray, shape (ny, nx)
        max_i |tau_i| at rest (N m, or N for a prismatic actuator); NaN out of reach.
    type2 : ndarray, shape (ny, nx)
        The signed Hadamard ratio of Phi_p, det(Phi_p) / prod of its columns' norms (0 on the
        forward singularity, its sign the side); NaN out of reach.
    limit : float
        The robot's effort limit (the smallest of its actuators'), N m; inf if none is given.
    working : str
        The working mode.
    """

    x: np.ndarray
    y: np.ndarray
    tau_max: np.ndarray
    type2: np.ndarray
    limit: float
    working: str


def static_torque_map(robot, x, y, *, working: str | None = None) -> StaticTorqueMap:
    """Static torque max_i |tau_i| (N m) and the signed Type 2 ratio over the grid x (nx,) by y (ny,)
    (m) of a 2-DOF robot's task point, in a working mode (default the file's).

    Raises
    ------
    InputError
        The robot has a third task coordinate (phi): the map is of the point alone.
    """
    if robot.dof != 2:
        raise InputError(f"{robot.description.where()}: a static-torque map is of a 2-DOF robot's point")
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    P = np.stack(np.meshgrid(x, y), axis=-1).reshape(-1, 2)
    tau = np.full((len(P), 2), np.nan)
    ratio = np.full(len(P), np.nan)
    model = robot.model
    mode = robot.description.mode("working", working)
    name = mode.name if mode is not None else ""
    reach = _reachable(model, P, working)
    if reach.any():
        R = P[reach]
        kin = model.kinematics(model.inverse_geometry(R, working=working))
        Pp = kin.Phi_q[:, :, model.tree.passive]
        ratio[reach] = np.sign(np.linalg.det(Pp)) * hadamard_ratio(Pp)
        zero = np.zeros_like(R)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularityWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            tau[reach] = robot.inverse_dynamics(R, zero, zero, working=working).tau
    limit = min(j.effort_limit for j in robot.description.actuated)
    shape = (len(y), len(x))
    return StaticTorqueMap(x, y, np.abs(tau).max(-1).reshape(shape), ratio.reshape(shape), limit, name)


def _reachable(model, P, working, chunk: int = 256) -> np.ndarray:
    """(N,) bool: the IGM assembles the robot at P in the mode. A chunk of the grid at once; a chunk
    with a point out of reach (the IGM raises for the batch) point by point."""
    reach = np.zeros(len(P), dtype=bool)
    for start in range(0, len(P), chunk):
        part = slice(start, start + chunk)
        try:
            model.inverse_geometry(P[part], working=working)
            reach[part] = True
            continue
        except InputError:
            pass
        for k in range(start, min(start + chunk, len(P))):
            try:
                model.inverse_geometry(P[k : k + 1], working=working)
                reach[k] = True
            except InputError:
                pass
    return reach


def draw_static_torque(ax, m: StaticTorqueMap, *, limits=None, base_points=()) -> None:
    """Shade where the static torque is within each limit (N m; default the robot's), grey where it is
    reachable but beyond, and draw the Type 2 curve (dashed) and the base points."""
    limits = sorted(limits if limits is not None else [m.limit])
    reach = np.isfinite(m.type2)
    X, Y = np.meshgrid(m.x, m.y)
    ax.contourf(X, Y, np.where(reach, 0.0, np.nan), levels=[-1, 1], colors=["0.88"])
    shades = ["#2b7bba", "#9ecae1", "#deebf7"]
    for lim, colour in zip(reversed(limits), reversed(shades[: len(limits)]), strict=True):
        within = np.where(reach & (m.tau_max <= lim), 1.0, np.nan)
        ax.contourf(X, Y, within, levels=[0, 2], colors=[colour])
        ax.plot([], [], "s", color=colour, label=f"static |tau| <= {lim:g} N m")
    curve = ax.contour(X, Y, m.type2, levels=[0.0], colors="crimson", linestyles="--", linewidths=1.2)
    curve.set_gid("type2 curve")
    ax.plot([], [], "--", color="crimson", label="forward (Type 2) singularity")
    for name, (px, py) in base_points:
        ax.plot(px, py, "ko", ms=4)
        ax.annotate(name, (px, py), textcoords="offset points", xytext=(3, 3), fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x of P (m)")
    ax.set_ylabel("y of P (m)")
