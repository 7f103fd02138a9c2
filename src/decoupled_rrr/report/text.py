"""Numbers as a reader reads them: the report's formatting filters.

Prose rounds (three significant digits, angles to 0.1 deg, times to 1 ms) and tables keep what a
comparison needs; summary.json keeps every digit. Every formatter writes a true minus sign
(U+2212), never "-0" or "−0.000" (a value that rounds to zero is 0), never a Python repr
(True/None/nan): booleans are yes/no, a missing value is "–", infinity is ∞.

>>> num(-0.00004), num(12.3456), fix(-0.0004, 3), deg(-91.1695, 2), pct(-0.00002), pct(0.5347)
('−4 × 10⁻⁵', '12.3', '0.000', '−91.17°', '−0.002 %', '53 %')
>>> num(-1.09139e-11, zero=1e-9), num(None), num(True), num(float("inf"))
('0', '–', 'yes', '∞')
"""

from __future__ import annotations

import math

from ..figures.svg import number

__all__ = ["num", "fix", "deg", "pct", "seconds", "nums", "FILTERS"]


def _special(x):
    if x is None:
        return "–"
    if isinstance(x, bool) or type(x).__name__ == "bool_":
        return "yes" if x else "no"
    x = float(x)
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return None


def num(x, sig: int = 3, *, zero: float = 5e-13) -> str:
    """``x`` to ``sig`` significant digits; |x| < ``zero`` is 0."""
    s = _special(x)
    if s is not None:
        return s
    return "0" if abs(float(x)) < zero else number(float(x), sig)


def fix(x, decimals: int = 3) -> str:
    """``x`` with a fixed number of decimals (times, angles), true minus, no negative zero."""
    s = _special(x)
    if s is not None:
        return s
    s = f"{float(x):.{decimals}f}"
    if s.startswith("-"):
        s = s[1:] if float(s) == 0 else "−" + s[1:]
    return s


def deg(x, decimals: int = 1) -> str:
    """An angle in degrees: ``fix`` and the degree sign."""
    s = fix(x, decimals)
    return s if s == "–" else s + "°"


def seconds(x) -> str:
    """A time to the millisecond, with its unit."""
    return fix(x, 3) + " s"


def pct(x, sig: int = 2) -> str:
    """A fraction as a percentage: 0.5347 -> "53 %" (at least ``sig`` significant digits)."""
    s = _special(x)
    if s is not None:
        return s
    v = 100.0 * float(x)
    return ("0" if abs(v) < 5e-13 else number(v, max(sig, 2 if abs(v) >= 1 else 1))) + " %"


def nums(values, sig: int = 3, unit: str = "") -> str:
    """Values joined by ", ", each with ``unit``."""
    return ", ".join(num(v, sig) + unit for v in values)


FILTERS = {"num": num, "fix": fix, "deg": deg, "pct": pct, "seconds": seconds, "nums": nums}
"""The template's filters."""
