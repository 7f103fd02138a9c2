"""The sweep's vocabulary: swept parameter names, choices (enums) and the settings of each stage.

Plain frozen dataclasses with their defaults; :mod:`~decoupled_rrr.sweep.spec` fills them from a TOML spec.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass

from ..errors import InputError
from ..singularities import FIVEBAR_TOL

__all__ = [
    "PARAMETERS",
    "SamplingMethod",
    "WorkspaceShape",
    "Eligibility",
    "Ranking",
    "LocalScheduler",
    "LOCAL_SCHEDULERS",
    "Sampling",
    "Workspace",
    "Chunks",
    "spans",
    "TorqueSettings",
    "check_scheduler",
    "POSITIVE",
    "MAX_DESIGNS",
    "MAX_POINTS",
]

PARAMETERS = ("R", "L1_1", "L1_2", "L1_3", "L2_1", "L2_2", "L2_3", "xO2", "xO3", "yO3")
"""Geometric parameters a sweep may vary (m), in the column order of the parameter matrices."""

POSITIVE = frozenset({"R", "L1_1", "L1_2", "L1_3", "L2_1", "L2_2", "L2_3", "xO2"})
"""The parameters that must be > 0."""

MAX_DESIGNS = 10_000_000
"""Most designs a sweep spec may ask for (``n``, or the product of the grid's ``levels``)."""

MAX_POINTS = 1_000_000
"""The default ``max_points``: most grid points of a sweep's workspace of C."""


class SamplingMethod(str, enum.Enum):
    """How a sweep draws its designs: ``GRID``, full factorial over ``levels`` per parameter;
    ``RANDOM``, uniform and seeded; ``LHS``, a seeded Latin hypercube (scipy.stats.qmc)."""

    GRID = "grid"  # full factorial over ``levels`` per parameter
    RANDOM = "random"  # uniform, seeded
    LHS = "lhs"  # Latin hypercube (scipy.stats.qmc), seeded
    LIST = "list"  # the explicit designs of a [sample] table


class WorkspaceShape(str, enum.Enum):
    """The region of C a sweep evaluates: ``DISC`` or ``BOX`` (see :class:`Workspace`)."""

    DISC = "disc"
    BOX = "box"


class Eligibility(str, enum.Enum):
    """Which designs a sweep keeps: ``SELECTED``, those that turn fully at every selected point;
    ``ALL``, those that turn fully over the whole workspace (``all_full_rotation``)."""

    SELECTED = "selected"  # a full turn is possible at every selected point
    ALL = "all"  # all_full_rotation: the whole workspace


class Ranking(str, enum.Enum):
    """How a sweep picks its ``top_k`` designs: ``COVERAGE``, the best coverage, then the Type 1
    margin; ``SPREAD``, evenly spaced along that ranking (spanning the Pareto front's x axis)."""

    COVERAGE = "coverage"  # top_k: the best coverage, then Type 1 margin
    SPREAD = "spread"  # top_k: evenly spaced along that ranking (spans the Pareto front's x axis)


class LocalScheduler(str, enum.Enum):
    """Dask's local schedulers (any other scheduler is a ``dask.distributed`` address)."""

    PROCESSES = "processes"
    THREADS = "threads"
    SYNCHRONOUS = "synchronous"


LOCAL_SCHEDULERS = tuple(m.value for m in LocalScheduler)
"""The names of the local Dask schedulers (``--scheduler``'s values other than an address)."""


def check_scheduler(name: str, what: str, error: type[InputError] = InputError) -> str:
    """``name`` if it is a local scheduler's name or shaped like an address (scheme://host:port,
    host:port); else raise ``error`` naming ``what``."""
    if name in LOCAL_SCHEDULERS or re.fullmatch(r"(\w+://)?[\w.\-\[\]:]+:\d+|\w+://\S+", name):
        return name
    raise error(
        f"{what} must be one of {list(LOCAL_SCHEDULERS)} or a dask.distributed scheduler address "
        f"(e.g. tcp://127.0.0.1:8786), got {name!r}"
    )


@dataclass(frozen=True)
class Sampling:
    """How designs are drawn. ``levels`` maps each swept parameter to its grid levels."""

    method: SamplingMethod = SamplingMethod.GRID
    n: int | None = None
    levels: tuple = ()
    seed: int = 0


@dataclass(frozen=True)
class Workspace:
    """The prescribed workspace of C (m).

    A disc holds the nodes of a square grid of step ``resolution`` centred on ``center`` that lie
    in the disc, plus ``max(8, ceil(2 pi radius / resolution))`` points on its boundary circle; a
    box the nodes of ``ceil(width / resolution) + 1`` evenly spaced values per axis, edges included.
    """

    shape: WorkspaceShape = WorkspaceShape.DISC
    center: tuple = (-0.1, 0.45)
    radius: float = 0.05
    box: tuple = (0.0, 0.0, 0.0, 0.0)  # xmin, xmax, ymin, ymax
    resolution: float = 0.01
    fivebar_tol: float = FIVEBAR_TOL


@dataclass(frozen=True)
class Chunks:
    """Chunk sizes: designs x points per geometric task, designs per torque task (targets: the
    counts are cut into balanced chunks of about these sizes by :func:`spans`)."""

    designs: int = 128
    points: int = 1024
    torque: int = 4


def spans(n: int, size: int) -> list[tuple[int, int]]:
    """``[a, b)`` bounds cutting ``n`` items into chunks of about ``size``: as many chunks as
    ``n / size`` rounded to the nearest (at least one), their sizes differing by at most one, so no
    chunk is a small tail (513 points in chunks of 256 are 256 + 257, not 256 + 256 + 1). A chunk
    holds at most 1.5 ``size`` items (rounded up), and fewer than ``size`` only when n is.

    Examples
    --------
    >>> spans(513, 256)
    [(0, 256), (256, 513)]
    >>> [b - a for a, b in spans(1000, 256)]
    [250, 250, 250, 250]
    """
    if n <= 0:
        return []
    k = max(1, (2 * n + size) // (2 * size))  # n / size rounded half up, in integers
    edges = [i * n // k for i in range(k + 1)]
    return list(zip(edges[:-1], edges[1:], strict=True))


@dataclass(frozen=True)
class TorqueSettings:
    """The torque stage: reference turn (``plan_turn`` arguments), where and for which designs.

    ``selected`` is a number of workspace points (chosen by :func:`~.sampling.select_points`) or a
    tuple of explicit (x, y) points (m).
    """

    enabled: bool = True
    selected: int | tuple = 3
    designs: Eligibility = Eligibility.SELECTED
    top_k: int | None = None
    rank: Ranking = Ranking.COVERAGE
    method: str = "optimal"
    duration: float = 1.5
    turns: float = 1.0
    samples: int = 201
    max_iter: int = 10
