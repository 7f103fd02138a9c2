"""Trajectory container: platform motion sampled in time, with derivatives up to jerk."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError

__all__ = ["Trajectory"]


@dataclass(frozen=True)
class Trajectory:
    """Platform motion x(t) = [x, y, phi] sampled at ``time``.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Strictly increasing sample times, s.
    x : ndarray, shape (N, 3)
        Pose [x, y, phi] (m, m, rad; phi unwrapped, continuous).
    xd, xdd : ndarray, shape (N, 3)
        Twist t = [xd, yd, phid] and its derivative.
    xddd : ndarray, shape (N, 3) or None
        Jerk, when known (needed for the exact torque at a singular sample).
    """

    time: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    xddd: np.ndarray | None = None

    def __post_init__(self):
        n = np.shape(self.time)
        if len(n) != 1:
            raise InputError(f"trajectory time must be 1-D, got shape {n}")
        for name in ("x", "xd", "xdd", "xddd"):
            v = getattr(self, name)
            if v is None:
                continue
            v = np.asarray(v, dtype=float)
            if v.shape != (n[0], 3):
                raise InputError(f"trajectory field {name} has shape {v.shape}, expected ({n[0]}, 3)")
            object.__setattr__(self, name, v)
        t = np.asarray(self.time, dtype=float)
        object.__setattr__(self, "time", t)
        if n[0] > 1 and np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0)) + 1
            raise InputError(
                f"trajectory time must increase strictly; sample {k} has t = {t[k]} after {t[k - 1]}"
            )

    def __len__(self) -> int:
        return len(self.time)
