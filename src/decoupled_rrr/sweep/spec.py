"""The sweep spec: :class:`SweepSpec` and its TOML reader (on
:class:`~decoupled_rrr.io.toml_schema.Table`)."""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from ..design import PAPER_DESIGN, PAPER_START_POSE, Design, design_to_toml, load_design
from ..errors import DesignError, InputError
from ..io.json_io import json_ready
from ..io.toml_schema import Table, read_toml
from ..singularities import FIVEBAR_TOL
from .sampling import design_row, make_design, workspace_points, workspace_size
from .settings import (
    MAX_DESIGNS,
    MAX_POINTS,
    PARAMETERS,
    POSITIVE,
    Chunks,
    Eligibility,
    LocalScheduler,
    Ranking,
    Sampling,
    SamplingMethod,
    TorqueSettings,
    Workspace,
    WorkspaceShape,
    check_scheduler,
)

__all__ = ["SpecError", "SweepSpec", "load_spec", "parse_spec"]


class SpecError(InputError):
    """A sweep spec is invalid (names the key and the file)."""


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
    start : tuple of 2 floats
        The start point of C (m; ``[workspace] start``, default the paper's C = (-0.1, 0.45)): its
        five-bar assembly mode is the one a plan that never crosses the five-bar's singularity keeps
        (the columns ``area_full_today`` and ``area_gained_by_crossing``,
        :mod:`~decoupled_rrr.sweep.results`).
    """

    base: Design = PAPER_DESIGN
    ranges: tuple = ()
    sample: tuple | None = None
    sampling: Sampling = field(default_factory=Sampling)
    workspace: Workspace = field(default_factory=Workspace)
    chunks: Chunks = field(default_factory=Chunks)
    torque: TorqueSettings = field(default_factory=TorqueSettings)
    slices: tuple = ()
    scheduler: str = LocalScheduler.PROCESSES.value
    workers: int | None = None
    source: str = "<spec>"
    start: tuple = (float(PAPER_START_POSE[0]), float(PAPER_START_POSE[1]))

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
        return json_ready(d)


_SECTIONS = ("base", "parameters", "sample", "sampling", "workspace", "chunks", "torque", "plots", "run")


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
                        # ymax); resolution (grid step, m); fivebar_tol; max_points
                        # (the most workspace points, default 1000000); start = [x, y]
                        # (C's start point, whose five-bar mode is kept without crossing)
        [chunks]        # designs, points (per geometric task), torque (designs per torque task)
        [torque]        # enabled, selected (int or [[x, y], ...]), designs = "selected" | "all",
                        # top_k, rank = "coverage" | "spread", method, duration, turns,
                        # samples, max_iter
        [plots]         # slices = [["P", "Q"], ...] (swept parameter pairs)
        [run]           # scheduler = "processes" | "threads" | "synchronous" | address; workers
    """
    path = Path(path)
    data = read_toml(path, "sweep spec", SpecError)
    return parse_spec(data, source=str(path), base_dir=path.parent)


def parse_spec(data: dict, *, source: str = "<spec>", base_dir: str | os.PathLike | None = None) -> SweepSpec:
    """Validate a spec given as a dict (the parsed TOML of :func:`load_spec`)."""
    root = Table(data, file=source, error=SpecError)
    root.finish(_SECTIONS)
    tables = {name: root.section(name, required=name == "workspace") for name in _SECTIONS}
    for name in ("sampling", "chunks", "torque", "plots", "run"):  # fixed keys: unknown ones first
        tables[name].finish(_KEYS[name])

    base = _parse_base(tables["base"], source, base_dir)
    base, ranges = _parse_parameters(tables["parameters"], base)
    sample = None
    if root.has("sample"):
        if ranges:
            root.fail(None, "has both parameter ranges and a [sample]; give one of them")
        sample = _parse_sample(tables["sample"])
    sampling = _parse_sampling(tables["sampling"], ranges, sample is not None)
    workspace = _parse_workspace(tables["workspace"])
    start = tuple(tables["workspace"].numbers("start", 2, SweepSpec.start))
    c, default = tables["chunks"], Chunks()
    chunks = Chunks(**{k: c.integer(k, getattr(default, k), minimum=1) for k in _KEYS["chunks"]})
    torque = _parse_torque(tables["torque"])
    swept = tuple(n for n, _ in sample) if sample is not None else tuple(r[0] for r in ranges)
    slices = _parse_slices(tables["plots"], swept)
    r = tables["run"]
    scheduler = r.string("scheduler", LocalScheduler.PROCESSES.value)
    if not scheduler:
        r.fail("scheduler", f"must be a string, got {scheduler!r}")
    check_scheduler(scheduler, f"{r.file}: {r.name('scheduler')}", SpecError)
    workers = r.integer("workers", None, minimum=1)
    return SweepSpec(
        base=base,
        ranges=tuple(ranges),
        sample=sample,
        sampling=sampling,
        workspace=workspace,
        chunks=chunks,
        torque=torque,
        slices=slices,
        scheduler=scheduler,
        workers=workers,
        source=source,
        start=start,
    )


_KEYS = {
    "sampling": ("method", "n", "levels", "seed"),
    "chunks": ("designs", "points", "torque"),
    "torque": tuple(f.name for f in fields(TorqueSettings)),
    "plots": ("slices",),
    "run": ("scheduler", "workers"),
}


def _parse_base(t: Table, source: str, base_dir) -> Design:
    names = [f.name for f in fields(Design) if f.name != "source"]
    t.finish(["design", *names])
    design = PAPER_DESIGN
    file = t.string("design", None)
    if file is not None:
        p = Path(file)
        if not p.is_absolute() and base_dir is not None:
            p = Path(base_dir) / p
        design = load_design(p)
    over = {n: t.raw(n) for n in names if t.has(n)}
    if over:
        try:
            design = Design(**{**{n: getattr(design, n) for n in names}, **over}, source=f"{source} [base]")
        except DesignError as exc:
            raise SpecError(str(exc)) from None
    return design


def _parse_parameters(t: Table, base: Design) -> tuple[Design, list]:
    """``base`` with the fixed parameters set, and the swept ranges in :data:`PARAMETERS` order."""
    t.finish(PARAMETERS)
    fixed, ranges = {}, []
    for name in t.data:
        v = t.raw(name)
        if isinstance(v, list):
            if len(v) != 2:
                t.fail(name, f"must be a range [lo, hi] or a number, got {v!r}")
            lo, hi = t.numbers(name, 2)
            if lo > hi:
                t.fail(name, f"is an empty range [{lo}, {hi}] (lo > hi)")
            if name in POSITIVE and lo <= 0:
                t.fail(name, f"must be > 0 over its range, got [{lo}, {hi}]")
            ranges.append((name, lo, hi))
        else:
            fixed[name] = t.number(name, above=0 if name in POSITIVE else None)
    if fixed:
        row = design_row(base)
        for name, v in fixed.items():
            row[PARAMETERS.index(name)] = v
        base = make_design(base, row)
    ranges.sort(key=lambda r: PARAMETERS.index(r[0]))
    return base, ranges


def _parse_sample(t: Table) -> tuple:
    t.finish(PARAMETERS)
    cols, n = [], None
    for name in t.data:
        vals = tuple(t.numbers(name, min_count=1))
        if name in POSITIVE and min(vals) <= 0:
            t.fail(name, f"must hold values > 0, got {min(vals)}")
        if n is not None and len(vals) != n:
            t.fail(name, f"has {len(vals)} values; the other [sample] lists have {n}")
        n = len(vals)
        cols.append((name, vals))
    if not cols:
        t.fail(None, "is empty")
    cols.sort(key=lambda c: PARAMETERS.index(c[0]))
    return tuple(cols)


def _parse_sampling(t: Table, ranges, has_sample: bool) -> Sampling:
    method = t.choice("method", SamplingMethod, SamplingMethod.LIST if has_sample else SamplingMethod.GRID)
    if has_sample and method is not SamplingMethod.LIST:
        t.fail("method", f"must be 'list' with a [sample] table, got {method.value!r}")
    if method is SamplingMethod.LIST and not has_sample:
        t.fail("method", "= 'list' needs a [sample] table")
    n = None
    if method in (SamplingMethod.RANDOM, SamplingMethod.LHS):
        if not t.has("n"):
            t.fail("n", f"is missing (the number of designs for method {method.value!r})")
        n = t.integer("n", minimum=1, maximum=MAX_DESIGNS)
    elif t.has("n"):
        t.fail("n", f"applies to methods 'random' and 'lhs', not {method.value!r}")
    levels: tuple[tuple[str, int], ...] = ()
    if method is SamplingMethod.GRID:
        names = [r[0] for r in ranges]
        if isinstance(t.raw("levels", 5), dict):
            lv = t.section("levels")
            lv.finish(names)
            per = {k: lv.integer(k, 5, minimum=1) for k in names}
        else:
            one = t.integer("levels", 5, minimum=1)
            per = {k: one for k in names}
        levels = tuple((k, per[k]) for k in names)
        total = math.prod(per.values()) if per else 1
        if total > MAX_DESIGNS:
            t.fail("levels", f"gives {total} designs (> {MAX_DESIGNS})")
    elif t.has("levels"):
        t.fail("levels", f"applies to method 'grid', not {method.value!r}")
    seed = t.integer("seed", 0, minimum=0)
    return Sampling(method=method, n=n, levels=levels, seed=seed)


_DISC_KEYS, _BOX_KEYS = ("center", "radius"), ("xmin", "xmax", "ymin", "ymax")


def _parse_workspace(t: Table) -> Workspace:
    t.finish(("shape", "resolution", "fivebar_tol", "max_points", "start", *_DISC_KEYS, *_BOX_KEYS))
    shape = t.choice("shape", WorkspaceShape, WorkspaceShape.DISC)
    res = t.number("resolution", above=0)
    tol = t.number("fivebar_tol", FIVEBAR_TOL, minimum=0)
    disc = shape is WorkspaceShape.DISC
    mine, other = (_DISC_KEYS, _BOX_KEYS) if disc else (_BOX_KEYS, _DISC_KEYS)
    for k in other:
        if t.has(k):
            t.fail(k, f"applies to shape {'box' if disc else 'disc'!r}, not {shape.value!r}")
    for k in mine:
        if not t.has(k):
            t.fail(k, f"is missing (shape {shape.value!r})")
    if disc:
        center = tuple(t.numbers("center", 2))
        ws = Workspace(
            shape=shape, center=center, radius=t.number("radius", above=0), resolution=res, fivebar_tol=tol
        )
    else:
        b = tuple(t.number(k) for k in _BOX_KEYS)
        if b[0] > b[1]:
            t.fail("xmin", f"> {t.name('xmax')}: [{b[0]}, {b[1]}] is an empty range")
        if b[2] > b[3]:
            t.fail("ymin", f"> {t.name('ymax')}: [{b[2]}, {b[3]}] is an empty range")
        ws = Workspace(shape=shape, box=b, resolution=res, fivebar_tol=tol)
    cap = t.integer("max_points", MAX_POINTS, minimum=1)
    n, exact = workspace_size(ws)  # counted before the grid is built
    if n > 1.05 * cap or (n > cap and exact):
        _too_many(t, res, n, exact, cap)
    if not exact and (n := len(workspace_points(ws))) > cap:
        _too_many(t, res, n, True, cap)
    return ws


def _too_many(t: Table, res: float, n: int, exact: bool, cap: int):
    t.fail(
        "resolution",
        f"= {res:g} m gives {'' if exact else 'about '}{n:,} workspace points, more than the limit "
        f"of {cap:,}: use a coarser resolution, or raise {t.name('max_points')} if you have the memory "
        "and time",
    )


def _parse_torque(t: Table) -> TorqueSettings:
    from ..planning import Method

    d = TorqueSettings()
    enabled = t.boolean("enabled", d.enabled)
    if isinstance(t.raw("selected", None), list):
        selected = tuple(tuple(p) for p in t.points("selected", min_count=1))
    else:
        selected = t.integer("selected", d.selected, minimum=1)
    designs = t.choice("designs", Eligibility, d.designs)
    top_k = t.integer("top_k", d.top_k, minimum=1)
    rank = t.choice("rank", Ranking, d.rank)
    method = t.choice("method", Method, None)
    duration = t.number("duration", d.duration, above=0)
    turns = t.number("turns", d.turns)
    if turns == 0:
        t.fail("turns", "must be non-zero")
    return TorqueSettings(
        enabled=enabled,
        selected=selected,
        designs=designs,
        top_k=top_k,
        rank=rank,
        method=d.method if method is None else method.value,
        duration=duration,
        turns=turns,
        samples=t.integer("samples", d.samples, minimum=3),
        max_iter=t.integer("max_iter", d.max_iter, minimum=1),
    )


def _parse_slices(t: Table, swept) -> tuple:
    if not t.has("slices"):
        return ((swept[0], swept[1]),) if len(swept) >= 2 else ()
    s = t.raw("slices")
    if not isinstance(s, list):
        t.fail("slices", f"must be a list of parameter pairs, got {s!r}")
    out = []
    for pair in s:
        if (
            not isinstance(pair, list)
            or len(pair) != 2
            or not all(isinstance(p, str) for p in pair)
            or pair[0] == pair[1]
        ):
            t.fail("slices", f"must hold pairs of two different names, got {pair!r}")
        for p in pair:
            if p not in swept:
                t.fail("slices", f"names {p!r}, which is not swept; swept: {list(swept)}")
        out.append(tuple(pair))
    return tuple(out)
