"""The design of a 3-RRR decoupled planar robot: geometry, masses, working modes.

A :class:`Design` is a frozen description in SI units (m, kg, kg m^2, rad); nothing computed is
stored in it. :data:`PAPER_DESIGN` is the robot of the seed paper's Section 3.2 and
:data:`PAPER_START_POSE` its start pose.

References
----------
Briot, Arakelian, Chablat, Wenger, "Optimal force generation of 3-RRR decoupled planar robots for
ensuring unlimited platform rotation", RoManSy 19 (2012), Section 3.2 (parameters taken there from
Chablat et al., ARK 2012).

Examples
--------
>>> d = Design()
>>> d.R, d.L1, d.xO3
(0.1, (0.33, 0.33, 0.33), 0.05)
>>> d.base.shape
(3, 2)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import DesignError
from .io.atomic import atomic_write_text
from .io.toml_schema import Table, read_toml

__all__ = [
    "Design",
    "PAPER_DESIGN",
    "PAPER_START_POSE",
    "load_design",
    "save_design",
    "design_to_toml",
    "MIN_LENGTH",
]

_TRIPLES = ("L1", "L2", "m1", "m2", "I1", "I2", "r1", "r2")
_SECTIONS = {
    "geometry": ("R", "L1", "L2", "xO2", "xO3", "yO3"),
    "mass": ("m1", "m2", "I1", "I2", "r1", "r2", "mp", "Ip", "rp"),
    "modes": ("working",),
}


def _triple(value):
    return tuple(float(v) for v in value)


@dataclass(frozen=True)
class Design:
    """A 3-RRR decoupled robot (Fig. 1a of the paper). All fields in SI units.

    Legs 1 and 2 (O_i A_i B_i with B_1 = B_2 = C) form the five-bar loop that places C; leg 3
    (O_3 A_3 B_3) with the platform C B_3 sets phi. Defaults are the paper's Section 3.2.

    Attributes
    ----------
    R : float
        |C B3|, platform length, m.
    L1, L2 : tuple of 3 float
        |O_i A_i| and |A_i B_i| for legs 1..3, m.
    xO2 : float
        O2 = (xO2, 0), m; O1 = (0, 0) and x0 points from O1 to O2, so xO2 > 0.
    xO3, yO3 : float
        O3 = (xO3, yO3), m.
    m1, m2 : tuple of 3 float
        Masses of links O_i A_i and A_i B_i, kg.
    I1, I2 : tuple of 3 float
        Axial moments of inertia of those links about their own centres of mass, kg m^2.
    r1, r2 : tuple of 3 float
        Centre-of-mass ratios: O_i S_1i = r1_i L1_i, A_i S_2i = r2_i L2_i, in [0, 1].
    mp : float
        Platform mass, kg.
    Ip : float
        Platform axial moment of inertia about C, kg m^2.
    rp : float
        C S_p = rp R, in [0, 1].
    working : tuple of 3 int
        Working mode of each leg, +1 or -1: +1 when A_i lies on the left of the directed line
        O_i -> B_i (``docs/conventions.md``). Default (1, -1, 1): the five-bar's elbows point
        outwards and leg 3 is in the mode whose singular angles match the paper's printed
        polynomial coefficients.
    """

    R: float = 0.1
    L1: tuple = (0.33, 0.33, 0.33)
    L2: tuple = (0.33, 0.33, 0.33)
    xO2: float = 0.1
    xO3: float = 0.05
    yO3: float = 0.6
    m1: tuple = (1.0, 1.0, 1.0)
    m2: tuple = (1.0, 1.0, 1.0)
    I1: tuple = (0.009, 0.009, 0.009)
    I2: tuple = (0.009, 0.009, 0.009)
    r1: tuple = (0.5, 0.5, 0.5)
    r2: tuple = (0.5, 0.5, 0.5)
    mp: float = 0.5
    Ip: float = 0.0017
    rp: float = 0.5
    working: tuple = (1, -1, 1)
    source: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        where = f" in {self.source}" if self.source else ""
        for f in fields(self):
            if f.name in ("source", "working"):
                continue
            v = getattr(self, f.name)
            if f.name in _TRIPLES:
                if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 3:
                    raise DesignError(
                        f"design field {f.name!r}{where} must be a list of 3 numbers, got {v!r}"
                    )
                vals = []
                for k, x in enumerate(v):
                    vals.append(_number(f"{f.name}[{k}] (leg {k + 1})", x, where))
                object.__setattr__(self, f.name, tuple(vals))
            else:
                object.__setattr__(self, f.name, _number(f.name, v, where))
        w = self.working
        if isinstance(w, (str, bytes)) or not hasattr(w, "__len__") or len(w) != 3:
            raise DesignError(
                f"design field 'working'{where} must be a list of 3 signs (+1 or -1), got {w!r}"
            )
        ww = []
        for k, s in enumerate(w):
            if isinstance(s, bool) or s not in (1, -1):
                raise DesignError(
                    f"design field 'working[{k}]' (leg {k + 1}){where} must be +1 or -1, got {s!r}"
                )
            ww.append(int(s))
        object.__setattr__(self, "working", tuple(ww))
        for name, (lo, hi, unit, strict) in _RANGES.items():
            for key in _expand(name):
                v = self._get(key)
                why = _out_of_range(v, lo, hi, unit, strict)
                if why:
                    raise DesignError(f"design field {key!r}{where} must be {why}, got {v:g}")
        if self.Ip_com < -1e-15:  # so that every engine (MuJoCo, Pinocchio) has a rigid platform
            raise DesignError(
                f"design fields 'Ip', 'mp', 'rp', 'R'{where}: the platform's inertia about C, "
                f"Ip = {self.Ip:.6g} kg m^2, is below mp (rp R)^2 = {self.Ip - self.Ip_com:.6g} kg m^2, "
                "the inertia of its mass alone at C S_p = rp R; no rigid body has that (its inertia about "
                "its "
                "own centre of mass would be negative): raise Ip or lower mp, rp or R"
            )

    def _get(self, name: str) -> float:
        if "[" in name:
            base, k = name[:-1].split("[")
            return getattr(self, base)[int(k)]
        return getattr(self, name)

    # --- derived arrays (computed on request, never stored) -----------------------------------
    @property
    def base(self) -> np.ndarray:
        """Base joints O_1, O_2, O_3, shape (3, 2), m."""
        return np.array([[0.0, 0.0], [self.xO2, 0.0], [self.xO3, self.yO3]])

    @property
    def lengths(self) -> tuple[np.ndarray, np.ndarray]:
        """(L1, L2) as arrays of shape (3,), m."""
        return np.asarray(self.L1), np.asarray(self.L2)

    @property
    def Ip_com(self) -> float:
        """The platform's axial inertia about its own centre of mass S_p (kg m^2): Ip - mp (rp R)^2
        (``Ip`` is about C, and C S_p = rp R); >= 0 for a design (to 1e-15), as a rigid body's.

        >>> round(PAPER_DESIGN.Ip_com, 12)  # 0.0017 - 0.5 (0.5 * 0.1)^2
        0.00045
        """
        return self.Ip - self.mp * (self.rp * self.R) ** 2

    def replace(self, *, Ip_com: float | None = None, **changes: Any) -> Design:
        """A copy with some fields changed (validated again).

        With ``Ip_com`` (kg m^2) the platform gets that inertia about its centre of mass: its ``Ip``
        about C is rebuilt, Ip = Ip_com + mp (rp R)^2, with the copy's mp, rp and R.

        >>> d = PAPER_DESIGN.replace(R=0.08, Ip_com=PAPER_DESIGN.Ip_com)
        >>> round(d.Ip, 12), round(d.Ip_com, 12)  # the same body, C farther from its centre of mass
        (0.00125, 0.00045)
        """
        if Ip_com is not None:
            mp, rp, R = (changes.get(k, getattr(self, k)) for k in ("mp", "rp", "R"))
            changes["Ip"] = Ip_com + mp * (rp * R) ** 2
        return replace(self, **changes)


MAX_LENGTH = 1e3
"""Largest length or base coordinate of a design (m): far beyond any robot, far from overflow."""
MIN_LENGTH = 1e-6
"""Smallest link length (m)."""
MAX_MASS = 1e6
"""Largest mass (kg)."""
MIN_MASS = 1e-12
"""Smallest mass (kg): MuJoCo needs every moving body to have more than 1e-15 kg."""
MAX_INERTIA = MAX_MASS * MAX_LENGTH**2
"""Largest moment of inertia (kg m^2)."""

_RANGES = {  # name: (low, high, unit, low is strict); every value is bounded so that no computation overflows
    "R": (MIN_LENGTH, MAX_LENGTH, "m", False),
    "L1": (MIN_LENGTH, MAX_LENGTH, "m", False),
    "L2": (MIN_LENGTH, MAX_LENGTH, "m", False),
    "xO2": (0.0, MAX_LENGTH, "m", True),
    "xO3": (-MAX_LENGTH, MAX_LENGTH, "m", False),
    "yO3": (-MAX_LENGTH, MAX_LENGTH, "m", False),
    "m1": (MIN_MASS, MAX_MASS, "kg", False),
    "m2": (MIN_MASS, MAX_MASS, "kg", False),
    "mp": (MIN_MASS, MAX_MASS, "kg", False),
    "I1": (0.0, MAX_INERTIA, "kg m^2", False),
    "I2": (0.0, MAX_INERTIA, "kg m^2", False),
    "Ip": (0.0, MAX_INERTIA, "kg m^2", False),
    "r1": (0.0, 1.0, "", False),
    "r2": (0.0, 1.0, "", False),
    "rp": (0.0, 1.0, "", False),
}


def _out_of_range(v: float, lo: float, hi: float, unit: str, strict: bool) -> str:
    """Why v is outside its range (lo, hi] or [lo, hi], in words; '' when it is inside."""
    u = f" {unit}" if unit else ""
    if hi == 1.0 and not unit:
        return "in [0, 1]" if not 0.0 <= v <= 1.0 else ""
    if strict and v <= lo or not strict and lo == 0.0 and v < 0.0:
        return f"> {lo:g}{u}" if strict else f">= 0{u}"
    if lo > 0.0 and v <= 0.0:
        return f"> 0 (at least {lo:g}{u})"
    if v < lo:
        return f">= {lo:g}{u}"
    if v > hi:
        return f"<= {hi:g}{u} (the bound that keeps every computation of the model far from overflow)"
    return ""


def _expand(name: str) -> list[str]:
    return [f"{name}[{k}]" for k in range(3)] if name in _TRIPLES else [name]


def _number(name: str, x, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise DesignError(f"design field {name!r}{where} must be a number, got {x!r}")
    x = float(x)
    if not math.isfinite(x):
        raise DesignError(f"design field {name!r}{where} must be finite, got {x!r}")
    return x


PAPER_DESIGN = Design()
"""The robot of the paper's Section 3.2."""

