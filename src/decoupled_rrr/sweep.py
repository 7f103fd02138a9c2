"""Design-space exploration on Dask: which designs turn fully everywhere in a workspace, and at what effort.

A sweep reads a TOML spec (ranges or an explicit sample of the geometric parameters R, L1_i, L2_i,
xO2, xO3, yO3; every other field fixed to a base design, by default the paper's Section 3.2), a
prescribed workspace for C (disc or box, with a grid step) and evaluates, per design:

* the **full-rotation verdict** at each workspace point, in closed form (Chablat et al., ARK 2012,
  cited by the seed paper): legs 1 and 2 reach C strictly inside their annuli
  ``|L1i - L2i| < |O_i C| < L1i + L2i`` (no Type 1 singularity), the five-bar is away from its
  Type 2 singularity (``|sin(A1C, A2C)| > fivebar_tol``), and leg 3 follows a whole turn of the
  platform: ``min(||O3C| - R| - |L13 - L23|, L13 + L23 - (|O3C| + R)) > 0``;
* ``all_full_rotation``: every point passes *and* the five-bar keeps one assembly mode over the
  workspace (its Type 2 curve does not cut it between grid points); ``fraction_full_rotation``;
* margins to Type 1 singularities over the workspace: ``type1_margin`` (m, the smallest distance
  of |O_i B_i| to its annulus bounds, leg 3 over a whole turn) and ``type1_sine`` (the smallest
  |sin| of a leg's elbow angle, zero at a Type 1 singularity);
* ``peak_tau``: the peak |tau| (max over actuators and over a few *selected* workspace points) of
  the crossing plan :func:`~decoupled_rrr.planning.plan_turn` for a reference full turn with C
  fixed (optimal method by default), for the designs that can make that turn at every selected
  point (or, with ``designs = "all"``, only those with ``all_full_rotation``), optionally only
  ``top_k`` of them: the best by coverage then Type 1 margin (``rank = "coverage"``), or spread
  evenly over that ranking (``rank = "spread"``, so that the Pareto front spans the coverage axis).

The geometric stage runs as Dask tasks over chunks of designs x points (vectorised numpy over a
``(designs, points)`` block, :func:`evaluate_points`); the torque stage as Dask tasks over chunks
of designs. The driver writes each finished chunk atomically as its own Parquet part under
``DIR/chunks/<stage>-<hash>/`` and skips valid parts on a rerun, so an interrupted sweep resumes;
the hash covers every input of the stage, so a changed spec never reuses stale parts. Outputs,
each written atomically: ``designs.parquet`` (one row per design), ``workspace.parquet``,
``slice-P-Q.png``, ``pareto.png`` and ``summary.json`` (written last).

Scheduling: the local ``processes`` scheduler by default (one spawned pool for both stages),
because the torque stage (scipy's optimiser over many small numpy calls) holds the GIL: on 2 CPUs
``benchmarks/bench_sweep.py`` measured 5.2 plans/s with processes, 3.1 synchronous and 2.2 with
threads. The geometric kernel runs at about 7-9 million design x point evaluations per second in
one process, on either scheduler. ``threads`` or ``synchronous`` can be chosen, and an address
(``tcp://host:8786``) connects a ``dask.distributed`` client to a cluster.
Files are written by the driver only, so workers need no shared file system.

Examples
--------
>>> import numpy as np
>>> from decoupled_rrr.design import PAPER_DESIGN
>>> row = design_row(PAPER_DESIGN)
>>> v = evaluate_points(row, [(-0.1, 0.45), (0.6, 0.0)], PAPER_DESIGN.working)
>>> v.full_rotation.tolist()
[True, False]
"""

from __future__ import annotations

import enum
import hashlib
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from .design import PAPER_DESIGN, Design, design_to_toml, load_design
from .errors import DesignError, InputError
from .geometry import circle_intersection

__all__ = [
    "PARAMETERS",
    "FIVEBAR_TOL",
    "SpecError",
    "SamplingMethod",
    "WorkspaceShape",
    "Eligibility",
    "Ranking",
    "Sampling",
    "Workspace",
    "Chunks",
    "TorqueSettings",
    "SweepSpec",
    "load_spec",
    "parse_spec",
    "design_row",
    "make_design",
    "sample_designs",
    "workspace_points",
    "select_points",
    "PointVerdicts",
    "evaluate_points",
    "evaluate_chunk",
    "torque_chunk",
    "pareto_front",
    "SweepResult",
    "run_sweep",
    "plot_slice",
    "plot_pareto",
    "add_parser",
    "run",
]

PARAMETERS = ("R", "L1_1", "L1_2", "L1_3", "L2_1", "L2_2", "L2_3", "xO2", "xO3", "yO3")
"""Geometric parameters a sweep may vary (m), in the column order of the parameter matrices."""

_POSITIVE = {"R", "L1_1", "L1_2", "L1_3", "L2_1", "L2_2", "L2_3", "xO2"}

FIVEBAR_TOL = 1e-6
"""|sin(A1C, A2C)| at or below which the five-bar counts as singular (as ``full_rotation_region``)."""

KERNEL_VERSION = 1
"""Bumped whenever a kernel's output changes, so that old chunk parts are not reused."""

_META_KEY = b"decoupled_rrr.sweep"
_MAX_DESIGNS = 10_000_000
_MAX_POINTS = 1_000_000


class SpecError(InputError):
    """A sweep spec is invalid (names the key and the file)."""


class SamplingMethod(str, enum.Enum):
    GRID = "grid"  # full factorial over ``levels`` per parameter
    RANDOM = "random"  # uniform, seeded
    LHS = "lhs"  # Latin hypercube (scipy.stats.qmc), seeded
    LIST = "list"  # the explicit designs of a [sample] table


class WorkspaceShape(str, enum.Enum):
    DISC = "disc"
    BOX = "box"


class Eligibility(str, enum.Enum):
    SELECTED = "selected"  # a full turn is possible at every selected point
    ALL = "all"  # all_full_rotation: the whole workspace


class Ranking(str, enum.Enum):
    COVERAGE = "coverage"  # top_k: the best coverage, then Type 1 margin
    SPREAD = "spread"  # top_k: evenly spaced along that ranking (spans the Pareto front's x axis)


# ----------------------------------------------------------------------------------------------
# The spec
# ----------------------------------------------------------------------------------------------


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
    """Chunk sizes: designs x points per geometric task, designs per torque task."""

    designs: int = 128
    points: int = 1024
    torque: int = 4


@dataclass(frozen=True)
class TorqueSettings:
    """The torque stage: reference turn (``plan_turn`` arguments), where and for which designs.

    ``selected`` is a number of workspace points (chosen by :func:`select_points`) or a tuple of
    explicit (x, y) points (m).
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


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep spec (see :func:`load_spec` for the TOML layout).

    Attributes
    ----------
    base : Design
        Every field not swept.
    ranges : tuple of (name, lo, hi)
        Swept parameters with their bounds (m), in :data:`PARAMETERS` order.
    sample : tuple of (name, values) or None
        Explicit designs (``SamplingMethod.LIST``).
    """

    base: Design = PAPER_DESIGN
    ranges: tuple = ()
    sample: tuple | None = None
    sampling: Sampling = field(default_factory=Sampling)
    workspace: Workspace = field(default_factory=Workspace)
    chunks: Chunks = field(default_factory=Chunks)
    torque: TorqueSettings = field(default_factory=TorqueSettings)
    slices: tuple = ()
    scheduler: str = "processes"
    workers: int | None = None
    source: str = "<spec>"

    @property
    def swept(self) -> tuple:
        """Names of the parameters that vary."""
        if self.sample is not None:
            return tuple(n for n, _ in self.sample)
        return tuple(n for n, lo, hi in self.ranges)

    def normalised(self) -> dict:
        """A JSON-ready dict of everything that defines the sweep (for hashing and the summary)."""
        d = asdict(self)
        d["base"] = design_to_toml(self.base)
        d.pop("source")
        return json.loads(json.dumps(d, default=lambda o: o.value if isinstance(o, enum.Enum) else str(o)))


