"""Per-chunk kernels: the full-rotation verdict over designs x points, and the torque stage."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ..design import Design
from ..errors import InputError
from ..singularities import FIVEBAR_TOL, RotationVerdicts, rotation_verdicts
from .sampling import make_design
from .settings import PARAMETERS, TorqueSettings

if TYPE_CHECKING:
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

__all__ = [
    "KERNEL_VERSION",
    "GEOMETRY_COLUMNS",
    "TORQUE_COLUMNS",
    "evaluate_points",
    "evaluate_chunk",
    "torque_chunk",
]

KERNEL_VERSION = 3
"""Bumped whenever a kernel's output changes, so that old chunk parts are not reused."""

GEOMETRY_COLUMNS = (
    "design",
    "n_points",
    "n_reach",
    "n_full",
    "n_mode_pos",
    "n_mode_neg",
    "n_full_pos",
    "n_full_neg",
    "type1_margin",
    "type1_sine",
    "fivebar_sine",
    "leg3_margin",
)
"""Columns of a geometric chunk part (:func:`evaluate_chunk`)."""

TORQUE_COLUMNS = (
    "design",
    "torque_ok",
    "peak_tau",
    "peak_tau_1",
    "peak_tau_2",
    "peak_tau_3",
    "peak_tau_point",
    "torque_unbounded",
    "torque_error",
)
"""Columns of a torque chunk part (:func:`torque_chunk`)."""

_BLOCK = 8192
"""Elements (designs x points) per kernel call inside a chunk: the temporaries stay in cache and
under glibc's mmap threshold (a dask.distributed worker sets MALLOC_TRIM_THRESHOLD_, which makes
large temporaries cost page faults); 2-3x faster than one call over a 256 x 1024 chunk."""


def evaluate_points(
    params: ArrayLike,
    points: ArrayLike,
    working: Sequence[int] = (1, -1, 1),
    *,
    fivebar_tol: float = FIVEBAR_TOL,
) -> RotationVerdicts:
    """Full-rotation verdict and singularity margins for every design at every point, vectorised.

    :func:`~decoupled_rrr.singularities.rotation_verdicts` with each parameter as a column of
    shape (D, 1) and the points as a row.

    Parameters
    ----------
    params : array_like, shape (D, 10) or (10,)
        Designs in :data:`PARAMETERS` order (m).
    points : array_like, shape (P, 2)
        Points C (m).
    working : sequence of 3 signs
        Working modes of the legs (only legs 1 and 2 matter: they fix the five-bar's elbows).
    fivebar_tol : float
        |sin(A1C, A2C)| at or below which the five-bar counts as singular.

    Returns
    -------
    RotationVerdicts
        Fields of shape (D, P), or (P,) for a single design.
    """
    p = np.asarray(params, dtype=float)
    single = p.ndim == 1
    p = np.atleast_2d(p)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if p.shape[-1] != len(PARAMETERS):
        raise ValueError(f"params must have shape (D, {len(PARAMETERS)}), got {p.shape}")
    col = {n: p[:, k, None] for k, n in enumerate(PARAMETERS)}
    O = [(0.0, 0.0), (col["xO2"], 0.0), (col["xO3"], col["yO3"])]
    L1 = [col[f"L1_{i}"] for i in (1, 2, 3)]
    L2 = [col[f"L2_{i}"] for i in (1, 2, 3)]
    v = rotation_verdicts(O, L1, L2, col["R"], working, pts[None], fivebar_tol=fivebar_tol)
    if single:
        v = RotationVerdicts(**{k: a[0] for k, a in vars(v).items()})
    return v


