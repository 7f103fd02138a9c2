"""The recording loop: MuJoCo steps with the state and sensors kept at every step, stopped when
MuJoCo warns of a diverging state or control (:mod:`.engine` records the default run the same way,
with the loop in MuJoCo's ``rollout``)."""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from .settings import import_mujoco

__all__ = ["Recording", "record", "progress_bar", "warning_counter"]


@dataclass(frozen=True)
class Recording:
    """What :func:`record` saw over n steps; rows k = 0..n, row k the state at step instant t_k.

    Attributes
    ----------
    qpos : ndarray, shape (n + 1, nq)
    qvel : ndarray, shape (n + 1, nv)
    sens : ndarray, shape (n + 1, nsensordata)
        Sensors of state k.
    wall : float
        Wall time of the loop (s).
    diverged_at : int or None
        The step during which MuJoCo warned (and reset its data); the rows after it stay NaN.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    sens: np.ndarray
    wall: float
    diverged_at: int | None

    @property
    def completed(self) -> bool:
        """Every step was made."""
        return self.diverged_at is None

    @property
    def last(self) -> int:
        """Index of the last row to keep: n, or, after a divergence, the last state before the step
        in which MuJoCo reset its data."""
        return len(self.qpos) - 1 if self.diverged_at is None else max(self.diverged_at - 1, 0)


_BAD = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC", "mjWARN_BADCTRL")


def warning_counter(data):
    """A function counting MuJoCo's warnings of a NaN/huge position, velocity, acceleration or
    control (after which MuJoCo resets the data or zeroes the control)."""
    mujoco = import_mujoco()
    stats = [data.warning[int(getattr(mujoco.mjtWarning, w))] for w in _BAD]
    return lambda: stats[0].number + stats[1].number + stats[2].number + stats[3].number


def progress_bar(progress, n):
    """A tqdm bar of n simulation steps, or None when ``progress`` is false."""
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc="simulate", unit="step", unit_scale=True, leave=False)


def record(model, data, n, progress, before_step=None, *, control=None) -> Recording:
    """Run n mj_steps, recording the state before each one and the final state.

    ``before_step(k)`` (optional) sets the controls of step k; ``control(model, data)`` (optional)
    is MuJoCo's control callback (``mjcb_control``, called at every RK4 stage) for the run, the
    previous one restored after. Stops early when MuJoCo warns of a diverging state or control; the
    rows not reached stay NaN. Sensors are evaluated at the start of each step (state k).
    """
    mujoco = import_mujoco()
    if control is not None:
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(control)
        try:
            return record(model, data, n, progress, before_step)
        finally:
            mujoco.set_mjcb_control(previous)
    qpos = np.full((n + 1, model.nq), np.nan)
    qvel = np.full((n + 1, model.nv), np.nan)
    sens = np.full((n + 1, model.nsensordata), np.nan)
    bar = progress_bar(progress, n)
    warnings = warning_counter(data)
    warn0 = warnings()
    diverged_at = None
    step = mujoco.mj_step
    wall0 = _time.perf_counter()
    for k in range(n):
        qpos[k] = data.qpos
        qvel[k] = data.qvel
        if before_step is not None:
            before_step(k)
        step(model, data)
        sens[k] = data.sensordata
        if bar is not None and (k + 1) % 1000 == 0:
            bar.update(1000)
        if warnings() > warn0:
            diverged_at = k
            break
    wall = _time.perf_counter() - wall0
    if diverged_at is None:
        qpos[n] = data.qpos
        qvel[n] = data.qvel
        mujoco.mj_forward(model, data)
        sens[n] = data.sensordata
    if bar is not None:
        bar.update(n - bar.n)
        bar.close()
    return Recording(qpos, qvel, sens, wall, diverged_at)
