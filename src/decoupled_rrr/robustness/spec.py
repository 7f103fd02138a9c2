"""The robustness study's spec: master seed, number of seeds, conditions and controllers (TOML).

A spec file (``examples/robustness.toml``)::

    seed = 2012                 # required: every run's seed derives from it
    seeds = 300                 # runs per plan and controller (default 300)

    [conditions]                # any field of simulation.conditions.Conditions, same names
    rate_hz = 1000.0
    sensors = ["actuators", "platform"]

    task_sensors = ["phi"]      # a robot from its file only: its task coordinates measured too
    crossing_ratio = 0.1        # a robot from its file only: computed torque's crossing blend

    [calibration]               # optional: the calibration run first with --calibrate (docs/control.md)
    duration = 4.0              # s, the calibration motion (simulation.calibration.CalibrationSpec)
    amplitude = 0.04            # m, C's excursion; rotation_deg (or rotation_rad): phi's
    noise = 0.0                 # rad, reading noise (std) on top of the encoders' quantisation
    sensors = ["actuators", "platform"]   # what the calibration reads (a sensor on phi for it)
    enabled = false             # calibrate every robot (--calibrate sets it)

    [[controllers]]             # one table per controller; default: the three kinds, default gains
    kind = "joint_pd"           # "feedforward" | "joint_pd" | "computed_torque" | "lqr"
    name = "pd"                 # optional label (default: the kind)
    kp = 200.0                  # gains: the fields of simulation.conditions.ControllerSpec

Every key is checked; an unknown key, a wrong type or a bad value raises :class:`SpecError`
naming the dotted key (``conditions.rate_hz``, ``controllers[2].kp``) and the file.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields, replace

from .. import checks
from ..errors import InputError
from ..io.toml_schema import Table, read_toml
from ..simulation.calibration import (
    MIN_RATE,
    CalibrationSpec,
    calibration_motion,
    check_calibration,
    smoothing_samples,
)
from ..simulation.conditions import (
    Conditions,
    ControllerKind,
    ControllerSpec,
    check_conditions,
    check_controller,
)
from ..simulation.plan_checks import check_controller_rate, check_plan_conditions
from ..simulation.robot_law import CROSSING_RATIO_FULL

__all__ = [
    "SpecError",
    "RobustnessSpec",
    "RobotConditions",
    "TASK_COORDINATES",
    "DEFAULT_SEEDS",
    "MAX_SEEDS",
    "default_controllers",
    "DEFAULT_KINDS",
    "parse_spec",
    "load_spec",
    "GAINS",
    "CONTROLLER_GAINS",
    "check_study",
]

DEFAULT_SEEDS = 300
"""Runs per plan and controller when the spec does not say."""

MAX_SEEDS = 1_000_000
"""Most runs per plan and controller."""

GAINS = tuple(f.name for f in fields(ControllerSpec) if f.name not in ("kind", "name"))
"""Every gain field of :class:`ControllerSpec`."""

CONTROLLER_GAINS = {
    ControllerKind.FEEDFORWARD: (),
    ControllerKind.JOINT_PD: ("kp", "kd", "velocity_cutoff_hz"),
    ControllerKind.COMPUTED_TORQUE: tuple(g for g in GAINS if not g.startswith("lqr_")),
    ControllerKind.LQR: ("lqr_q", "lqr_r", "lqr_observer", "velocity_cutoff_hz"),
}
"""The :class:`ControllerSpec` fields each controller kind uses (a spec may set only those)."""


TASK_COORDINATES = ("x", "y", "phi")
"""The task coordinates a robot's ``task_sensors`` may name (a 2-DOF robot has x and y only)."""