_SECTIONS = {
    "base": None,  # any Design field, or ``design`` (a design file)
    "parameters": None,  # names in PARAMETERS
    "sample": None,  # names in PARAMETERS
    "sampling": ("method", "n", "levels", "seed"),
    "workspace": ("shape", "center", "radius", "xmin", "xmax", "ymin", "ymax", "resolution", "fivebar_tol"),
    "chunks": ("designs", "points", "torque"),
    "torque": ("enabled", "selected", "designs", "top_k", "rank", "method", "duration", "turns", "samples", "max_iter"),
    "plots": ("slices",),
    "run": ("scheduler", "workers"),
}


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read a sweep spec from TOML. Bad input raises :class:`SpecError` naming the key and file.

    Layout (every section optional except ``[workspace]`` and one of ``[parameters]``/``[sample]``)::

        [base]          # fixed fields: the paper's design unless ``design = "file.toml"``;
        mp = 0.5        # any Design field overrides it
        [parameters]    # swept: name = [lo, hi] (m); name = value fixes it
        R = [0.05, 0.15]
        [sample]        # or explicit designs: equal-length lists (method "list")
        [sampling]      # method = "grid" | "random" | "lhs"; n (random, lhs); levels (grid:
                        # an int or a table name = int, default 5); seed
        [workspace]     # shape = "disc" (center = [x, y], radius) | "box" (xmin, xmax, ymin,
                        # ymax); resolution (grid step, m); fivebar_tol
        [chunks]        # designs, points (per geometric task), torque (designs per torque task)
        [torque]        # enabled, selected (int or [[x, y], ...]), designs = "selected" | "all",
                        # top_k, rank = "coverage" | "spread", method, duration, turns,
                        # samples, max_iter
        [plots]         # slices = [["P", "Q"], ...] (swept parameter pairs)
        [run]           # scheduler = "processes" | "threads" | "synchronous" | address; workers
    """
    from .files.toml_schema import read_toml

    path = Path(path)
    data = read_toml(path, "sweep spec", SpecError)
    return parse_spec(data, source=str(path), base_dir=path.parent)


def parse_spec(data: dict, *, source: str = "<spec>", base_dir: str | os.PathLike | None = None) -> SweepSpec:
    """Validate a spec given as a dict (the parsed TOML of :func:`load_spec`)."""
    where = f"sweep spec {source}"
    for section in data:
        if section not in _SECTIONS:
            raise SpecError(f"unknown section [{section}] in {where}; expected one of {list(_SECTIONS)}")
        if not isinstance(data[section], dict):
            raise SpecError(f"[{section}] in {where} must be a table")
    for section, keys in _SECTIONS.items():
        if keys is None:
            continue
        for key in data.get(section, {}):
            if key not in keys:
                raise SpecError(f"unknown key {section}.{key} in {where}; expected one of {list(keys)}")

    base = _parse_base(data.get("base", {}), where, source, base_dir)
    fixed, ranges = {}, []
    for name, value in data.get("parameters", {}).items():
        key = f"parameters.{name}"
        if name not in PARAMETERS:
            raise SpecError(f"unknown key {key} in {where}; expected one of {list(PARAMETERS)}")
        if isinstance(value, list):
            if len(value) != 2:
                raise SpecError(f"{key} in {where} must be a range [lo, hi] or a number, got {value!r}")
            lo, hi = (_number(v, key, where) for v in value)
            if lo > hi:
                raise SpecError(f"{key} in {where} is an empty range [{lo}, {hi}] (lo > hi)")
            if name in _POSITIVE and lo <= 0:
                raise SpecError(f"{key} in {where} must be > 0 over its range, got [{lo}, {hi}]")
            ranges.append((name, lo, hi))
        else:
            v = _number(value, key, where)
            if name in _POSITIVE and v <= 0:
                raise SpecError(f"{key} in {where} must be > 0, got {v}")
            fixed[name] = v
    if fixed:
        row = design_row(base)
        for name, v in fixed.items():
            row[PARAMETERS.index(name)] = v
        base = make_design(base, row)
    ranges.sort(key=lambda r: PARAMETERS.index(r[0]))

    sample = None
    if "sample" in data:
        if ranges:
            raise SpecError(f"{where} has both parameter ranges and a [sample]; give one of them")
        sample = _parse_sample(data["sample"], where)

    sampling = _parse_sampling(data.get("sampling", {}), ranges, sample is not None, where)
    if "workspace" not in data:
        raise SpecError(f"missing section [workspace] in {where}")
    workspace = _parse_workspace(data["workspace"], where)
    c = data.get("chunks", {})
    chunks = Chunks(**{k: _integer(v, f"chunks.{k}", where, minimum=1) for k, v in c.items()})
    torque = _parse_torque(data.get("torque", {}), where)
    swept = tuple(n for n, _ in sample) if sample is not None else tuple(r[0] for r in ranges)
    slices = _parse_slices(data.get("plots", {}), swept, where)
    r = data.get("run", {})
    scheduler = r.get("scheduler", "processes")
    if not isinstance(scheduler, str) or not scheduler:
        raise SpecError(f"run.scheduler in {where} must be a string, got {scheduler!r}")
    try:
        _check_scheduler(scheduler, f"run.scheduler in {where}")
    except InputError as exc:
        raise SpecError(str(exc)) from None
    workers = _integer(r["workers"], "run.workers", where, minimum=1) if "workers" in r else None
    return SweepSpec(base=base, ranges=tuple(ranges), sample=sample, sampling=sampling, workspace=workspace,
                     chunks=chunks, torque=torque, slices=slices, scheduler=scheduler, workers=workers,
                     source=source)


def _number(value, key, where) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f"{key} in {where} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise SpecError(f"{key} in {where} must be finite, got {value!r}")
    return value


def _integer(value, key, where, *, minimum=None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(f"{key} in {where} must be an integer, got {value!r}")
    if minimum is not None and value < minimum:
        raise SpecError(f"{key} in {where} must be >= {minimum}, got {value}")
    return value


def _choice(value, key, where, enum_type):
    options = [m.value for m in enum_type]
    if not isinstance(value, str) or value not in options:
        raise SpecError(f"{key} in {where} must be one of {options}, got {value!r}")
    return enum_type(value)


def _point(value, key, where) -> tuple:
    if not isinstance(value, list) or len(value) != 2:
        raise SpecError(f"{key} in {where} must be a point [x, y], got {value!r}")
    return tuple(_number(v, key, where) for v in value)


def _parse_base(table, where, source, base_dir) -> Design:
    table = dict(table)
    design = PAPER_DESIGN
    if "design" in table:
        file = table.pop("design")
        if not isinstance(file, str):
            raise SpecError(f"base.design in {where} must be a path (string), got {file!r}")
        p = Path(file)
        if not p.is_absolute() and base_dir is not None:
            p = Path(base_dir) / p
        design = load_design(p)
    names = [f.name for f in fields(Design) if f.name != "source"]
    for key in table:
        if key not in names:
            raise SpecError(f"unknown key base.{key} in {where}; expected 'design' or one of {names}")
    if table:
        try:
            design = Design(**{**{n: getattr(design, n) for n in names}, **table}, source=f"{source} [base]")
        except DesignError as exc:
            raise SpecError(str(exc)) from None
    return design


def _parse_sample(table, where) -> tuple:
    cols, n = [], None
    for name, values in table.items():
        key = f"sample.{name}"
        if name not in PARAMETERS:
            raise SpecError(f"unknown key {key} in {where}; expected one of {list(PARAMETERS)}")
        if not isinstance(values, list) or not values:
            raise SpecError(f"{key} in {where} must be a non-empty list of numbers, got {values!r}")
        vals = tuple(_number(v, key, where) for v in values)
        if name in _POSITIVE and min(vals) <= 0:
            raise SpecError(f"{key} in {where} must hold values > 0, got {min(vals)}")
        if n is not None and len(vals) != n:
            raise SpecError(f"{key} in {where} has {len(vals)} values; the other [sample] lists have {n}")
        n = len(vals)
        cols.append((name, vals))
    if not cols:
        raise SpecError(f"[sample] in {where} is empty")
    cols.sort(key=lambda c: PARAMETERS.index(c[0]))
    return tuple(cols)


def _parse_sampling(table, ranges, has_sample, where) -> Sampling:
    default = "list" if has_sample else "grid"
    method = _choice(table.get("method", default), "sampling.method", where, SamplingMethod)
    if has_sample and method is not SamplingMethod.LIST:
        raise SpecError(f"sampling.method in {where} must be 'list' with a [sample] table, got {method.value!r}")
    if method is SamplingMethod.LIST and not has_sample:
        raise SpecError(f"sampling.method = 'list' in {where} needs a [sample] table")
    n = None
    if method in (SamplingMethod.RANDOM, SamplingMethod.LHS):
        if "n" not in table:
            raise SpecError(f"missing key sampling.n in {where} (number of designs for method {method.value!r})")
        n = _integer(table["n"], "sampling.n", where, minimum=1)
    elif "n" in table:
        raise SpecError(f"sampling.n in {where} applies to methods 'random' and 'lhs', not {method.value!r}")
    levels = ()
    if method is SamplingMethod.GRID:
        lv = table.get("levels", 5)
        names = [r[0] for r in ranges]
        if isinstance(lv, dict):
            for k in lv:
                if k not in names:
                    raise SpecError(f"unknown key sampling.levels.{k} in {where}; swept parameters are {names}")
            per = {k: _integer(lv.get(k, 5), f"sampling.levels.{k}", where, minimum=1) for k in names}
        else:
            one = _integer(lv, "sampling.levels", where, minimum=1)
            per = {k: one for k in names}
        levels = tuple((k, per[k]) for k in names)
        total = math.prod(per.values()) if per else 1
        if total > _MAX_DESIGNS:
            raise SpecError(f"sampling.levels in {where} gives {total} designs (> {_MAX_DESIGNS})")
    elif "levels" in table:
        raise SpecError(f"sampling.levels in {where} applies to method 'grid', not {method.value!r}")
    seed = _integer(table.get("seed", 0), "sampling.seed", where, minimum=0)
    if n is not None and n > _MAX_DESIGNS:
        raise SpecError(f"sampling.n in {where} must be <= {_MAX_DESIGNS}, got {n}")
    return Sampling(method=method, n=n, levels=levels, seed=seed)


def _parse_workspace(table, where) -> Workspace:
    shape = _choice(table.get("shape", "disc"), "workspace.shape", where, WorkspaceShape)
    if "resolution" not in table:
        raise SpecError(f"missing key workspace.resolution in {where}")
    res = _number(table["resolution"], "workspace.resolution", where)
    if res <= 0:
        raise SpecError(f"workspace.resolution in {where} must be > 0, got {res}")
    tol = _number(table.get("fivebar_tol", FIVEBAR_TOL), "workspace.fivebar_tol", where)
    if tol < 0:
        raise SpecError(f"workspace.fivebar_tol in {where} must be >= 0, got {tol}")
    disc_keys, box_keys = ("center", "radius"), ("xmin", "xmax", "ymin", "ymax")
    if shape is WorkspaceShape.DISC:
        for k in box_keys:
            if k in table:
                raise SpecError(f"workspace.{k} in {where} applies to shape 'box', not 'disc'")
        for k in disc_keys:
            if k not in table:
                raise SpecError(f"missing key workspace.{k} in {where} (shape 'disc')")
        center = _point(table["center"], "workspace.center", where)
        radius = _number(table["radius"], "workspace.radius", where)
        if radius <= 0:
            raise SpecError(f"workspace.radius in {where} must be > 0, got {radius}")
        ws = Workspace(shape=shape, center=center, radius=radius, resolution=res, fivebar_tol=tol)
    else:
        for k in disc_keys:
            if k in table:
                raise SpecError(f"workspace.{k} in {where} applies to shape 'disc', not 'box'")
        for k in box_keys:
            if k not in table:
                raise SpecError(f"missing key workspace.{k} in {where} (shape 'box')")
        b = tuple(_number(table[k], f"workspace.{k}", where) for k in box_keys)
        if b[0] > b[1]:
            raise SpecError(f"workspace.xmin..xmax in {where} is an empty range [{b[0]}, {b[1]}]")
        if b[2] > b[3]:
            raise SpecError(f"workspace.ymin..ymax in {where} is an empty range [{b[2]}, {b[3]}]")
        ws = Workspace(shape=shape, box=b, resolution=res, fivebar_tol=tol)
    n = len(workspace_points(ws))
    if n > _MAX_POINTS:
        raise SpecError(f"workspace.resolution in {where} gives {n} points (> {_MAX_POINTS})")
    return ws


def _parse_torque(table, where) -> TorqueSettings:
    from .planning import Method

    kw = {}
    if "enabled" in table:
        if not isinstance(table["enabled"], bool):
            raise SpecError(f"torque.enabled in {where} must be true or false, got {table['enabled']!r}")
        kw["enabled"] = table["enabled"]
    if "selected" in table:
        s = table["selected"]
        if isinstance(s, list):
            if not s:
                raise SpecError(f"torque.selected in {where} must not be an empty list")
            kw["selected"] = tuple(_point(p, "torque.selected", where) for p in s)
        else:
            kw["selected"] = _integer(s, "torque.selected", where, minimum=1)
    if "designs" in table:
        kw["designs"] = _choice(table["designs"], "torque.designs", where, Eligibility)
    if "top_k" in table:
        kw["top_k"] = _integer(table["top_k"], "torque.top_k", where, minimum=1)
    if "rank" in table:
        kw["rank"] = _choice(table["rank"], "torque.rank", where, Ranking)
    if "method" in table:
        kw["method"] = _choice(table["method"], "torque.method", where, Method).value
    for k in ("duration", "turns"):
        if k in table:
            kw[k] = _number(table[k], f"torque.{k}", where)
    if kw.get("duration", 1.0) <= 0:
        raise SpecError(f"torque.duration in {where} must be > 0 s, got {kw['duration']}")
    if kw.get("turns", 1.0) == 0:
        raise SpecError(f"torque.turns in {where} must be non-zero")
    if "samples" in table:
        kw["samples"] = _integer(table["samples"], "torque.samples", where, minimum=3)
    if "max_iter" in table:
        kw["max_iter"] = _integer(table["max_iter"], "torque.max_iter", where, minimum=1)
    return TorqueSettings(**kw)


def _parse_slices(table, swept, where) -> tuple:
    if "slices" not in table:
        return ((swept[0], swept[1]),) if len(swept) >= 2 else ()
    s = table["slices"]
    if not isinstance(s, list):
        raise SpecError(f"plots.slices in {where} must be a list of parameter pairs, got {s!r}")
    out = []
    for pair in s:
        if (not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(p, str) for p in pair)
                or pair[0] == pair[1]):
            raise SpecError(f"plots.slices in {where} must hold pairs of two different names, got {pair!r}")
        for p in pair:
            if p not in swept:
                raise SpecError(f"plots.slices in {where} names {p!r}, which is not swept; swept: {list(swept)}")
        out.append(tuple(pair))
    return tuple(out)


# ----------------------------------------------------------------------------------------------
# Designs and workspace points
# ----------------------------------------------------------------------------------------------


def design_row(design: Design) -> np.ndarray:
    """The geometric parameters of a design in :data:`PARAMETERS` order, shape (10,), m."""
    return np.array([design.R, *design.L1, *design.L2, design.xO2, design.xO3, design.yO3], dtype=float)


def make_design(base: Design, row) -> Design:
    """``base`` with its geometric parameters replaced by ``row`` (shape (10,), m)."""
    r = [float(v) for v in row]
    return base.replace(R=r[0], L1=tuple(r[1:4]), L2=tuple(r[4:7]), xO2=r[7], xO3=r[8], yO3=r[9])


def sample_designs(spec: SweepSpec) -> np.ndarray:
    """The designs of a sweep, shape (N, 10) in :data:`PARAMETERS` order (m); deterministic.

    Grid: every combination of ``levels`` evenly spaced values per swept parameter, the first
    swept parameter varying slowest. Random: uniform with ``numpy.random.default_rng(seed)``.
    LHS: ``scipy.stats.qmc.LatinHypercube(d, rng=seed)``. List: the [sample] table.
    """
    base = design_row(spec.base)
    s = spec.sampling
    if s.method is SamplingMethod.LIST:
        n = len(spec.sample[0][1])
        out = np.tile(base, (n, 1))
        for name, vals in spec.sample:
            out[:, PARAMETERS.index(name)] = vals
        return out
    idx = [PARAMETERS.index(n) for n, _, _ in spec.ranges]
    lo = np.array([r[1] for r in spec.ranges])
    hi = np.array([r[2] for r in spec.ranges])
    if s.method is SamplingMethod.GRID:
        levels = dict(s.levels)
        axes = [np.linspace(l, h, levels[n]) for (n, l, h) in spec.ranges]
        if axes:
            mesh = np.meshgrid(*axes, indexing="ij")
            u = np.stack([m.ravel() for m in mesh], -1)
        else:
            u = np.zeros((1, 0))
        out = np.tile(base, (len(u), 1))
        out[:, idx] = u
        return out
    d = len(idx)
    if s.method is SamplingMethod.RANDOM:
        u = np.random.default_rng(s.seed).random((s.n, d))
    else:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=max(d, 1), rng=s.seed).random(s.n)[:, :d]
    out = np.tile(base, (s.n, 1))
    out[:, idx] = lo + u * (hi - lo)
    return out


def workspace_points(ws: Workspace) -> np.ndarray:
    """Points C of the prescribed workspace, shape (P, 2), m (see :class:`Workspace`).

    Examples
    --------
    >>> workspace_points(Workspace(shape=WorkspaceShape.BOX, box=(0, 0.1, 0, 0.05), resolution=0.05)).shape
    (6, 2)
    """
    h = ws.resolution
    if ws.shape is WorkspaceShape.BOX:
        x0, x1, y0, y1 = ws.box
        nx = max(1, math.ceil((x1 - x0) / h - 1e-9) + 1)
        ny = max(1, math.ceil((y1 - y0) / h - 1e-9) + 1)
        X, Y = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
        return np.stack([X.ravel(), Y.ravel()], -1)
    cx, cy = ws.center
    r = ws.radius
    k = math.floor(r / h + 1e-9)
    g = np.arange(-k, k + 1) * h
    X, Y = np.meshgrid(cx + g, cy + g)
    inside = np.hypot(X - cx, Y - cy) <= r * (1 - 1e-12)
    ring = max(8, math.ceil(2 * math.pi * r / h))
    a = 2 * math.pi * np.arange(ring) / ring
    return np.concatenate([np.stack([X[inside], Y[inside]], -1),
                           np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], -1)])


def select_points(points, k: int) -> np.ndarray:
    """k workspace points spread over it: indices, shape (k,), by farthest-point sampling.

    The first is the point nearest the centroid; each next one is the farthest from those chosen
    (ties to the lowest index). The same points serve every design.
    """
    points = np.asarray(points, dtype=float)
    k = min(k, len(points))
    c = points.mean(0)
    chosen = [int(np.argmin(np.hypot(*(points - c).T)))]
    dist = np.hypot(*(points - points[chosen[0]]).T)
    while len(chosen) < k:
        j = int(np.argmax(dist))
        chosen.append(j)
        dist = np.minimum(dist, np.hypot(*(points - points[j]).T))
    return np.array(chosen, dtype=int)


# ----------------------------------------------------------------------------------------------
# Vectorised kernel over designs x points
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PointVerdicts:
    """Per (design, point) results of :func:`evaluate_points`; each field has shape (D, P).

    Attributes
    ----------
    reach : bool
        Legs 1 and 2 reach C strictly inside their annuli (no Type 1 singularity of legs 1, 2).
    fivebar_sine : float
        sin of the angle from A1 C to A2 C (0 where not reached); its sign is the five-bar's
        assembly mode, 0 its Type 2 singularity.
    leg3_margin : float
        min over a platform turn of the distance of |O3 B3| inside (|L13 - L23|, L13 + L23), m
        (``singularities._annulus_margin``).
    type1_margin : float
        min of leg 1, leg 2 (at C) and leg 3 (over the turn) annulus margins, m.
    type1_sine : float
        min |sin| of the elbow angles O_i A_i B_i: legs 1, 2 at C, leg 3 over the turn (0 outside
        an annulus).
    full_rotation : bool
        ``reach & (|fivebar_sine| > fivebar_tol) & (leg3_margin > 0)``.
    """

    reach: np.ndarray
    fivebar_sine: np.ndarray
    leg3_margin: np.ndarray
    type1_margin: np.ndarray
    type1_sine: np.ndarray
    full_rotation: np.ndarray


def _elbow_sine(L1, L2, d):
    """|sin| of the elbow angle of a leg (L1, L2) whose end is at distance d from its base; 0 outside."""
    c = (L1 * L1 + L2 * L2 - d * d) / (2.0 * L1 * L2)
    return np.sqrt(np.clip(1.0 - c * c, 0.0, None))


def evaluate_points(params, points, working=(1, -1, 1), *, fivebar_tol: float = FIVEBAR_TOL) -> PointVerdicts:
    """Full-rotation verdict and singularity margins for every design at every point, vectorised.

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
    PointVerdicts
        Fields of shape (D, P), or (P,) for a single design.

    Notes
    -----
    With d_i = |O_i C|, legs 1 and 2 reach C iff |L1i - L2i| < d_i < L1i + L2i; with C fixed and
    phi turning, |O3 B3| sweeps [|d_3 - R|, d_3 + R], which must lie strictly inside leg 3's
    annulus (the four-bar O3-A3-B3-C is a crank-rocker with the platform as crank). The elbow
    cosine is (L1^2 + L2^2 - d^2) / (2 L1 L2), so leg 3's smallest |sin| over the turn is at one
    end of that interval.
    """
    p = np.asarray(params, dtype=float)
    single = p.ndim == 1
    p = np.atleast_2d(p)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if p.shape[-1] != len(PARAMETERS):
        raise ValueError(f"params must have shape (D, {len(PARAMETERS)}), got {p.shape}")
    col = {n: p[:, k, None] for k, n in enumerate(PARAMETERS)}
    R, xO2, xO3, yO3 = col["R"], col["xO2"], col["xO3"], col["yO3"]
    L1 = [col[f"L1_{i}"] for i in (1, 2, 3)]
    L2 = [col[f"L2_{i}"] for i in (1, 2, 3)]
    x, y = pts[None, :, 0], pts[None, :, 1]
    base = [(0.0, 0.0), (xO2, 0.0)]
    with np.errstate(invalid="ignore", divide="ignore"):
        margins, sines, elbows = [], [], []
        for i in range(2):
            ox, oy = base[i]
            d = np.hypot(x - ox, y - oy)
            lo, hi = np.abs(L1[i] - L2[i]), L1[i] + L2[i]
            m = np.minimum(d - lo, hi - d)
            margins.append(m)
            sines.append(np.where(m > 0, _elbow_sine(L1[i], L2[i], d), 0.0))
            ax, ay, _ = circle_intersection(ox, oy, L1[i], x, y, L2[i], float(working[i]))
            elbows.append((x - ax, y - ay))
        reach = (margins[0] > 0) & (margins[1] > 0)
        (u1x, u1y), (u2x, u2y) = elbows
        s5 = (u1x * u2y - u1y * u2x) / (np.sqrt(u1x * u1x + u1y * u1y) * np.sqrt(u2x * u2x + u2y * u2y))
        s5 = np.where(reach, s5, 0.0)
        d3 = np.hypot(x - xO3, y - yO3)
        lo3, hi3 = np.abs(L1[2] - L2[2]), L1[2] + L2[2]
        dmin, dmax = np.abs(d3 - R), d3 + R
        m3 = np.minimum(dmin - lo3, hi3 - dmax)
        s3 = np.where(m3 > 0, np.minimum(_elbow_sine(L1[2], L2[2], dmin), _elbow_sine(L1[2], L2[2], dmax)), 0.0)
    full = reach & (np.abs(s5) > fivebar_tol) & (m3 > 0)
    out = PointVerdicts(
        reach=reach,
        fivebar_sine=s5,
        leg3_margin=m3,
        type1_margin=np.minimum(np.minimum(margins[0], margins[1]), m3),
        type1_sine=np.minimum(np.minimum(sines[0], sines[1]), s3),
        full_rotation=full,
    )
    if single:
        out = PointVerdicts(**{f.name: getattr(out, f.name)[0] for f in fields(out)})
    return out


_GEOMETRY_COLUMNS = ("design", "n_points", "n_reach", "n_full", "n_mode_pos", "n_mode_neg",
                     "type1_margin", "type1_sine", "fivebar_sine", "leg3_margin")


_BLOCK = 8192
"""Elements (designs x points) per kernel call inside a chunk: the temporaries stay in cache and
under glibc's mmap threshold (a dask.distributed worker sets MALLOC_TRIM_THRESHOLD_, which makes
large temporaries cost page faults); 2-3x faster than one call over a 256 x 1024 chunk."""


def evaluate_chunk(params, points, working, fivebar_tol: float, design_start: int) -> dict:
    """One geometric Dask task: per-design reductions over a block of points.

    Returns a dict of columns, each of shape (D,): ``design`` (global index), point counts
    (``n_points``, ``n_reach``, ``n_full``, ``n_mode_pos`` / ``n_mode_neg``: points in each
    five-bar assembly mode) and minima over the block (``type1_margin``, ``type1_sine``,
    ``fivebar_sine`` = min |sin(A1C, A2C)|, ``leg3_margin``). Sums and minima combine exactly, so
    the assembled table does not depend on the chunking. The kernel runs on sub-blocks of about
    :data:`_BLOCK` elements.
    """
    params = np.atleast_2d(np.asarray(params, dtype=float))
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    D, P = len(params), len(points)
    tol = fivebar_tol
    counts = ("n_reach", "n_full", "n_mode_pos", "n_mode_neg")
    minima = ("type1_margin", "type1_sine", "fivebar_sine", "leg3_margin")
    out = {"design": np.arange(design_start, design_start + D, dtype=np.int64),
           "n_points": np.full(D, P, dtype=np.int64)}
    out.update({c: np.zeros(D, dtype=np.int64) for c in counts})
    out.update({c: np.full(D, np.inf) for c in minima})
    pstep = min(P, _BLOCK)
    dstep = max(1, _BLOCK // max(pstep, 1))
    for a in range(0, D, dstep):
        rows = slice(a, a + dstep)
        for b in range(0, P, pstep):
            v = evaluate_points(params[rows], points[b:b + pstep], working, fivebar_tol=tol)
            s5 = v.fivebar_sine
            out["n_reach"][rows] += v.reach.sum(1)
            out["n_full"][rows] += v.full_rotation.sum(1)
            out["n_mode_pos"][rows] += (v.reach & (s5 > tol)).sum(1)
            out["n_mode_neg"][rows] += (v.reach & (s5 < -tol)).sum(1)
            for c, val in (("type1_margin", v.type1_margin), ("type1_sine", v.type1_sine),
                           ("fivebar_sine", np.abs(s5)), ("leg3_margin", v.leg3_margin)):
                out[c][rows] = np.minimum(out[c][rows], val.min(1))
    return out


_TORQUE_COLUMNS = ("design", "torque_ok", "peak_tau", "peak_tau_1", "peak_tau_2", "peak_tau_3",
                   "peak_tau_point", "torque_unbounded", "torque_error")


def torque_chunk(base: Design, params, indices, selected, settings: TorqueSettings) -> dict:
    """One torque Dask task: the reference turn at every selected point, for each design.

    For each design (row of ``params``, global index in ``indices``) and each selected point C,
    :func:`~decoupled_rrr.planning.plan_turn` plans a turn with C fixed; ``peak_tau_i`` is the max
    over points of ``Plan.peak_tau[i]`` (N m), ``peak_tau`` the max over actuators and
    ``peak_tau_point`` the selected point where it occurs. A plan that fails (``InputError``)
    leaves NaN and the message in ``torque_error``. Also returns ``seconds`` (wall time).
    """
    from .planning import Method, plan_turn

    tic = time.perf_counter()
    n = len(indices)
    out = {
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
                plan = plan_turn(design, C, method=Method(settings.method), duration=settings.duration,
                                 turns=settings.turns, samples=settings.samples, max_iter=settings.max_iter)
                peaks.append(plan.peak_tau)
                unbounded |= bool(plan.unbounded)
        except InputError as exc:
            out["torque_error"][k] = f"{type(exc).__name__}: {exc}"[:300]
            continue
        peaks = np.asarray(peaks)
        per_point = peaks.max(1)
        out["torque_ok"][k] = True
        out["peak_tau"][k] = per_point.max()
        for i in range(3):
            out[f"peak_tau_{i + 1}"][k] = peaks[:, i].max()
        out["peak_tau_point"][k] = int(np.argmax(per_point))
        out["torque_unbounded"][k] = unbounded
    out["seconds"] = time.perf_counter() - tic
    return out


def pareto_front(fraction, peak) -> np.ndarray:
    """Indices of the non-dominated designs (maximise ``fraction``, minimise ``peak``), by peak.

    NaN peaks are ignored. A design is dominated if another has fraction >= and peak <= with one
    of them strict.

    Examples
    --------
    >>> pareto_front([1.0, 0.5, 1.0, 0.8], [3.0, 1.0, 2.0, 2.5]).tolist()
    [1, 2]
    """
    f = np.asarray(fraction, dtype=float)
    t = np.asarray(peak, dtype=float)
    ok = np.flatnonzero(np.isfinite(t))
    order = ok[np.lexsort((ok, -f[ok], t[ok]))]
    front, best = [], -np.inf
    for i in order:
        if f[i] > best:
            front.append(int(i))
            best = f[i]
    return np.array(front, dtype=int)


# ----------------------------------------------------------------------------------------------
# Chunk parts on disk
# ----------------------------------------------------------------------------------------------


def _digest(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        if isinstance(p, np.ndarray):
            h.update(str(p.dtype).encode() + str(p.shape).encode())
            h.update(np.ascontiguousarray(p).tobytes())
        else:
            h.update(json.dumps(p, sort_keys=True, default=str).encode())
        h.update(b"\x00")
    return h.hexdigest()


def _write_part(path: Path, columns: dict, meta: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .files.atomic import atomic_path

    table = pa.table({k: columns[k] for k in columns})
    table = table.replace_schema_metadata({_META_KEY: json.dumps(meta, sort_keys=True).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def _read_part(path: Path, meta: dict, n_rows: int, columns) -> dict | None:
    """The part's columns if it exists, is readable and was written for ``meta``; else None."""
    import pyarrow.parquet as pq

    if not path.is_file():
        return None
    try:
        table = pq.read_table(path)
        found = json.loads((table.schema.metadata or {}).get(_META_KEY, b"null"))
    except Exception:  # noqa: BLE001 - any unreadable part is recomputed
        return None
    if found != json.loads(json.dumps(meta, sort_keys=True)) or table.num_rows != n_rows:
        return None
    if any(c not in table.column_names for c in columns):
        return None
    return {c: table.column(c).to_numpy(zero_copy_only=False) for c in columns}


