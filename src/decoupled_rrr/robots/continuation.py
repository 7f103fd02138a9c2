"""Continuation of the numeric geometry along a motion: a jump between neighbouring samples, found
by the motion's own rate, refined or refused (for :class:`~decoupled_rrr.robots.assembly.Assembler`).

Newton's method from one seed, or from a neighbour's solution, may converge to another assembly in
the same mode: on a cuspidal robot (a general 3-RRR) several solutions of the direct geometry share
the sign of det Phi_p, so the mode's check cannot tell them apart. Along a motion the closure
G(q) = 0 (G = [Phi; q_a - given], or [Phi; f(q) - x] for the inverse geometry) holds at every
instant, so J dq = [0; d target] with J = dG/dq: the first-order prediction of a step from the
targets' step, taken at both ends (the trapezoidal rule, exact to second order)

    dq_pred,k = (J_k^-1 + J_k+1^-1) [0; target_k+1 - target_k] / 2.

A step whose mismatch |dq_k - dq_pred,k| exceeds :data:`JUMP` |dq_pred,k| + :data:`FLOOR` is a jump,
or a grid too coarse to tell: it is refined. The targets between the two samples are taken on the
segment between them and walked from sample k in 2, 4, ..., 2^:data:`REFINE_LEVELS` substeps, each
by Newton from the previous substep, converged, in the mode and checked the same way; the first walk
that passes gives sample k+1 (the solution found, or the one the motion leads to). A step that no
walk passes (a Type 2 singularity between the samples: the mode is left) is refused in one line
naming the sample. A sample the common seed took to no assembly or out of the mode is started again
from its neighbour (:func:`continued`), by Newton, else by the same refined walk.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from .assembly import Assembler

__all__ = ["JUMP", "FLOOR", "REFINE_LEVELS", "jumps", "continued", "follow"]

JUMP = 0.5
"""A step is a jump when it is off its first-order prediction by more than this share of it (a
smooth motion's step is off by O(h^3) against O(h); a jump to another assembly is off by O(1))."""
FLOOR = 1e-8
"""Mismatch (rad or m) below which a step is never a jump (Newton's rounding, a motion at rest)."""
REFINE_LEVELS = 6
"""The finest refinement of a step: 2^6 = 64 substeps."""


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _angles(asm: Assembler, *, inverse: bool) -> np.ndarray:
    """(d,) bool: the target's components that are angles (wrapped in differences)."""
    tree = asm.tree
    if inverse:
        out = np.zeros(tree.d, dtype=bool)
        if tree.angle_body is not None:
            out[2] = True
        return out
    return np.asarray(tree.revolute)[list(tree.actuated)]


def _target_step(asm: Assembler, t0, t1, *, inverse: bool) -> np.ndarray:
    d = np.asarray(t1, dtype=float) - np.asarray(t0, dtype=float)
    a = _angles(asm, inverse=inverse)
    d[..., a] = _wrap(d[..., a])
    return d


def jumps(asm: Assembler, q0, q1, t0, t1, *, inverse: bool) -> np.ndarray:
    """(K,) bool: the steps q0 -> q1 (K, n) at targets t0 -> t1 (K, d) that are off their
    first-order prediction (the module docstring) by more than :data:`JUMP` of it + :data:`FLOOR`."""
    tree = asm.tree
    dt = _target_step(asm, t0, t1, inverse=inverse)
    rhs = np.concatenate([np.zeros((len(dt), tree.n - dt.shape[-1])), dt], axis=-1)[..., None]
    pred = np.zeros((len(dt), tree.n))
    for q, t in ((q0, t0), (q1, t1)):
        J = asm.residual(q, t, inverse=inverse)[1]
        with np.errstate(all="ignore"):
            try:
                pred += 0.5 * np.linalg.solve(J, rhs)[..., 0]
            except np.linalg.LinAlgError:  # a singular J: no prediction, the step is refined
                pred += np.nan
    dq = np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float)
    dq[:, tree.revolute] = _wrap(dq[:, tree.revolute])
    with np.errstate(invalid="ignore"):
        off = np.linalg.norm(dq - pred, axis=-1) > JUMP * np.linalg.norm(pred, axis=-1) + FLOOR
    return off | ~np.isfinite(pred).all(-1)