@dataclass(frozen=True)
class RobotConditions:
    """The conditions of ``[conditions]`` that only a study of a robot from its file uses: the
    options of :func:`~decoupled_rrr.simulation.robot_control.control_robot` that the paper robot's
    :class:`~decoupled_rrr.simulation.conditions.Conditions` has under other names (its
    ``sensors`` and computed torque's ``sine_full``).

    Attributes
    ----------
    task_sensors : tuple of str
        Task coordinates measured too, by name (``"x"``, ``"y"``, ``"phi"``): ``("phi",)`` is the
        paper's platform sensor, quantised as the encoders (2 pi / 2**encoder_bits rad), x and y a
        sensor on the task point (to ``POINT_RESOLUTION`` m, the paper's point sensor).
    crossing_ratio : float
        The Hadamard ratio of Phi_p below which computed torque blends its commanded acceleration
        into the crossing condition's (``CROSSING_RATIO_FULL``), in (0, 1].
    """

    task_sensors: tuple = field(
        default=(), metadata={"unit": "", "meaning": "a robot's task coordinates measured too"}
    )
    crossing_ratio: float = field(
        default=CROSSING_RATIO_FULL,
        metadata={"unit": "1", "meaning": "a robot's Hadamard ratio of the crossing blend"},
    )

    def __post_init__(self):
        for k, v in check_robot_conditions(self.__dict__).items():
            object.__setattr__(self, k, v)  # frozen

    def as_dict(self) -> dict:
        """JSON-ready fields."""
        return {"task_sensors": list(self.task_sensors), "crossing_ratio": self.crossing_ratio}


def check_robot_conditions(values: dict, *, key=lambda name: name, where: str = "") -> dict:
    """The fields of :class:`RobotConditions` in ``values``, checked (as
    :func:`~decoupled_rrr.simulation.conditions.check_conditions`, ``key`` and ``where`` naming them)."""
    sensors = values["task_sensors"]
    name = where + key("task_sensors")
    if isinstance(sensors, (str, bytes, dict)) or not hasattr(sensors, "__iter__"):
        raise SpecError(
            f"{name} must be a list of task coordinates among {list(TASK_COORDINATES)}, got {sensors!r}"
        )
    sensors = list(sensors)
    bad = [s for s in sensors if not isinstance(s, str) or s not in TASK_COORDINATES]
    if bad:
        raise SpecError(f"{name} must name task coordinates among {list(TASK_COORDINATES)}, got {bad[0]!r}")
    if len(set(sensors)) < len(sensors):
        raise SpecError(f"{name} names a task coordinate twice: {sensors!r}")
    ratio = checks.number(
        where + key("crossing_ratio"), values["crossing_ratio"], above=0, maximum=1, error=SpecError
    )
    return {"task_sensors": tuple(sensors), "crossing_ratio": ratio}


class SpecError(InputError):
    """A robustness spec is unreadable or has a missing, unknown or bad key (names key and file)."""


DEFAULT_KINDS = (ControllerKind.FEEDFORWARD, ControllerKind.JOINT_PD, ControllerKind.COMPUTED_TORQUE)
"""The controllers of a spec without ``[[controllers]]`` (``kind = "lqr"`` runs on request)."""


def default_controllers() -> tuple[ControllerSpec, ...]:
    """The three controllers of :data:`DEFAULT_KINDS` with their default gains, in that order."""
    return tuple(ControllerSpec(kind=k) for k in DEFAULT_KINDS)