# ----------------------------------------------------------------------------------------------
# Running tasks on Dask
# ----------------------------------------------------------------------------------------------

_LOCAL = ("processes", "threads", "synchronous")


def _check_scheduler(name: str, what: str) -> str:
    """A local scheduler's name or something shaped like an address (scheme://host:port, host:port)."""
    import re

    if name in _LOCAL or re.fullmatch(r"(\w+://)?[\w.\-\[\]:]+:\d+|\w+://\S+", name):
        return name
    raise InputError(f"{what} must be one of {list(_LOCAL)} or a dask.distributed scheduler address "
                     f"(e.g. tcp://127.0.0.1:8786), got {name!r}")


class _Runner:
    """Runs (key, function, args) tasks on a local Dask scheduler or a distributed client,
    calling ``on_result(key, result)`` in the driver as each finishes."""

    def __init__(self, scheduler: str, workers: int | None):
        self.scheduler = _check_scheduler(scheduler, "the scheduler")
        self.workers = workers
        self.client = None
        self.pool = None
        if scheduler not in _LOCAL:
            try:
                from distributed import Client
            except ImportError as exc:  # pragma: no cover - distributed is a declared extra
                raise InputError(f"--scheduler {scheduler} needs dask.distributed: {exc}") from None
            try:
                self.client = Client(scheduler, timeout="10s", set_as_default=False)
            except Exception as exc:  # noqa: BLE001 - any failure to connect is the user's address
                raise InputError(f"cannot connect to the dask scheduler at {scheduler!r}: {exc}") from None

    @property
    def description(self) -> str:
        if self.client is None:
            return f"local dask scheduler {self.scheduler!r}"
        return f"dask.distributed cluster at {self.scheduler} ({len(self.client.scheduler_info()['workers'])} workers)"

    def _pool(self):
        """One process pool for both stages (dask would otherwise spawn a new one per compute)."""
        if self.pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self.pool = ProcessPoolExecutor(self.workers or os.cpu_count(),
                                            mp_context=multiprocessing.get_context("spawn"))
        return self.pool

    def close(self):
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)
            self.pool = None

    def run(self, tasks, on_result, *, desc: str, total: int, initial: int, quiet: bool):
        import dask
        from tqdm import tqdm

        bar = tqdm(total=total, initial=initial, desc=desc, unit="chunk", disable=quiet, file=sys.stderr,
                   dynamic_ncols=True)
        try:
            if not tasks:
                return
            delayed = [dask.delayed(f, pure=True)(*args, dask_key_name=key) for key, f, args in tasks]
            keys = {key for key, _, _ in tasks}
            if self.client is None:
                from dask.callbacks import Callback

                class _Collect(Callback):
                    def _posttask(self, key, result, dsk, state, worker_id):
                        if key in keys:
                            on_result(key, result)
                            bar.update()

                extra = {"pool": self._pool()} if self.scheduler == "processes" else {"num_workers": self.workers}
                with _Collect():
                    dask.compute(*delayed, scheduler=self.scheduler, **extra)
            else:
                from distributed import as_completed

                futures = self.client.compute(delayed)
                error = None
                for fut in as_completed(futures, loop=self.client.loop):
                    if fut.status == "error":
                        error = error or fut
                        continue
                    on_result(fut.key, fut.result())
                    bar.update()
                    fut.release()
                if error is not None:
                    error.result()  # re-raises the task's exception
        finally:
            bar.close()