def evaluate_chunk(
    params: ArrayLike, points: ArrayLike, working: tuple[int, int, int], fivebar_tol: float, design_start: int
) -> dict:
    """One geometric Dask task: per-design reductions over a block of points.

    Returns a dict of columns, each of shape (D,): ``design`` (global index), point counts
    (``n_points``, ``n_reach``, ``n_full``, ``n_mode_pos`` / ``n_mode_neg``: points in each
    five-bar assembly mode, ``n_full_pos`` / ``n_full_neg``: those where moreover the platform turns
    fully, leg 3's margin > 0, as ``figures.workspace.Workspace.full_rotation``) and minima over the
    block (``type1_margin``, ``type1_sine``, ``fivebar_sine`` = min |sin(A1C, A2C)|, ``leg3_margin``).
    Sums and minima combine exactly, so the assembled table does not depend on the chunking. The
    kernel runs on sub-blocks of about :data:`_BLOCK` elements.
    """
    params = np.atleast_2d(np.asarray(params, dtype=float))
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    D, P = len(params), len(points)
    tol = fivebar_tol
    counts = ("n_reach", "n_full", "n_mode_pos", "n_mode_neg", "n_full_pos", "n_full_neg")
    minima = ("type1_margin", "type1_sine", "fivebar_sine", "leg3_margin")
    out = {
        "design": np.arange(design_start, design_start + D, dtype=np.int64),
        "n_points": np.full(D, P, dtype=np.int64),
    }
    out.update({c: np.zeros(D, dtype=np.int64) for c in counts})
    out.update({c: np.full(D, np.inf) for c in minima})
    pstep = min(P, _BLOCK)
    dstep = max(1, _BLOCK // max(pstep, 1))
    for a in range(0, D, dstep):
        rows = slice(a, a + dstep)
        for b in range(0, P, pstep):
            v = evaluate_points(params[rows], points[b : b + pstep], working, fivebar_tol=tol)
            s5 = v.fivebar_sine
            out["n_reach"][rows] += v.reach.sum(1)
            out["n_full"][rows] += v.full_rotation.sum(1)
            out["n_mode_pos"][rows] += (v.reach & (s5 > tol)).sum(1)
            out["n_mode_neg"][rows] += (v.reach & (s5 < -tol)).sum(1)
            turns = v.reach & (v.leg3_margin > 0)
            out["n_full_pos"][rows] += (turns & (s5 > tol)).sum(1)
            out["n_full_neg"][rows] += (turns & (s5 < -tol)).sum(1)
            for c, val in (
                ("type1_margin", v.type1_margin),
                ("type1_sine", v.type1_sine),
                ("fivebar_sine", np.abs(s5)),
                ("leg3_margin", v.leg3_margin),
            ):
                out[c][rows] = np.minimum(out[c][rows], val.min(1))
    return out


def torque_chunk(
    base: Design, params: ArrayLike, indices: ArrayLike, selected: ArrayLike, settings: TorqueSettings
) -> dict:
    """One torque Dask task: the reference turn at every selected point, for each design.

    For each design (row of ``params``, global index in ``indices``) and each selected point C,
    :func:`~decoupled_rrr.planning.plan_turn` plans a turn with C fixed; ``peak_tau_i`` is the max
    over points of ``Plan.peak_tau[i]`` (N m), ``peak_tau`` the max over actuators and
    ``peak_tau_point`` the selected point where it occurs. A plan that fails (``InputError``)
    leaves NaN and the message in ``torque_error``. Also returns ``seconds`` (wall time).
    """
    from ..planning import Method, plan_turn  # lazily: planning loads scipy (about 0.5 s)

    tic = time.perf_counter()
    indices = np.asarray(indices)
    n = len(indices)
    out: dict[str, Any] = {
        "design": np.asarray(indices, dtype=np.int64),
        "torque_ok": np.zeros(n, dtype=bool),
        "peak_tau": np.full(n, np.nan),
        "peak_tau_1": np.full(n, np.nan),
        "peak_tau_2": np.full(n, np.nan),
        "peak_tau_3": np.full(n, np.nan),
        "peak_tau_point": np.full(n, -1, dtype=np.int64),
        "torque_unbounded": np.zeros(n, dtype=bool),
        "torque_error": [""] * n,
    }
    for k, row in enumerate(np.asarray(params, dtype=float)):
        design = make_design(base, row)
        try:
            peaks, unbounded = [], False
            for C in np.asarray(selected, dtype=float):
                plan = plan_turn(
                    design,
                    C,
                    method=Method(settings.method),
                    duration=settings.duration,
                    turns=settings.turns,
                    samples=settings.samples,
                    max_iter=settings.max_iter,
                )
                peaks.append(plan.peak_tau)
                unbounded |= bool(plan.unbounded)
        except InputError as exc:
            out["torque_error"][k] = f"{type(exc).__name__}: {exc}"[:300]
            continue
        grid = np.asarray(peaks)  # (points, 3)
        per_point = grid.max(1)
        out["torque_ok"][k] = True
        out["peak_tau"][k] = per_point.max()
        for i in range(3):
            out[f"peak_tau_{i + 1}"][k] = grid[:, i].max()
        out["peak_tau_point"][k] = int(np.argmax(per_point))
        out["torque_unbounded"][k] = unbounded
    out["seconds"] = time.perf_counter() - tic
    return out