@dataclass(frozen=True)
class RobustnessSpec:
    """What a robustness study runs (apart from the plans, the design and the scheduler).

    Attributes
    ----------
    seed : int
        Master seed (>= 0); run ``k`` of every plan and controller draws the same robot, from
        :func:`~decoupled_rrr.robustness.seeding.run_seed` ``(seed, k)``.
    seeds : int
        Runs per plan and controller, seed indices 0 .. seeds - 1.
    conditions : Conditions
    controllers : tuple of ControllerSpec
        Distinct names.
    source : str
        The file it came from ('' if built in Python).
    calibration : CalibrationSpec
        The calibration's motion and readings (``[calibration]``).
    calibrate : bool
        Every run first calibrates its robot (:func:`~decoupled_rrr.simulation.calibration.calibrate`)
        and its controller uses the identified model (``--calibrate``, ``calibration.enabled``).
    robot : RobotConditions
        ``[conditions]``'s ``task_sensors`` and ``crossing_ratio``, for a study of a robot from its file.
    """

    seed: int = 0
    seeds: int = DEFAULT_SEEDS
    conditions: Conditions = field(default_factory=Conditions)
    controllers: tuple = field(default_factory=default_controllers)
    source: str = ""
    calibration: CalibrationSpec = field(default_factory=CalibrationSpec)
    calibrate: bool = False
    robot: RobotConditions = field(default_factory=RobotConditions)

    def __post_init__(self):
        object.__setattr__(
            self, "seed", checks.integer("seed", self.seed, minimum=0, maximum=2**63 - 1, error=SpecError)
        )
        object.__setattr__(
            self, "seeds", checks.integer("seeds", self.seeds, minimum=1, maximum=MAX_SEEDS, error=SpecError)
        )
        if not isinstance(self.conditions, Conditions):
            raise SpecError(f"conditions must be a Conditions, got {type(self.conditions).__name__}")
        controllers = tuple(self.controllers)
        if not controllers or not all(isinstance(c, ControllerSpec) for c in controllers):
            raise SpecError("controllers must be a non-empty sequence of ControllerSpec")
        names = [c.name for c in controllers]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise SpecError(f"two controllers are named {dup!r}; give each a distinct name")
        object.__setattr__(self, "controllers", controllers)
        if not isinstance(self.calibration, CalibrationSpec):
            raise SpecError(f"calibration must be a CalibrationSpec, got {type(self.calibration).__name__}")
        if not isinstance(self.calibrate, bool):
            raise SpecError(f"calibrate must be True or False, got {self.calibrate!r}")
        if not isinstance(self.robot, RobotConditions):
            raise SpecError(f"robot must be a RobotConditions, got {type(self.robot).__name__}")

    def with_seeds(self, seeds: int) -> RobustnessSpec:
        """The same spec with another number of seeds (``--seeds``)."""
        return replace(self, seeds=seeds)

    def with_calibration(self, calibrate: bool = True) -> RobustnessSpec:
        """The same spec with calibration on (``--calibrate``) or off."""
        return replace(self, calibrate=bool(calibrate))

    def calibration_summary(self) -> dict:
        """``summary.json``'s ``calibration``: whether it was on, and its settings."""
        return {"enabled": self.calibrate} | self.calibration.as_dict()

    def normalised(self) -> dict:
        """JSON-ready content (every default filled in), the basis of the study's digest."""
        return (
            {
                "seed": self.seed,
                "seeds": self.seeds,
                "conditions": self.conditions.as_dict(),
                "controllers": [c.as_dict() for c in self.controllers],
            }
            | ({"calibration": self.calibration.as_dict()} if self.calibrate else {})
            | ({"robot": self.robot.as_dict()} if self.robot != RobotConditions() else {})
        )


def _conditions(t: Table) -> tuple[Conditions, RobotConditions]:
    """``[conditions]``: the fields of :class:`Conditions`, checked by its own rules
    (:func:`~decoupled_rrr.simulation.conditions.check_conditions`) under this table's key names, and
    those of :class:`RobotConditions` (a robot from its file's)."""
    names = [f.name for f in fields(Conditions)]
    robot = [f.name for f in fields(RobotConditions)]
    t.finish([*names, *robot])
    given = {name: t.raw(name) for name in names if t.has(name)}
    defaults = {f.name: f.default for f in fields(Conditions)}
    conditions = Conditions(
        **check_conditions(defaults | given, key=t.name, where=f"{t.file}: ", error=SpecError)
    )
    values = {f.name: t.raw(f.name) if t.has(f.name) else f.default for f in fields(RobotConditions)}
    return conditions, RobotConditions(**check_robot_conditions(values, key=t.name, where=f"{t.file}: "))