# ----------------------------------------------------------------------------------------------
# The sweep
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    complete : bool
        False if the run stopped at ``max_chunks``; then only chunk parts were written.
    table : pandas.DataFrame or None
        One row per design (the content of ``designs.parquet``).
    summary : dict
        The content of ``summary.json`` (or progress counts if incomplete).
    output : Path
    computed, reused : dict
        Chunks computed in this run and reused from earlier runs, per stage.
    """

    complete: bool
    table: object
    summary: dict
    output: Path
    computed: dict
    reused: dict


def run_sweep(spec: SweepSpec, output: str | os.PathLike, *, scheduler: str | None = None, quiet: bool = True,
              max_chunks: int | None = None) -> SweepResult:
    """Run (or resume) a sweep and write its outputs under ``output`` (see the module docstring).

    Parameters
    ----------
    spec : SweepSpec
    output : path
        Output folder; chunk parts go to ``output/chunks``.
    scheduler : str, optional
        ``'processes'``, ``'threads'``, ``'synchronous'`` (local Dask schedulers) or the address of
        a ``dask.distributed`` scheduler; default ``spec.scheduler``.
    quiet : bool
        No progress bars.
    max_chunks : int, optional
        Compute at most this many missing chunks, then stop (``complete=False``); a rerun resumes.
    """
    output = Path(output)
    params = sample_designs(spec)
    points = workspace_points(spec.workspace)
    N, P = len(params), len(points)
    working = tuple(int(s) for s in spec.base.working)
    tol = spec.workspace.fivebar_tol
    budget = [math.inf if max_chunks is None else max_chunks]
    stages = {}

    geom_hash = _digest("geometry", KERNEL_VERSION, params, points, working, tol)
    cd, cp = spec.chunks.designs, spec.chunks.points
    blocks = [(a, min(a + cd, N), b, min(b + cp, P)) for a in range(0, N, cd) for b in range(0, P, cp)]
    geometry = _Stage(
        "geometry", output / "chunks" / f"geometry-{geom_hash[:16]}", geom_hash, _GEOMETRY_COLUMNS,
        items=blocks,
        name=lambda b: f"part-d{b[0]:08d}-{b[1]:08d}-p{b[2]:07d}-{b[3]:07d}.parquet",
        meta=lambda b: {"block": list(b)},
        rows=lambda b: b[1] - b[0],
        task=lambda b: (evaluate_chunk, (params[b[0]:b[1]], points[b[2]:b[3]], working, tol, b[0])),
    )
    if isinstance(spec.torque.selected, tuple):
        selected = np.asarray(spec.torque.selected, dtype=float)
    else:
        selected = points[select_points(points, spec.torque.selected)]

    runner = _Runner(scheduler or spec.scheduler, spec.workers)
    try:
        stages["geometry"] = geometry.run(runner, budget, quiet)
        if not geometry.complete:
            return _incomplete(output, geometry, stages)
        table = _geometry_table(params, _assemble_geometry(geometry.results, N))
        torque_hash = None
        status = np.full(N, "disabled", dtype=object)
        torque = {}
        if spec.torque.enabled:
            chosen, status = _choose_for_torque(spec.torque, table, params, selected, working, tol)
            ts = spec.torque
            torque_hash = _digest("torque", KERNEL_VERSION, geom_hash, design_to_toml(spec.base),
                                  asdict(ts) | {"designs": ts.designs.value, "rank": ts.rank.value}, selected, chosen)
            k = spec.chunks.torque
            groups = [tuple(int(i) for i in chosen[a:a + k]) for a in range(0, len(chosen), k)]
            stage = _Stage(
                "torque", output / "chunks" / f"torque-{torque_hash[:16]}", torque_hash, _TORQUE_COLUMNS,
                items=groups,
                name=lambda g: f"part-{g[0]:08d}-{len(g):04d}.parquet",
                meta=lambda g: {"designs": list(g)},
                rows=len,
                task=lambda g: (torque_chunk, (spec.base, params[list(g)], np.array(g), selected, ts)),
            )
            stages["torque"] = stage.run(runner, budget, quiet)
            if not stage.complete:
                return _incomplete(output, stage, stages)
            torque = stage.results
            status[list(chosen)] = "ok"
        _merge_torque(table, torque, status)
        pf = pareto_front(table["fraction_full_rotation"], table["peak_tau"])
        table["pareto"] = np.isin(np.arange(N), pf)
    finally:
        scheduler_description = runner.description
        runner.close()

    summary = _summary(spec, table, selected, pf, geom_hash, torque_hash, stages, scheduler_description)
    _write_outputs(spec, output, table, points, selected, summary)
    return SweepResult(True, table, summary, output, _counts(stages, "computed"), _counts(stages, "reused"))


class _Stage:
    """A set of chunks, each a Dask task whose result is written as one Parquet part.

    ``items`` are the chunks' descriptions; ``name``, ``meta``, ``rows`` and ``task`` map one to its
    part's file name, its metadata (with the stage's hash added), its number of rows and its
    ``(function, args)``. :meth:`run` reads the valid parts, computes at most ``budget`` missing
    ones and writes each as it finishes.
    """

    def __init__(self, kind, folder: Path, digest: str, columns, *, items, name, meta, rows, task):
        self.kind, self.folder, self.digest, self.columns = kind, folder, digest, columns
        self.items, self.name, self.rows, self.task = list(items), name, rows, task
        self.index = {item: i for i, item in enumerate(self.items)}
        self._meta = meta
        self.results = {}

    def meta(self, item) -> dict:
        return {"kind": self.kind, "hash": self.digest, **self._meta(item)}

    @property
    def complete(self) -> bool:
        return len(self.results) == len(self.items)

    def run(self, runner: "_Runner", budget: list, quiet: bool) -> dict:
        missing = []
        for item in self.items:
            got = _read_part(self.folder / self.name(item), self.meta(item), self.rows(item), self.columns)
            if got is None:
                missing.append(item)
            else:
                self.results[item] = got
        todo = missing[: int(min(len(missing), budget[0]))]
        budget[0] -= len(todo)
        keys = {f"sweep-{self.kind}-{self.digest[:12]}-{self.index[item]}": item for item in todo}
        stats = {"total": len(self.items), "reused": len(self.results), "computed": 0, "task_seconds": 0.0}

        def on_result(key, res):
            item = keys[key]
            stats["task_seconds"] += res.pop("seconds", 0.0)
            _write_part(self.folder / self.name(item), res, self.meta(item))
            self.results[item] = res
            stats["computed"] += 1

        tic = time.perf_counter()
        runner.run([(key, *self.task(item)) for key, item in keys.items()], on_result, desc=f"sweep: {self.kind}",
                   total=len(self.items), initial=len(self.results), quiet=quiet)
        stats["seconds"] = time.perf_counter() - tic
        if self.kind == "geometry":
            evaluated = sum((b[1] - b[0]) * (b[3] - b[2]) for b in todo)
            stats["evaluations"] = evaluated
            stats["evaluations_per_second"] = evaluated / stats["seconds"] if evaluated else None
        return stats


def _counts(stages: dict, what: str) -> dict:
    return {k: stages[k][what] if k in stages else 0 for k in ("geometry", "torque")}


def _incomplete(output, stage: _Stage, stages: dict) -> SweepResult:
    summary = {"complete": False, "stage": stage.kind, "chunks_done": len(stage.results),
               "chunks_total": len(stage.items)}
    return SweepResult(False, None, summary, output, _counts(stages, "computed"), _counts(stages, "reused"))


def _geometry_table(params, geo: dict):
    """The per-design table of the geometric stage (see the module docstring for the columns)."""
    import pandas as pd

    N = len(params)
    table = pd.DataFrame({"design": np.arange(N, dtype=np.int64)})
    for k, name in enumerate(PARAMETERS):
        table[name] = params[:, k]
    table["n_points"] = geo["n_points"]
    table["n_full_rotation"] = geo["n_full"]
    table["fraction_full_rotation"] = geo["n_full"] / geo["n_points"]
    mode_change = (geo["n_mode_pos"] > 0) & (geo["n_mode_neg"] > 0)
    table["all_full_rotation"] = (geo["n_full"] == geo["n_points"]) & ~mode_change
    table["fivebar_mode_change"] = mode_change
    for c in ("type1_margin", "type1_sine", "leg3_margin", "fivebar_sine"):
        table[c] = geo[c]
    return table


def _choose_for_torque(ts: TorqueSettings, table, params, selected, working, tol):
    """Designs to plan (sorted indices) and every design's torque status."""
    N = len(table)
    status = np.full(N, "not eligible", dtype=object)
    if ts.designs is Eligibility.ALL:
        eligible = table["all_full_rotation"].to_numpy()
    else:
        eligible = evaluate_points(params, selected, working, fivebar_tol=tol).full_rotation.all(1)
    idx = np.flatnonzero(eligible)
    order = np.lexsort((idx, -table["type1_margin"].to_numpy()[idx],
                        -table["fraction_full_rotation"].to_numpy()[idx],
                        -table["all_full_rotation"].to_numpy()[idx].astype(int)))
    ranked = idx[order]
    if ts.top_k is not None and len(ranked) > ts.top_k:
        if ts.rank is Ranking.COVERAGE:
            pick = np.arange(ts.top_k)
        else:
            pick = np.unique(np.round(np.linspace(0, len(ranked) - 1, ts.top_k)).astype(int))
        status[ranked] = "not in top-k"
        ranked = ranked[pick]
    return np.sort(ranked), status


