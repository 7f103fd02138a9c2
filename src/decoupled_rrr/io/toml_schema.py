"""The one reader of TOML input files (design, motion spec, sweep spec, robustness spec).

:func:`read_toml` parses a file; :class:`Table` reads one table of it key by key, checking each
value's type and range, and :meth:`Table.finish` rejects keys nobody read. Every error is one
:class:`~decoupled_rrr.errors.InputError` (or the caller's subclass) that names the key with its
section (``optimal.min_segment``) and the file.

Examples
--------
>>> t = Table({"phi": {"turns": 2}}, file="spec.toml")
>>> t.section("phi").number("turns")
2.0
>>> t.section("phi").number("start_deg", 90.0)
90.0
>>> Table({"start_deg": 90}, file="spec.toml").angle("start")  # radians, from either unit
1.5707963267948966
>>> Table({"arc": 90}, file="s.toml").angle("arc")
Traceback (most recent call last):
...
decoupled_rrr.errors.InputError: s.toml: arc has no unit: write arc_deg = 90 (degrees) or arc_rad = 90 (rad)
>>> Table({"samples": 3.5}, file="spec.toml").integer("samples")
Traceback (most recent call last):
...
decoupled_rrr.errors.InputError: spec.toml: samples must be an integer, got 3.5
"""

from __future__ import annotations

import enum
import math
import os
import tomllib
from pathlib import Path

from .. import checks
from ..errors import InputError

__all__ = ["read_toml", "parse_toml", "Table", "REQUIRED"]

REQUIRED = object()
"""Default meaning "the key must be present"."""


def read_toml(path: str | os.PathLike, what: str, error: type[InputError] = InputError) -> dict:
    """Parse a TOML file; an unreadable, non-UTF-8 or invalid file raises ``error`` naming ``what``
    and the path."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {path} is not UTF-8 text (byte {exc.start}); TOML files must be UTF-8") from None
    return parse_toml(text, f"{what} {path}", error)


def parse_toml(text: str, what: str, error: type[InputError] = InputError) -> dict:
    """Parse TOML text; invalid TOML raises ``error`` naming ``what`` (``"robot file my.toml"``).

    >>> parse_toml('name = "five-bar"', "a robot file")
    {'name': 'five-bar'}
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} is not valid TOML: {exc}") from None


_is_number = checks.is_number