def _calibration(t: Table) -> tuple[CalibrationSpec, bool]:
    """``[calibration]``: the fields of :class:`CalibrationSpec` (``rotation`` as ``rotation_deg`` or
    ``rotation_rad``) and ``enabled``, checked by its own rules under this table's key names."""
    names = [f.name for f in fields(CalibrationSpec) if f.name != "rotation"]
    defaults = {f.name: f.default for f in fields(CalibrationSpec)}
    given = {name: t.raw(name) for name in names if t.has(name)}
    given["rotation"] = t.angle("rotation", defaults["rotation"])
    enabled = t.boolean("enabled", False)
    t.finish([*names, "rotation_deg", "rotation_rad", "enabled"])

    if t.has("rotation_deg") and not 0.0 <= given["rotation"] <= math.pi:  # its bound in its own unit
        t.fail("rotation_deg", f"must be in [0, 180], got {math.degrees(given['rotation']):g}")

    def key(name: str) -> str:
        return t.name(
            ("rotation_rad" if t.has("rotation_rad") else "rotation_deg") if name == "rotation" else name
        )

    values = check_calibration(defaults | given, key=key, where=f"{t.file}: ", error=SpecError)
    return CalibrationSpec(**values), enabled


def _controller(t: Table) -> ControllerSpec:
    """One ``[[controllers]]`` table: the kind, a name and the gains that kind uses, checked by
    :class:`ControllerSpec`'s own rules (:func:`~decoupled_rrr.simulation.conditions.check_controller`)
    under this table's key names."""
    kind = t.choice("kind", ControllerKind)
    name = t.string("name", "")
    if t.has("name") and not name.strip():
        t.fail("name", "must not be empty")
    allowed = CONTROLLER_GAINS[kind]
    for key in t.data:
        if key in GAINS and key not in allowed:
            t.fail(key, f"does not apply to kind = {kind.value!r} (its gains: {list(allowed) or 'none'})")
    t.finish({"kind", "name", *allowed})
    values = {f.name: f.default for f in fields(ControllerSpec)}
    values |= {"kind": kind, "name": name.strip()} | {key: t.raw(key) for key in allowed if t.has(key)}
    return ControllerSpec(**check_controller(values, key=t.name, where=f"{t.file}: ", error=SpecError))


def parse_spec(data: dict, *, file: str | os.PathLike = "<spec>") -> RobustnessSpec:
    """A :class:`RobustnessSpec` from a parsed TOML document (see the module docstring)."""
    root = Table(data, file=file, error=SpecError)
    seed = root.integer("seed", minimum=0, maximum=2**63 - 1)
    seeds = root.integer("seeds", DEFAULT_SEEDS, minimum=1, maximum=MAX_SEEDS)
    conditions, robot = _conditions(root.section("conditions"))
    raw = root.raw("controllers", None)
    if raw is None:
        controllers = default_controllers()
    else:
        if not isinstance(raw, list) or not raw or not all(isinstance(c, dict) for c in raw):
            root.fail("controllers", "must be a non-empty array of tables ([[controllers]] with kind = ...)")
        controllers = tuple(
            _controller(Table(c, file=file, section=f"controllers[{i}]", error=SpecError))
            for i, c in enumerate(raw)
        )
        names = [c.name for c in controllers]
        for i, n in enumerate(names):
            if n in names[:i]:
                raise SpecError(
                    f"{file}: controllers[{i}].name {n!r} is already the name of controllers"
                    f"[{names.index(n)}]; give each controller a distinct name"
                )
    calibration, calibrate = _calibration(root.section("calibration"))
    root.finish({"seed", "seeds", "conditions", "controllers", "calibration"})
    return RobustnessSpec(seed, seeds, conditions, controllers, str(file), calibration, calibrate, robot)


def load_spec(path: str | os.PathLike) -> RobustnessSpec:
    """Read a robustness spec file (TOML); errors name the key and the file."""
    return parse_spec(read_toml(path, "robustness spec", SpecError), file=path)


CALIBRATION_SMOOTHING_SHARE = 5
"""The calibration's readings are smoothed over
:data:`~decoupled_rrr.simulation.calibration.SMOOTHING_TIME` (0.051 s, 51 samples at 1 kHz); that window
must be at most 1/5 of the calibration motion's fastest period (duration / 3, phi's). Measured with a
window of 51 samples at every rate (seed 3, the spec of examples/robustness_calibration.toml): 200 Hz
(window 1/5.2 of it) identifies, 125 Hz (1/3.3) and every rate down to 10 Hz stop on the
identification's bounds, after the calibration run."""


