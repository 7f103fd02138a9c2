"""Inverse and direct geometric models (IGM, DGM) with working and assembly modes.

Conventions (``docs/conventions.md``): q_1i is the absolute angle of O_i A_i from x0; phi the
absolute angle of C B3. Legs end at B_1 = B_2 = C and B_3 = C + R (cos phi, sin phi).

Modes are signs of 2-D cross products, cross(a, b) = a_x b_y - a_y b_x:

* working mode of leg i: gamma_i = sign cross(O_i B_i, O_i A_i), +1 when A_i is on the left of
  the directed line O_i -> B_i; it changes only through a Type 1 singularity (det B = 0);
* five-bar assembly mode: mu = sign cross(A_1 C, A_2 C); it changes only through the five-bar's
  Type 2 singularity (A_1, C, A_2 aligned);
* platform assembly mode: sigma = sign cross(C B_3, A_3 B_3); it changes at each orientation
  singularity (C, B_3, A_3 aligned), i.e. twice per platform turn.

Poses and joint vectors carry a leading sample axis: ``(N, 3)``, or ``(3,)`` for one sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import checks
from .design import Design
from .errors import UnreachableError
from .kernels.source import alignment_sine, circle_intersection

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = [
    "Joints",
    "DirectSolutions",
    "circle_intersection",
    "inverse_geometry",
    "direct_geometry",
    "assembly_modes",
    "leg_end_points",
    "AlignmentSines",
    "alignment_sines",
    "unreachable_error",
    "MODES",
]


def leg_end_points(design: Design, pose):
    """End points B_i of the three legs: C, C and B_3 = C + R e(phi).

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        [x, y, phi] in m, m, rad.

    Returns
    -------
    ndarray, shape (..., 3, 2)
    """
    pose = np.asarray(pose, dtype=float)
    x, y, phi = pose[..., 0], pose[..., 1], pose[..., 2]
    bx = np.stack([x, x, x + design.R * np.cos(phi)], axis=-1)
    by = np.stack([y, y, y + design.R * np.sin(phi)], axis=-1)
    return np.stack([bx, by], axis=-1)


@dataclass(frozen=True)
class Joints:
    """Result of the inverse geometry. Leading axes ``...`` are those of the pose.

    Attributes
    ----------
    q : ndarray, shape (..., 3)
        Actuated angles q11, q12, q13 (rad, absolute from x0, in (-pi, pi]).
    q2 : ndarray, shape (..., 3)
        Absolute angles of the distal links A_i B_i (rad).
    A : ndarray, shape (..., 3, 2)
        Elbows A_i (m).
    B : ndarray, shape (..., 3, 2)
        Leg ends B_i (m): C, C, B3.
    reachable : ndarray of bool, shape (..., 3)
        Whether leg i reaches its end point; where False the other fields are NaN.
    """

    q: np.ndarray
    q2: np.ndarray
    A: np.ndarray
    B: np.ndarray
    reachable: np.ndarray


def inverse_geometry(
    design: Design, pose: ArrayLike, *, working: Sequence[int] | None = None, mask: bool = False
) -> Joints:
    """Inverse geometric model: pose (x, y, phi) -> actuated angles q and passive angles.

    Parameters
    ----------
    design : Design
    pose : array_like, shape (..., 3)
        [x, y, phi] (m, m, rad).
    working : sequence of 3 signs, optional
        Working modes gamma_i (default ``design.working``); see the module docstring.
    mask : bool
        If False (default) an unreachable pose raises :class:`UnreachableError` naming the leg and
        the sample. If True, unreachable entries are NaN and ``reachable`` tells which (for sweeps).

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> j = inverse_geometry(PAPER_DESIGN, PAPER_START_POSE)
    >>> j.q.shape, bool(j.reachable.all())
    ((3,), True)
    """
    pose = checks.samples("pose", pose)
    gamma = np.asarray(design.working if working is None else working, dtype=float)
    B = leg_end_points(design, pose)
    O = design.base
    L1, L2 = design.lengths
    ax, ay, h2 = circle_intersection(O[:, 0], O[:, 1], L1, B[..., 0], B[..., 1], L2, gamma)
    ok = h2 >= 0.0
    if not mask and not ok.all():
        bad = np.argwhere(~ok)[0]
        sample = None if pose.ndim == 1 else int(np.ravel_multi_index(tuple(bad[:-1]), pose.shape[:-1]))
        p = pose if sample is None else pose.reshape(-1, 3)[sample]
        raise unreachable_error(design, p, leg=int(bad[-1]) + 1, sample=sample)
    A = np.stack([ax, ay], axis=-1)
    q = np.arctan2(ay - O[:, 1], ax - O[:, 0])
    q2 = np.arctan2(B[..., 1] - ay, B[..., 0] - ax)
    if mask and not ok.all():
        nan = np.where(ok, 0.0, np.nan)
        q, q2 = q + nan, q2 + nan
        A, B = A + nan[..., None], B + nan[..., None]
    return Joints(q=q, q2=q2, A=A, B=B, reachable=ok)


@dataclass(frozen=True)
class DirectSolutions:
    """Every solution of the direct geometry. Leading axes ``...`` are those of q.

    Mode axes are ordered ``[+1, -1]`` (see :data:`MODES`).

    Attributes
    ----------
    C : ndarray, shape (..., 2, 2)
        C for five-bar assembly mode mu (axis -2), m.
    phi : ndarray, shape (..., 2, 2)
        phi (rad, in (-pi, pi]) for five-bar mode mu (axis -2) and platform mode sigma (axis -1).
    C_valid : ndarray of bool, shape (..., 2)
    phi_valid : ndarray of bool, shape (..., 2, 2)
    """

    C: np.ndarray
    phi: np.ndarray
    C_valid: np.ndarray
    phi_valid: np.ndarray

    def pose(self, mu: int, sigma: int) -> np.ndarray:
        """The pose [x, y, phi] of assembly modes (mu, sigma), shape (..., 3); NaN where none."""
        i, k = MODES.index(mu), MODES.index(sigma)
        ok = self.C_valid[..., i] & self.phi_valid[..., i, k]
        out = np.concatenate([self.C[..., i, :], self.phi[..., i, k, None]], axis=-1)
        return np.where(ok[..., None], out, np.nan)


MODES = (1, -1)
"""The two signs of an assembly mode (mu of the five-bar, sigma of the platform), in the order of
the mode axes of :class:`DirectSolutions`."""


def direct_geometry(design: Design, q: ArrayLike) -> DirectSolutions:
    """Direct geometric model in closed form: q -> all (C, phi) solutions.

    C is an intersection of the circles (A_1, L21) and (A_2, L22) (two five-bar assembly modes
    mu); then B3 an intersection of (C, R) and (A_3, L23) (two platform modes sigma).

    Parameters
    ----------
    q : array_like, shape (..., 3)
        Actuated angles (rad).

    Examples
    --------
    >>> from decoupled_rrr.design import PAPER_DESIGN, PAPER_START_POSE
    >>> q = inverse_geometry(PAPER_DESIGN, PAPER_START_POSE).q
    >>> mu, sigma = assembly_modes(PAPER_DESIGN, PAPER_START_POSE)
    >>> sol = direct_geometry(PAPER_DESIGN, q)
    >>> bool(np.allclose(sol.pose(int(mu), int(sigma)), PAPER_START_POSE))
    True
    """
    q = checks.samples("q", q)
    O = design.base
    L1, L2 = design.lengths
    ax = O[:, 0] + L1 * np.cos(q)
    ay = O[:, 1] + L1 * np.sin(q)
    signs = np.array(MODES, dtype=float)
    cx, cy, hc = circle_intersection(
        ax[..., 0, None], ay[..., 0, None], L2[0], ax[..., 1, None], ay[..., 1, None], L2[1], signs
    )
    bx, by, hb = circle_intersection(
        cx[..., None], cy[..., None], design.R, ax[..., 2, None, None], ay[..., 2, None, None], L2[2], signs
    )
    phi = np.arctan2(by - cy[..., None], bx - cx[..., None])
    # h2 does not depend on the mode sign: broadcast the masks over the mode axes
    C_valid = np.broadcast_to(hc >= 0.0, cx.shape)
    phi_valid = np.broadcast_to(hb >= 0.0, bx.shape) & C_valid[..., None]
    return DirectSolutions(C=np.stack([cx, cy], axis=-1), phi=phi, C_valid=C_valid, phi_valid=phi_valid)


def unreachable_error(design: Design, pose, *, leg: int, sample: int | None) -> UnreachableError:
    """The one "out of reach" error: the pose [x, y, phi] (or the point C = [x, y]), its sample, the
    leg and the leg's reach interval."""
    L1, L2 = design.L1[leg - 1], design.L2[leg - 1]
    where = "" if sample is None else f" at sample {sample}"
    what = (
        f"point C (x={pose[0]:.6g} m, y={pose[1]:.6g} m)"
        if len(pose) == 2
        else f"pose (x={pose[0]:.6g} m, y={pose[1]:.6g} m, phi={pose[2]:.6g} rad)"
    )
    return UnreachableError(
        f"{what}{where} is out of reach of leg {leg}: "
        f"|O{leg}B{leg}| must lie in [|L1-L2|, L1+L2] = [{abs(L1 - L2):.6g}, {L1 + L2:.6g}] m",
        leg=leg,
        sample=sample,
    )


