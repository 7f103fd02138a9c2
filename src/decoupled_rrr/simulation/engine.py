"""Stepping at the engine's pace: the planned torque of every RK4 stage without a Python callback.

The default run (``ControlHold.STAGE`` without feedback) applies the planned torque at the time of
each RK4 stage, t, t + dt/2, t + dt/2, t + dt. Instead of MuJoCo's control callback (4 Python calls
a step), the torques of the half-step grid are written into MuJoCo's own time-stamped control
table: every motor keeps a history of :func:`table_samples` controls (its ``nsample``) and reads
its input from it :func:`table_delay` seconds late (``delay``, ``interp="linear"``). Before each
chunk of :data:`CHUNK` steps the table is filled with the half-step torques of the chunk, stamped
that delay early, so that at every stage the engine finds the torque of that stage's instant (an
exact time stamp: the value itself, not an interpolation), and the chunk's steps run in MuJoCo's
``rollout`` (the loop in C, the state and sensors recorded at every step). The values are those
the callback would set; the run is the callback's run to rounding.

Why this works: the history appends the current ``ctrl`` at each step, stamped with the current
time, and drops its oldest sample; the chunk's table is stamped before the chunk's start (the
delay exceeds the chunk), so the samples appended during the chunk come after it in time, and the
chunk reads the table two half-steps per step while dropping one sample per step from its old
end (after :data:`SPARE` spare samples), never one it still needs.
"""

from __future__ import annotations

import time as _time

import numpy as np

from .recording import Recording, progress_bar, warning_counter
from .settings import import_mujoco

__all__ = ["CHUNK", "SPARE", "table_samples", "table_delay", "record_with_table"]

CHUNK = 256
"""Steps per ``rollout`` call (and per refill of the control table). A refill costs about 6 us, but a
longer table deepens the binary search of every stage's read: measured on the paper's motion (CPU
time, best of 21), 64 and 1024 steps ran 3 % and 4 % slower than 256, 128 as fast."""

SPARE = 4
"""Samples of the table before its first half step (dropped first as the chunk appends)."""


def table_samples(chunk: int = CHUNK) -> int:
    """The motors' ``nsample``: the 2 chunk + 1 half-step torques of a chunk and the spare ones."""
    return 2 * chunk + 1 + SPARE


def table_delay(dt: float, chunk: int = CHUNK) -> float:
    """The motors' ``delay`` (s): longer than a chunk, so the table's stamps precede the chunk."""
    return (chunk + 2) * dt


def record_with_table(model, data, table, dt: float, progress, chunk: int = CHUNK) -> Recording | None:
    """n steps (``table`` has the torques of the 2 n + 1 half-step instants from the data's time,
    shape (2 n + 1, nu), N m) with each stage's torque from the control table (module docstring),
    recorded as :func:`~.recording.record` records (the ``framepos`` sensors only).

    The model must have been built with ``mjcf.build_mjcf(ctrl_table=chunk)``: its last sensors are
    the hinges' positions and velocities, which ``rollout`` records at the start of every step.
    Returns None, with ``data`` at an unspecified state, if MuJoCo warned of a diverging state or
    control: the caller then replays the run step by step, which stops where MuJoCo did.
    """
    mujoco = import_mujoco()
    from mujoco import rollout

    n = (len(table) - 1) // 2
    nq, nv, nu = model.nq, model.nv, model.nu
    frame = model.nsensordata - nq - nv  # the framepos sensors; then qpos, qvel
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    rows = np.empty(
        (1, n + 1, model.nsensordata)
    )  # rollout writes each chunk's rows in place, the last row below
    state0 = np.empty((1, mujoco.mj_stateSize(model, spec)))
    warm = np.empty((1, nv))
    controls = np.zeros((1, chunk, nu))  # appended to the history, never read (they are newer than the table)
    size = table_samples(chunk)
    # the table padded at both ends, one row per motor: chunk a reads the contiguous slice [2a, 2a + size)
    padded = np.ascontiguousarray(
        np.concatenate([np.repeat(table[:1], SPARE, 0), table, np.repeat(table[-1:], size, 0)]).T
    )
    offsets = 0.5 * dt * np.arange(-SPARE, size - SPARE) - table_delay(dt, chunk)
    bar = progress_bar(progress, n)
    warnings = warning_counter(data)  # rollout zeroes the counters at its start: any after it is this chunk's
    runner = rollout.Rollout(nthread=0)
    wall0 = _time.perf_counter()
    try:
        for a in range(0, n, chunk):
            m = min(chunk, n - a)
            stamps = data.time + offsets
            for i in range(nu):
                mujoco.mj_initCtrlHistory(model, data, i, stamps, padded[i, 2 * a : 2 * a + size])
            mujoco.mj_getState(model, data, state0[0], spec)
            warm[0] = data.qacc_warmstart
            runner.rollout(
                [model],
                [data],
                state0,
                controls[:, :m],
                skip_checks=True,
                nstep=m,
                initial_warmstart=warm,
                state=None,
                sensordata=rows[:, a : a + m],
            )
            if warnings() > 0:
                return None
            if bar is not None:
                bar.update(m)
    finally:
        runner.close()
        if bar is not None:
            bar.close()
    wall = _time.perf_counter() - wall0
    rows[0, n, frame : frame + nq], rows[0, n, frame + nq :] = (
        data.qpos,
        data.qvel,
    )  # rollout leaves the last state
    mujoco.mj_forward(model, data)
    rows[0, n, :frame] = data.sensordata[:frame]
    # the sensors at the start of each step: framepos, then the state (qpos, qvel) of that step
    qpos, qvel, sens = rows[0, :, frame : frame + nq], rows[0, :, frame + nq :], rows[0, :, :frame]
    return Recording(qpos, qvel, sens, wall, None)