def _check_calibration_rate(spec: RobustnessSpec, where: str) -> None:
    """Refuse, before any calibration runs, a control rate below the calibration's
    :data:`~decoupled_rrr.simulation.calibration.MIN_RATE` (its identified model was measured worse
    than the nominal one there), then a smoothing window longer than 1/:data:`CALIBRATION_SMOOTHING_SHARE`
    of the calibration motion's fastest period (a motion too short)."""
    c, d = spec.conditions, spec.calibration.duration
    if c.rate_hz < MIN_RATE * (1 - 1e-12):
        raise SpecError(
            f"{where}conditions.rate_hz = {c.rate_hz:g} Hz is too slow for the calibration (--calibrate): "
            f"below {MIN_RATE:g} Hz the model it identifies was measured worse than the nominal one "
            f"(docs/control.md, Calibration); give conditions.rate_hz >= {MIN_RATE:g} Hz"
        )
    fastest = d / 3.0
    n = smoothing_samples(c.period)
    if n * c.period * CALIBRATION_SMOOTHING_SHARE > fastest * (1 + 1e-12):
        raise SpecError(
            f"{where}calibration.duration = {d:g} s is too short for the calibration (--calibrate) at "
            f"conditions.rate_hz = {c.rate_hz:g} Hz: its readings are smoothed over {n} control periods "
            f"({n * c.period:g} s), more than 1/{CALIBRATION_SMOOTHING_SHARE} of the motion's fastest "
            f"period (calibration.duration / 3 = {fastest:g} s); give calibration.duration >= "
            f"{3 * CALIBRATION_SMOOTHING_SHARE * n * c.period:.4g} s"
        )


def check_study(spec: RobustnessSpec, plans, design) -> None:
    """Refuse, before any run, a spec that makes the study impossible with these plans and this
    nominal design: a rate too slow for a plan or a run of too many periods
    (:func:`~decoupled_rrr.simulation.plan_checks.check_plan_conditions`), a length error as large as
    a link of the design, with ``--calibrate`` a rate too slow for the calibration's smoothing
    (:data:`CALIBRATION_SMOOTHING_SHARE`), a computed-torque ``wn`` the rate cannot serve
    (:func:`~decoupled_rrr.simulation.plan_checks.check_controller_rate`). Each :class:`SpecError`
    names the key (``conditions.rate_hz``, ``controllers[2].wn``) and the spec's file."""
    where = f"{spec.source}: " if spec.source else ""
    for f in fields(RobotConditions):
        if getattr(spec.robot, f.name) != f.default:
            raise SpecError(
                f"{where}conditions.{f.name} applies to a robot from its file, not to the paper's robot "
                "(its sensors are conditions.sensors, its crossing blend computed torque's sine_full); "
                "leave it out"
            )
    for p in plans:
        check_plan_conditions(
            design,
            p.trajectory,
            spec.conditions,
            key=lambda name: f"conditions.{name}",
            where=where,
            plan=f"plan {p.name}",
            error=SpecError,
        )
    if spec.calibrate:  # the calibration motion must stay off the design's singularities
        try:
            motion = calibration_motion(design, spec.calibration)
        except InputError as e:
            raise SpecError(f"{where}{e}") from None
        check_plan_conditions(  # its rate and length of run, as a plan's (a rate too slow for it)
            design,
            motion,
            replace(spec.conditions, sensors=spec.calibration.sensors, hold=0.0),
            key=lambda name: f"conditions.{name}",
            where=where,
            plan=f"the calibration motion of calibration.duration = {spec.calibration.duration:g} s",
            error=SpecError,
        )
        _check_calibration_rate(spec, where)  # then the stricter bound of its smoothing
    defaults = spec.controllers == default_controllers()
    for i, c in enumerate(spec.controllers):
        check_controller_rate(
            c,
            spec.conditions,
            key=lambda name, i=i, c=c: (
                f"the default {c.name} controller's {name}" if defaults else f"controllers[{i}].{name}"
            ),
            where=where,
            error=SpecError,
        )
