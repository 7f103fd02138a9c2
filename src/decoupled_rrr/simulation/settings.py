"""What every part of the simulation shares: its constants, its option enums and the lazy MuJoCo import."""

from __future__ import annotations

import enum
import math
from typing import TYPE_CHECKING

from ..errors import InputError

if TYPE_CHECKING:
    from types import ModuleType

__all__ = [
    "Integrator",
    "Interpolation",
    "ControlHold",
    "DEFAULT_TIMESTEP",
    "MAX_TIMESTEP",
    "INERTIA_EPS",
    "PHI_TOLERANCE",
    "CROSSING_WINDOW",
    "JOINTS",
    "ACTUATED",
    "SITES",
    "GRAVITY",
    "RUN_FIELDS",
    "model_options",
    "import_mujoco",
]

DEFAULT_TIMESTEP = 2e-4
"""MuJoCo time step (s) used unless told otherwise; see :mod:`decoupled_rrr.simulation`."""

MAX_TIMESTEP = 0.01
"""Longest MuJoCo time step accepted from the command line (s): 10 ms, the bound of
``Conditions.timestep`` too; a longer step steps over the few milliseconds of a crossing."""

INERTIA_EPS = 1e-12
"""Out-of-plane inertia entry and floor of the in-plane one (kg m^2); MuJoCo needs them > 0."""

PHI_TOLERANCE = 0.05
"""Peak |phi_sim - phi_plan| (rad, about 2.9 deg) above which a simulated motion does not track."""

CROSSING_WINDOW = 0.02
"""Largest gap (s) between a planned and a simulated flip of the platform assembly mode."""

JOINTS = ("q11", "q21", "platform", "q12", "q22", "q13", "q23")
"""Hinge names in qpos order: q11, q12, q13 absolute; the others relative to their parent link.
``platform`` is the platform's hinge at C on link 21, so its angle is phi - q11 - q21 (the absolute
phi is the sum of the first three; it is not named phi, to avoid reading it as phi)."""

ACTUATED = (0, 3, 5)
"""qpos / qvel indices of q11, q12, q13."""

SITES = ("C", "B3", "leg2_end", "leg3_end", "A3", "A1", "A2")
"""The model's sites whose positions are recorded, in the order of its ``framepos`` sensors."""

GRAVITY = 9.81
"""Gravity (m/s^2), along -z0: normal to the plane of motion, so it does no work."""

RUN_FIELDS = (
    "success",
    "crossings_made",
    "crossings_planned",
    "platform_flips",
    "fivebar_made",
    "fivebar_planned",
    "fivebar_flips",
    "peak_phi_error",
    "final_phi_error",
    "peak_C_error",
    "final_C_error",
    "peak_tau",
    "saturated_fraction",
    "reason",
)
"""The scalar fields of a closed-loop run, in a table's order: ``ClosedLoopResult.row`` (the
:class:`~decoupled_rrr.simulation.closed_loop.ClosedLoopResult`) and the robustness study's run
columns (:data:`~decoupled_rrr.robustness.task.RUN_COLUMNS`). Here, not in ``closed_loop``, so that
the study reads them without importing the simulation."""


class Integrator(str, enum.Enum):
    """MuJoCo integrators offered (RK4 is the default, see :mod:`decoupled_rrr.simulation`)."""

    RK4 = "RK4"
    IMPLICITFAST = "implicitfast"


class ControlHold(str, enum.Enum):
    """How the torque varies within one MuJoCo step.

    ``STAGE`` (default): the torque is evaluated at the time (and, with feedback, the state) of
    every RK4 stage, so the input is integrated to the integrator's order: without feedback MuJoCo
    reads it from its own time-stamped control table (``simulation.engine``, the steps in its
    ``rollout``: no Python per step), with feedback from the control callback ``mjcb_control``.
    ``STEP``: ``ctrl`` is set once per step to the planned torque at the step's midpoint (plain
    ``mj_step`` loop, no callback); the held input makes the tracking error second order in dt,
    about 60 times larger than ``STAGE`` at dt = 2e-4 s on the paper's Case 2 (measured: 9e-3 rad
    against 1.5e-4 rad).
    """

    STAGE = "stage"
    STEP = "step"


class Interpolation(str, enum.Enum):
    """How the planned torque samples are interpolated in time."""

    CUBIC = "cubic"  # scipy CubicSpline (not-a-knot), C2
    LINEAR = "linear"  # no overshoot (for clipped or spiky torques)


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module, imported on first use; ImportError naming the ``sim`` extra without it."""
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - the CLI reports the missing extra
        raise ImportError("MuJoCo is needed for simulation: pip install 'decoupled-rrr[sim]'") from exc
    return mujoco


def model_options(
    timestep: float, integrator: Integrator | str, torque_limit: float | None
) -> tuple[float, Integrator, float | None]:
    """An MJCF's options checked (the paper's robot's and a robot file's): the time step (s) a
    positive finite float, the integrator an :class:`~decoupled_rrr.simulation.settings.Integrator`,
    the torque limit (N m, or N) None or a positive finite float; else one line
    (:class:`~decoupled_rrr.errors.InputError`)."""
    timestep = float(timestep)
    if not (timestep > 0 and math.isfinite(timestep)):
        raise InputError(f"timestep must be a positive number of seconds, got {timestep}")
    integrator = Integrator(integrator)
    if torque_limit is not None:
        torque_limit = float(torque_limit)
        if not (torque_limit > 0 and math.isfinite(torque_limit)):
            raise InputError(f"torque limit must be a positive number (N m), got {torque_limit}")
    return timestep, integrator, torque_limit