def _refined(asm: Assembler, q0, t0, t1, signs, *, inverse: bool, at: int, what: str) -> np.ndarray:
    """Sample ``at``'s q (n,): the motion walked from the previous sample (q0 at t0) to t1 in finer
    and finer substeps until no substep jumps; InputError naming the sample if none passes."""
    dt = _target_step(asm, t0, t1, inverse=inverse)
    for level in range(1, REFINE_LEVELS + 1):
        m = 2**level
        targets = np.asarray(t0, dtype=float) + np.linspace(0.0, 1.0, m + 1)[1:, None] * dt
        targets[-1] = t1
        q, t = np.asarray(q0, dtype=float)[None], np.asarray(t0, dtype=float)[None]
        for i in range(m):
            qn, ok = asm.newton(q, targets[i : i + 1], inverse=inverse)
            qn = asm._wrapped(qn)
            if (
                not (ok[0] and asm._in_mode(qn, signs)[0])
                or jumps(asm, q, qn, t, targets[i : i + 1], inverse=inverse)[0]
            ):
                break
            q, t = qn, targets[i : i + 1]
        else:
            return q[0]
    raise InputError(
        f"{asm._at(at)}: the {what} cannot follow the motion from sample {at - 1} to sample {at} in the "
        f"assembly mode (on {2**REFINE_LEVELS} substeps Newton still jumps to another assembly or leaves "
        "the mode: a Type 2 singularity between them?); sample the motion finer or check its mode"
    )


def follow(asm: Assembler, q, target, signs, *, inverse: bool, what: str) -> np.ndarray:
    """q (N, n) of a motion, every sample converged and in the mode, with each jump between
    neighbouring samples (:func:`jumps`) refined from the sample before it, in order from the first
    (the seed's); InputError (one line, the sample) for a step that cannot be followed."""
    q = np.array(q, dtype=float)
    N, k = len(q), 0
    while k < N - 1:
        bad = jumps(asm, q[k:-1], q[k + 1 :], target[k:-1], target[k + 1 :], inverse=inverse)
        if not bad.any():
            break
        j = k + int(np.argmax(bad))
        while True:  # after a jump the next samples are often on the other assembly too: one by one
            q[j + 1] = _refined(
                asm, q[j], target[j], target[j + 1], signs, inverse=inverse, at=j + 1, what=what
            )
            j += 1
            if (
                j == N - 1
                or not jumps(
                    asm,
                    q[j : j + 1],
                    q[j + 1 : j + 2],
                    target[j : j + 1],
                    target[j + 1 : j + 2],
                    inverse=inverse,
                )[0]
            ):
                break
        k = j
    return q


def continued(asm: Assembler, q, ok, good, target, signs, *, inverse: bool):
    """The samples that the common seed took to no assembly or out of the mode (``good`` (N,) False)
    started again from a neighbour's solution, forward then backward: by Newton from it, else by the
    neighbour's step refined (:data:`REFINE_LEVELS`). Returns (q, ok, good), updated."""
    q, ok, good = q.copy(), ok.copy(), good.copy()
    N = len(q)
    for order, step in ((range(1, N), -1), (range(N - 2, -1, -1), 1)) if not good.all() else ():
        for k in order:
            if good[k] or not good[k + step]:
                continue
            qk, okk = asm.newton(q[k + step : k + step + 1], target[k : k + 1], inverse=inverse)
            qk = asm._wrapped(qk)
            if okk[0] and asm._in_mode(qk, signs)[0]:
                q[k], ok[k], good[k] = qk[0], True, True
                continue
            try:
                q[k] = _refined(
                    asm, q[k + step], target[k + step], target[k], signs, inverse=inverse, at=k, what=""
                )
            except InputError:
                continue  # left as it is: the caller's check names the sample
            ok[k], good[k] = True, True
    return q, ok, good