class Table:
    """One table of a TOML document, read key by key.

    Parameters
    ----------
    data : dict
        The table's contents.
    file : str or Path
        The file it came from (named in every message).
    section : str
        Its dotted name ('' for the document's root).
    error : type of InputError
        The exception raised.
    """

    def __init__(self, data: dict, *, file, section: str = "", error: type[InputError] = InputError):
        self.data, self.file, self.where, self.error = data, str(file), section, error
        self._read: set[str] = set()

    # --- naming -------------------------------------------------------------------------------
    def name(self, key: str) -> str:
        """The dotted name of ``key`` in this table."""
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str | None, message: str):
        """Raise this table's error: ``FILE: SECTION.KEY message``."""
        what = self.name(key) if key is not None else (f"[{self.where}]" if self.where else "the file")
        raise self.error(f"{self.file}: {what} {message}")

    # --- values -------------------------------------------------------------------------------
    def has(self, key: str) -> bool:
        """Whether the table holds ``key`` (the key is not marked as read)."""
        return key in self.data

    def raw(self, key: str, default=REQUIRED):
        """The value as parsed, unchecked (marks the key as read)."""
        self._read.add(key)
        if key not in self.data:
            if default is REQUIRED:
                self.fail(key, "is missing")
            return default
        return self.data[key]

    def _get(self, key: str, default):
        """(True, value) for a present key, else (False, default); a missing required key fails."""
        found = key in self.data
        return found, self.raw(key, default)

    def _check(self, check, key, v, **kw):
        try:
            return check(self.name(key), v, error=self.error, **kw)
        except InputError as exc:
            raise self.error(f"{self.file}: {exc}") from None

    def number(self, key: str, default=REQUIRED, *, minimum=None, maximum=None, above=None, below=None):
        """A finite number as float, optionally within bounds (``above``/``below`` strict)."""
        found, v = self._get(key, default)
        if not found:
            return v
        return self._check(checks.number, key, v, minimum=minimum, maximum=maximum, above=above, below=below)

    def angle(self, key: str, default=REQUIRED, *, limit: float | None = None) -> float:
        """An angle in radians, given as ``KEY_deg`` (degrees) or ``KEY_rad`` (radians): exactly one
        of them; both, or a bare ``KEY`` (no unit), is refused naming the file and the key.

        ``default`` (rad) applies when neither is given; ``limit`` bounds |angle| (rad).
        """
        deg, rad = f"{key}_deg", f"{key}_rad"
        self._read.update((key, deg, rad))
        if key in self.data:
            v = self.data[key]
            self.fail(key, f"has no unit: write {deg} = {v!r} (degrees) or {rad} = {v!r} (rad)")
        if deg in self.data and rad in self.data:
            self.fail(deg, f"and {self.name(rad)} are both given; give the angle once, in one unit")
        if deg in self.data:
            bound = {} if limit is None else {"minimum": -math.degrees(limit), "maximum": math.degrees(limit)}
            return math.radians(self.number(deg, **bound))
        if rad in self.data:
            return self.number(rad, **({} if limit is None else {"minimum": -limit, "maximum": limit}))
        if default is REQUIRED:
            self.fail(deg, f"(or {self.name(rad)}) is missing")
        return default

    def integer(self, key: str, default=REQUIRED, *, minimum=None, maximum=None):
        """An integer, optionally within [minimum, maximum]."""
        found, v = self._get(key, default)
        if not found:
            return v
        return self._check(checks.integer, key, v, minimum=minimum, maximum=maximum)

    def _typed(self, key: str, default, kind: type, words: str):
        found, v = self._get(key, default)
        if found and not isinstance(v, kind):
            self.fail(key, f"must be {words}, got {v!r}")
        return v

    def boolean(self, key: str, default=REQUIRED):
        """true or false."""
        return self._typed(key, default, bool, "true or false")

    def string(self, key: str, default=REQUIRED):
        """A string."""
        return self._typed(key, default, str, "a string")

    def choice(self, key: str, kind: type[enum.Enum], default=REQUIRED):
        """A member of the enum ``kind`` given by its value."""
        found, v = self._get(key, default)
        if not found:
            return v
        values = [m.value for m in kind]
        if v not in values:
            self.fail(key, f"must be one of {values}, got {v!r}")
        return kind(v)

    def numbers(self, key: str, n: int | None = None, default=REQUIRED, *, min_count: int = 0):
        """A list of finite numbers (exactly ``n`` of them, or at least ``min_count``), as floats."""
        found, v = self._get(key, default)
        if not found:
            return v
        if not isinstance(v, list):
            self.fail(key, f"must be a list of {n or 'some'} numbers, got {v!r}")
        return list(self._check(checks.vector, key, v, n=n, min_count=min_count))

    def points(self, key: str, default=REQUIRED, *, min_count: int = 2):
        """A list of at least ``min_count`` [x, y] points, as lists of floats."""
        found, v = self._get(key, default)
        if not found:
            return v
        if (
            not isinstance(v, list)
            or len(v) < min_count
            or not all(
                isinstance(p, list) and len(p) == 2 and all(_is_number(x) and math.isfinite(x) for x in p)
                for p in v
            )
        ):
            self.fail(key, f"must be a list of at least {min_count} [x, y] points, got {v!r}")
        return [[float(x) for x in p] for p in v]

    # --- structure ----------------------------------------------------------------------------
    def section(self, key: str, *, required: bool = False) -> Table:
        """The sub-table ``key`` (an empty one when absent and not required)."""
        self._read.add(key)
        if key not in self.data and required:
            raise self.error(f"{self.file}: missing section [{self.name(key)}]")
        v = self.data.get(key, {})
        if not isinstance(v, dict):
            raise self.error(f"{self.file}: [{self.name(key)}] must be a table, got {v!r}")
        return Table(v, file=self.file, section=self.name(key), error=self.error)

    def finish(self, allowed=None) -> None:
        """Reject keys that were not read (or are not in ``allowed``), naming them and what is known."""
        known = set(self._read if allowed is None else allowed)
        extra = [k for k in self.data if k not in known]
        if extra:
            kind = "section" if isinstance(self.data[extra[0]], dict) else "key"
            name = (
                f"[{self.name(extra[0])}]"
                if kind == "section"
                else (self.name(extra[0]) if self.where else repr(extra[0]))
            )
            raise self.error(f"{self.file}: unknown {kind} {name}; expected one of {sorted(known)}")