def _merge_torque(table, results: dict, status) -> None:
    """Add the torque columns (NaN / -1 / '' for designs without a plan) to the table in place."""
    N = len(table)
    cols = {
        "peak_tau": np.full(N, np.nan), "peak_tau_1": np.full(N, np.nan), "peak_tau_2": np.full(N, np.nan),
        "peak_tau_3": np.full(N, np.nan), "peak_tau_point": np.full(N, -1, dtype=np.int64),
        "torque_unbounded": np.zeros(N, dtype=bool),
    }
    errors = np.full(N, "", dtype=object)
    for res in results.values():
        ids = np.asarray(res["design"], dtype=np.int64)
        for c in cols:
            cols[c][ids] = res[c]
        errors[ids] = list(res["torque_error"])
        status[ids[~np.asarray(res["torque_ok"], dtype=bool)]] = "failed"
    table["torque_status"] = status.astype(str)
    for c, v in cols.items():
        table[c] = v
    table["torque_error"] = errors.astype(str)


def _assemble_geometry(results: dict, N: int) -> dict:
    out = {c: np.zeros(N, dtype=np.int64) for c in ("n_points", "n_reach", "n_full", "n_mode_pos", "n_mode_neg")}
    out.update({c: np.full(N, np.inf) for c in ("type1_margin", "type1_sine", "fivebar_sine", "leg3_margin")})
    for res in results.values():
        ids = np.asarray(res["design"], dtype=np.int64)
        for c in ("n_points", "n_reach", "n_full", "n_mode_pos", "n_mode_neg"):
            np.add.at(out[c], ids, np.asarray(res[c], dtype=np.int64))
        for c in ("type1_margin", "type1_sine", "fivebar_sine", "leg3_margin"):
            np.minimum.at(out[c], ids, np.asarray(res[c], dtype=float))
    return out