PAPER_START_POSE = np.array([-0.1, 0.45, math.pi / 2])
"""x(t0) = [x, y, phi] = [-0.1 m, 0.45 m, 90 deg] (Section 3.2)."""


def load_design(path: str | os.PathLike) -> Design:
    """Read a design from a TOML file in the layout of ``docs/conventions.md``.

    Sections ``[geometry]`` and ``[mass]`` are required, ``[modes]`` optional. An unknown key, a
    missing key, a wrong type or a list of the wrong length raises :class:`DesignError` naming the
    key and the file.
    """
    path = Path(path)
    root = Table(read_toml(path, "design file", DesignError), file=path, error=DesignError)
    kwargs = {}
    for section, keys in _SECTIONS.items():
        table = root.section(section, required=section != "modes")
        if section == "modes" and not root.has("modes"):
            continue
        kwargs.update({key: table.raw(key) for key in keys})
        table.finish()
    root.finish()
    return Design(**kwargs, source=str(path))


_MEANING = {  # field: (unit, meaning), the comments of design_to_toml(comments=True)
    "R": ("m", "platform length |C B3|"),
    "L1": ("m", "proximal link lengths |O_i A_i|, legs 1, 2, 3"),
    "L2": ("m", "distal link lengths |A_i B_i|, with B1 = B2 = C"),
    "xO2": ("m", "O2 = (xO2, 0); O1 = (0, 0) and x0 points from O1 to O2 (> 0)"),
    "xO3": ("m", "x of O3, the base joint of leg 3"),
    "yO3": ("m", "y of O3"),
    "m1": ("kg", "masses of the links O_i A_i"),
    "m2": ("kg", "masses of the links A_i B_i"),
    "I1": ("kg m^2", "axial inertias of the links O_i A_i about their own centres of mass"),
    "I2": ("kg m^2", "axial inertias of the links A_i B_i about their own centres of mass"),
    "r1": ("1", "centres of mass O_i S_1i = r1_i L1_i, in [0, 1]"),
    "r2": ("1", "centres of mass A_i S_2i = r2_i L2_i, in [0, 1]"),
    "mp": ("kg", "platform mass"),
    "Ip": ("kg m^2", "platform axial inertia about C (>= mp (rp R)^2)"),
    "rp": ("1", "platform centre of mass C S_p = rp R, in [0, 1]"),
    "working": ("sign", "working mode per leg, +1 when A_i is left of O_i -> B_i (docs/conventions.md)"),
}


