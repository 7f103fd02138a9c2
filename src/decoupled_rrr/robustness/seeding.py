"""Run seeds and plan identities: reproducible, distinct per robot, independent of the study's size.

Robot ``index`` gets the integer seed that ``numpy.random.SeedSequence(master, spawn_key=(index,))``
generates. Every plan and every controller of a study meets the same robots (common random
numbers): a difference between two controllers is then theirs, not the draw's. The seed does not
depend on the number of seeds or on how runs are grouped into tasks, so a study with more seeds
repeats the runs of a smaller one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..sweep.store import digest

if TYPE_CHECKING:
    from collections.abc import Iterable

    from numpy.typing import ArrayLike

    from ..trajectory import Trajectory

__all__ = ["plan_digest", "run_seed", "run_seeds"]


def plan_digest(trajectory: Trajectory, tau: ArrayLike) -> str:
    """SHA-256 (hex) of a plan's samples: time (N,), x, xd, xdd, xddd (N, 3; xddd if present) and
    the planned torques ``tau`` (N, 3), as float64 arrays."""
    arrays: list[ArrayLike] = [trajectory.time, trajectory.x, trajectory.xd, trajectory.xdd]
    arrays.append(np.zeros((0, 3)) if trajectory.xddd is None else trajectory.xddd)
    arrays.append(tau)
    return digest("plan", *(np.asarray(a, dtype=np.float64) for a in arrays))


def run_seeds(master: int, indices: Iterable[int]) -> np.ndarray:
    """Seeds (int64 >= 0, shape (len(indices),)) of robots ``indices`` under master seed ``master``."""
    out = [
        np.random.SeedSequence(int(master), spawn_key=(int(i),)).generate_state(1, np.uint64)[0]
        for i in indices
    ]
    return (np.asarray(out, dtype=np.uint64) >> np.uint64(1)).astype(np.int64)


def run_seed(master: int, index: int) -> int:
    """The seed of robot ``index`` (see :func:`run_seeds`).

    Examples
    --------
    >>> a = run_seed(7, 0)
    >>> a == run_seed(7, 0), a == run_seed(7, 1), a == run_seed(8, 0)
    (True, False, False)
    """
    return int(run_seeds(master, [index])[0])