def _summary(spec, table, selected, pf, geom_hash, torque_hash, stages, scheduler):
    def row(i):
        r = table.iloc[int(i)]
        return {"design": int(r["design"]), **{p: float(r[p]) for p in PARAMETERS},
                "fraction_full_rotation": float(r["fraction_full_rotation"]),
                "all_full_rotation": bool(r["all_full_rotation"]),
                "type1_margin": float(r["type1_margin"]),
                "peak_tau": None if not np.isfinite(r["peak_tau"]) else float(r["peak_tau"])}

    allf = table["all_full_rotation"].to_numpy()
    tau = table["peak_tau"].to_numpy()
    cand = np.flatnonzero(allf & np.isfinite(tau))
    best = row(cand[np.argmin(tau[cand])]) if len(cand) else None
    status = table["torque_status"].value_counts().to_dict()
    return {
        "complete": True,
        "spec": spec.source,
        "spec_hash": _digest(spec.normalised()),
        "geometry_hash": geom_hash,
        "torque_hash": torque_hash,
        "designs": len(table),
        "workspace_points": int(table["n_points"].iloc[0]) if len(table) else 0,
        "swept_parameters": list(spec.swept),
        "sampling": spec.sampling.method.value,
        "all_full_rotation": int(allf.sum()),
        "fivebar_mode_change": int(table["fivebar_mode_change"].sum()),
        "fraction_full_rotation_mean": float(table["fraction_full_rotation"].mean()),
        "selected_points": np.asarray(selected).tolist(),
        "torque": {
            "enabled": spec.torque.enabled,
            "eligibility": spec.torque.designs.value,
            "top_k": spec.torque.top_k,
            "rank": spec.torque.rank.value,
            "method": spec.torque.method,
            "max_iter": spec.torque.max_iter,
            "status": {str(k): int(v) for k, v in status.items()},
        },
        "best_all_full_rotation": best,
        "pareto": [row(i) for i in pf],
        "chunks": stages,
        "scheduler": scheduler,
        "spec_normalised": spec.normalised(),
    }