@dataclass(frozen=True)
class AlignmentSines:
    """The sines whose zeros are the robot's singularities. Leading axes ``...`` are the poses'.

    Attributes
    ----------
    type1 : ndarray, shape (..., 3)
        sin of the angle from O_i A_i to A_i B_i, per leg: zero at a Type 1 singularity of leg i.
    fivebar : ndarray, shape (...)
        sin of the angle from A_1 C to A_2 C: zero at the five-bar's Type 2 singularity; its sign
        is the five-bar assembly mode mu.
    orientation : ndarray, shape (...)
        sin of the angle from C B_3 to A_3 B_3: zero at an orientation singularity (Type 2); its
        sign is the platform assembly mode sigma.
    """

    type1: np.ndarray
    fivebar: np.ndarray
    orientation: np.ndarray


def alignment_sines(design: Design, joints: Joints) -> AlignmentSines:
    """The alignment sines of the joints' configurations (NaN where a leg does not reach).

    Every singularity test of the package reads these (``singularities.singularity_indicators``,
    the planner's crossing search, the simulation's mode tracking, the figures).
    """
    O = design.base
    OA = joints.A - O
    u = joints.B - joints.A
    e = joints.B[..., 2, :] - joints.B[..., 0, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        return AlignmentSines(
            type1=alignment_sine(OA[..., 0], OA[..., 1], u[..., 0], u[..., 1]),
            fivebar=alignment_sine(u[..., 0, 0], u[..., 0, 1], u[..., 1, 0], u[..., 1, 1]),
            orientation=alignment_sine(e[..., 0], e[..., 1], u[..., 2, 0], u[..., 2, 1]),
        )


def assembly_modes(design: Design, pose, *, working=None):
    """Assembly modes (mu, sigma) at a pose: signs of the five-bar and orientation alignment sines.

    Returns
    -------
    mu, sigma : ndarray, shape (...)
        +1, -1, or 0 exactly at a Type 2 singularity.
    """
    s = alignment_sines(design, inverse_geometry(design, pose, working=working))
    return np.sign(s.fivebar), np.sign(s.orientation)