_PLAIN = {  # field: (the comment of the plain file, the spaces before it), its layout of issue 2
    "R": ("|C B3|", 21),
    "L1": ("|O_i A_i|, legs 1..3", 8),
    "L2": ("|A_i B_i|, with B1 = B2 = C", 8),
    "m1": ("kg, links O_i A_i", 8),
    "m2": ("kg, links A_i B_i", 8),
    "I1": ("kg m^2, about each link's own centre of mass", 2),
    "r1": ("O_i S_1i = r1 * L1", 8),
    "r2": ("A_i S_2i = r2 * L2", 8),
    "mp": ("kg", 20),
    "Ip": ("kg m^2, about C", 18),
    "rp": ("C S_p = rp * R", 20),
    "working": ("+1: A_i on the left of O_i -> B_i", 8),
}
_PLAIN_SECTIONS = {"geometry": "                  # metres; O1 = (0, 0), O2 = (xO2, 0), O3 = (xO3, yO3)"}


def design_to_toml(design: Design, *, comments: bool = False) -> str:
    """The TOML text of a design, in the documented layout; with ``comments`` a header and every
    field commented with its unit and meaning (``decoupled-rrr design --template``). Either reads
    back (:func:`load_design`) to the same design.

    >>> print(design_to_toml(PAPER_DESIGN).splitlines()[1])
    R = 0.1                     # |C B3|
    """
    d = design
    lines = []
    if comments:
        paper = all(
            np.array_equal(np.asarray(getattr(d, f)), np.asarray(getattr(PAPER_DESIGN, f))) for f in _MEANING
        )
        lines += [
            "# A 3-RRR decoupled robot (Briot et al., RoManSy 2012, Fig. 1a), SI units: read by --design "
            "FILE.",
            "# Every field is required"
            + ("; the values below are the paper's Section 3.2 (edit them)." if paper else "."),
        ]
    for section, names in _SECTIONS.items():
        lines.append(f"\n[{section}]" if comments else f"[{section}]{_PLAIN_SECTIONS.get(section, '')}")
        for name in names:
            v = getattr(d, name)
            if name == "working":
                text = f"{name} = [{', '.join(str(s) for s in v)}]"
            elif name in _TRIPLES:
                text = f"{name} = [{', '.join(repr(float(x)) for x in v)}]"
            else:
                text = f"{name} = {float(v)!r}"
            if comments:
                unit, meaning = _MEANING[name]
                lines.append(f"{text:<36} # {unit}: {meaning}")
            else:
                note, pad = _PLAIN.get(name, ("", 0))
                lines.append(text + (" " * pad + "# " + note if note else ""))
    return "\n".join(lines) + "\n"


def save_design(design: Design, path: str | os.PathLike) -> None:
    """Write a design as TOML, atomically (a temporary file renamed into place)."""
    atomic_write_text(path, design_to_toml(design))
