"""Errors raised for bad input. Each names what is wrong and where.

All derive from :class:`InputError` (a :class:`ValueError`), which the command line turns into a
one-line message and exit code 2.
"""

from __future__ import annotations

__all__ = [
    "InputError",
    "DesignError",
    "UnreachableError",
    "SingularityError",
    "SingularityWarning",
    "PlanWarning",
]


class InputError(ValueError):
    """Bad input: a design field, a file line, an unreachable pose, an unplannable spec."""


class DesignError(InputError):
    """A design field is missing, of the wrong type or out of range (names the field and file)."""


class UnreachableError(InputError):
    """A pose is outside the workspace of a leg (names the leg and the sample).

    Attributes
    ----------
    leg : int
        Leg number, 1..3.
    sample : int or None
        Index of the first offending sample along the leading axis, ``None`` for a single pose.
    """

    def __init__(self, message: str, *, leg: int, sample: int | None):
        super().__init__(message)
        self.leg = leg
        self.sample = sample


class SingularityError(InputError):
    """A motion meets a singularity it cannot cross (names the sample or the time)."""


class SingularityWarning(UserWarning):
    """Torques are infinite at some samples (a singularity the motion cannot cross); names the first."""


class PlanWarning(UserWarning):
    """A plan is made, but something in it needs the user's attention (names the cause and where)."""