def _write_outputs(spec, output: Path, table, points, selected, summary) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .files.atomic import atomic_path, atomic_write_text

    meta = {_META_KEY: json.dumps({"kind": "designs", "geometry_hash": summary["geometry_hash"],
                                   "torque_hash": summary["torque_hash"]}).encode()}
    with atomic_path(output / "designs.parquet") as tmp:
        pq.write_table(pa.Table.from_pandas(table, preserve_index=False).replace_schema_metadata(meta), tmp)
    sel = np.zeros(len(points), dtype=bool)
    for c in np.asarray(selected):
        sel |= np.all(points == c, axis=1)
    with atomic_path(output / "workspace.parquet") as tmp:
        pq.write_table(pa.table({"x": points[:, 0], "y": points[:, 1], "selected": sel}), tmp)
    files = ["designs.parquet", "workspace.parquet"]
    for p, q in spec.slices:
        name = f"slice-{p}-{q}.png"
        _save(plot_slice(spec, table, p, q), output / name)
        files.append(name)
    _save(plot_pareto(table), output / "pareto.png")
    files.append("pareto.png")
    summary["files"] = files + ["summary.json"]
    atomic_write_text(output / "summary.json", json.dumps(summary, indent=2, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _save(fig, path: Path) -> None:
    from .files.atomic import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


# ----------------------------------------------------------------------------------------------
# Plots (matplotlib, no pyplot state: Figure + Agg canvas)
# ----------------------------------------------------------------------------------------------


def _figure(size=(6.4, 4.8)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_slice(spec: SweepSpec, table, p: str, q: str):
    """2-D slice of the solution region over parameters p and q; returns a matplotlib Figure.

    For a grid sampling the other swept parameters are held at the level nearest their base value
    and the axes show ``fraction_full_rotation`` per cell, with designs whose whole workspace has
    full rotation marked by white dots. Other samplings show every design projected on (p, q).
    """
    fig = _figure()
    ax = fig.add_subplot()
    frac = table["fraction_full_rotation"].to_numpy()
    allf = table["all_full_rotation"].to_numpy()
    P, Q = table[p].to_numpy(), table[q].to_numpy()
    if spec.sampling.method is SamplingMethod.GRID:
        keep = np.ones(len(table), dtype=bool)
        fixed = []
        base = design_row(spec.base)
        for name in spec.swept:
            if name in (p, q):
                continue
            vals = np.unique(table[name].to_numpy())
            v = vals[np.argmin(np.abs(vals - base[PARAMETERS.index(name)]))]
            keep &= table[name].to_numpy() == v
            fixed.append(f"{name}={v:.4g}")
        xs, ys = np.unique(P[keep]), np.unique(Q[keep])
        Z = np.full((len(ys), len(xs)), np.nan)
        Z[np.searchsorted(ys, Q[keep]), np.searchsorted(xs, P[keep])] = frac[keep]
        mesh = ax.pcolormesh(xs, ys, Z, shading="nearest", vmin=0.0, vmax=1.0, cmap="viridis")
        sel = keep & allf
        ax.plot(P[sel], Q[sel], "o", mfc="white", mec="black", markersize=5, label="all_full_rotation",
                gid="all-full")
        ax.set_title("slice" + (" at " + ", ".join(fixed) if fixed else ""), fontsize=9)
    else:
        mesh = ax.scatter(P, Q, c=frac, vmin=0.0, vmax=1.0, cmap="viridis", s=12)
        ax.plot(P[allf], Q[allf], "o", mfc="none", mec="red", markersize=6, label="all_full_rotation",
                gid="all-full")
        ax.set_title(f"projection of {len(table)} designs ({spec.sampling.method.value})", fontsize=9)
    fig.colorbar(mesh, ax=ax, label="fraction of workspace with full rotation")
    ax.set_xlabel(f"{p} (m)")
    ax.set_ylabel(f"{q} (m)")
    ax.legend(loc="upper right", fontsize=8)
    return fig


def plot_pareto(table):
    """Workspace fraction with full rotation against peak |tau|, with the Pareto front; a Figure.

    The front is the line with ``gid='pareto'``; every design with a plan is a grey dot. The torque
    axis is logarithmic when the peaks span more than a factor of 20.
    """
    fig = _figure()
    ax = fig.add_subplot()
    tau = table["peak_tau"].to_numpy()
    frac = table["fraction_full_rotation"].to_numpy()
    ok = np.isfinite(tau)
    ax.plot(frac[ok], tau[ok], ".", color="0.6", label="designs with a plan", gid="designs")
    pf = np.flatnonzero(table["pareto"].to_numpy())
    pf = pf[np.argsort(tau[pf], kind="stable")]
    ax.plot(frac[pf], tau[pf], "o-", color="C3", drawstyle="steps-post", label="Pareto front", gid="pareto")
    if not ok.any():
        ax.text(0.5, 0.5, "no design with a computed plan", transform=ax.transAxes, ha="center")
    elif tau[ok].min() > 0 and tau[ok].max() / tau[ok].min() > 20:
        ax.set_yscale("log")  # a near-singular design's peak would squash the others
    ax.set_xlabel("fraction of the workspace with full rotation")
    ax.set_ylabel("peak |tau| over the selected points (N m)")
    ax.legend(fontsize=8)
    return fig


# ----------------------------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------------------------


def add_parser(subparsers) -> None:
    """Register ``decoupled-rrr sweep``."""
    p = subparsers.add_parser(
        "sweep",
        help="design-space sweep on Dask: full rotation over a workspace, Type 1 margins, peak torque",
        description="Evaluate many designs over a prescribed workspace of C (full rotation, singularity "
        "margins, peak torque of a crossing plan), in resumable Dask chunks. Exit codes: 0 done, 2 bad input, "
        "3 stopped by --max-chunks (rerun to resume).",
    )
    p.add_argument("--spec", required=True, type=Path, help="sweep spec (TOML; see examples/sweep.toml)")
    p.add_argument("--output", required=True, type=Path, help="output folder (resumes what it holds)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="dask.distributed scheduler address (tcp://host:8786), or a local scheduler: "
                   "processes (default), threads, synchronous")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--max-chunks", type=int, default=None, metavar="N",
                   help="compute at most N missing chunks, then stop (exit 3); a rerun resumes")
    p.set_defaults(func=run)


def run(args) -> int:
    """CLI entry: load the spec, run the sweep, print a short summary."""
    if args.max_chunks is not None and args.max_chunks < 0:
        raise InputError(f"--max-chunks must be >= 0, got {args.max_chunks}")
    if args.scheduler is not None:
        _check_scheduler(args.scheduler, "--scheduler")
    spec = load_spec(args.spec)
    result = run_sweep(spec, args.output, scheduler=args.scheduler, quiet=args.quiet, max_chunks=args.max_chunks)
    if not result.complete:
        s = result.summary
        print(f"sweep stopped after {sum(result.computed.values())} chunk(s): {s['stage']} stage "
              f"{s['chunks_done']}/{s['chunks_total']}; rerun to resume", file=sys.stderr)
        return 3
    if not args.quiet:
        s = result.summary
        print(f"{s['designs']} designs x {s['workspace_points']} points: {s['all_full_rotation']} with full "
              f"rotation over the whole workspace; torque plans: {s['torque']['status']}")
        if s["best_all_full_rotation"]:
            b = s["best_all_full_rotation"]
            print(f"least peak |tau| among them: design {b['design']}, {b['peak_tau']:.4g} N m")
        print(f"wrote {args.output}/: {', '.join(s['files'])}")
    return 0
