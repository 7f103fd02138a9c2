"""A real robot's conditions: the digital controller's timing and sensors, model error, friction.

:class:`Conditions` says how the simulated robot differs from the ideal one the plan was made
for; :func:`perturbed_design` draws one such robot (the controller keeps the nominal design);
:class:`ControllerSpec` names a controller of :mod:`.control` and its gains. Defaults are the
"default conditions" of ``examples/robustness.toml``: 1 kHz, zero-order hold, one period of
delay, 16-bit encoders, +-5 % mass and inertia per link, +-0.5 mm on L1, L2 and R, 0.01 N m s/rad +
0.02 N m friction on the actuated joints, torque limited to 1.5x the plan's peak.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields

import numpy as np

from .. import checks
from ..design import Design
from ..errors import InputError

__all__ = [
    "Sensor",
    "POINT_RESOLUTION",
    "Conditions",
    "ControllerKind",
    "ControllerSpec",
    "LqrObserver",
    "LQR_Q",
    "LQR_R",
    "perturbed_design",
    "STRESS",
    "MAX_PERIODS",
    "check_conditions",
    "check_controller",
]

MAX_PERIODS = 10_000_000
"""Most control periods one run may take (plan duration + hold over the period)."""


class Sensor(str, enum.Enum):
    """What the controller measures: the actuated encoders (q11, q12, q13), optionally phi
    (``PLATFORM``) and C's position (``POINT``, to :data:`POINT_RESOLUTION`; docs/control.md)."""

    ACTUATORS = "actuators"
    PLATFORM = "platform"
    POINT = "point"


POINT_RESOLUTION = 1e-5
"""Resolution (m) of the sensor on C (``Sensor.POINT``): each coordinate is rounded to it."""


@dataclass(frozen=True)
class Conditions:
    """The conditions of one closed-loop run (SI units, rad).

    Attributes
    ----------
    rate_hz : float
        Controller rate (Hz); the torque is held (zero-order hold) over each period 1 / rate_hz.
    delay_periods : int
        Computation delay: the torque computed from the sample at t_k is applied from
        t_k + delay_periods / rate_hz (0: at once).
    encoder_bits : int
        Encoder resolution, counts per revolution = 2**encoder_bits, on every sensed joint.
    sensors : tuple of Sensor
        ``(ACTUATORS,)`` or ``(ACTUATORS, PLATFORM)`` (an encoder on phi), optionally with ``POINT``
        (C measured, m); each at most once.
    mass_error, inertia_error, com_error : float
        Relative error, uniform in +-value, drawn per link (links 1i, 2i and the platform) on the
        mass, the inertia about the centre of mass and the centre-of-mass position ratio.
    length_error : float
        Absolute error (m), uniform in +-value, on each L1_i, L2_i and on R.
    viscous, coulomb : float
        Friction on each actuated joint: viscous (N m s/rad) and Coulomb (N m).
    ripple : float
        Torque ripple: the applied torque is tau (1 + ripple sin(6 q)) on each actuator (relative).
    torque_factor : float
        Actuator saturation |tau_i| <= torque_factor * (plan's peak |tau|, over all actuators).
    hold : float
        Time (s) the controller holds the final pose after the plan ends (success is judged after it);
        at most :data:`MAX_PERIODS` control periods.
    timestep : float
        Physics step (s, RK4); rate_hz * timestep must divide 1 exactly (an integer number of steps
        per control period).
    """

    # each field's unit and meaning: the units of the robustness summary (robustness.results.SUMMARY_KEYS)
    rate_hz: float = field(default=1000.0, metadata={"unit": "Hz", "meaning": "controller rate"})
    delay_periods: int = field(default=1, metadata={"unit": "1", "meaning": "computation delay (periods)"})
    encoder_bits: int = field(default=16, metadata={"unit": "1", "meaning": "encoder bits"})
    sensors: tuple = field(
        default=(Sensor.ACTUATORS, Sensor.PLATFORM), metadata={"unit": "", "meaning": "the joints sensed"}
    )
    mass_error: float = field(default=0.05, metadata={"unit": "1", "meaning": "relative mass error"})
    inertia_error: float = field(default=0.05, metadata={"unit": "1", "meaning": "relative inertia error"})
    com_error: float = field(default=0.0, metadata={"unit": "1", "meaning": "relative centre-of-mass error"})
    length_error: float = field(default=0.5e-3, metadata={"unit": "m", "meaning": "error on each length"})
    viscous: float = field(default=0.01, metadata={"unit": "N m s/rad", "meaning": "viscous friction"})
    coulomb: float = field(default=0.02, metadata={"unit": "N m", "meaning": "Coulomb friction"})
    ripple: float = field(default=0.0, metadata={"unit": "1", "meaning": "relative torque ripple"})
    torque_factor: float = field(default=1.5, metadata={"unit": "1", "meaning": "saturation factor"})
    hold: float = field(default=0.2, metadata={"unit": "s", "meaning": "hold after the plan's end"})
    timestep: float = field(default=2e-4, metadata={"unit": "s", "meaning": "physics step"})

    def __post_init__(self):
        for k, v in check_conditions(self.__dict__).items():
            object.__setattr__(self, k, v)  # frozen

    @property
    def steps_per_period(self) -> int:
        """Physics steps per control period."""
        return max(1, round(1.0 / (self.rate_hz * self.timestep)))

    @property
    def period(self) -> float:
        """Control period (s)."""
        return self.steps_per_period * self.timestep

    @property
    def resolution(self) -> float:
        """Encoder quantum (rad)."""
        return 2.0 * math.pi / 2**self.encoder_bits

    def as_dict(self) -> dict:
        """JSON-ready fields (sensors as their values)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["sensors"] = [s.value for s in self.sensors]
        return out


def perturbed_design(design: Design, conditions: Conditions, rng: np.random.Generator) -> Design:
    """One simulated robot: ``design`` with the errors of ``conditions`` drawn from ``rng``.

    Per link (1i, 2i, i = 1..3, and the platform) the mass, the inertia about its centre of mass
    and the centre-of-mass ratio get independent relative errors; L1_i, L2_i and R absolute ones.
    The platform's Ip is about C: it is rebuilt from the perturbed inertia about the centre of mass,
    mass and ratio (Ip = I_G + mp (rp R)^2). Working modes are kept.
    """
    c = conditions

    def rel(v, e, n=None):
        return np.asarray(v) * (1.0 + rng.uniform(-e, e, size=n))

    def ratio(r):
        return tuple(np.clip(rel(r, c.com_error, 3), 0.0, 1.0))

    R = design.R + rng.uniform(-c.length_error, c.length_error)
    IG = design.Ip_com
    mp = float(rel(design.mp, c.mass_error))
    rp = float(np.clip(rel(design.rp, c.com_error), 0.0, 1.0))
    IG = float(rel(IG, c.inertia_error))
    return design.replace(
        L1=tuple(np.asarray(design.L1) + rng.uniform(-c.length_error, c.length_error, 3)),
        L2=tuple(np.asarray(design.L2) + rng.uniform(-c.length_error, c.length_error, 3)),
        R=float(R),
        m1=tuple(rel(design.m1, c.mass_error, 3)),
        m2=tuple(rel(design.m2, c.mass_error, 3)),
        I1=tuple(rel(design.I1, c.inertia_error, 3)),
        I2=tuple(rel(design.I2, c.inertia_error, 3)),
        r1=ratio(design.r1),
        r2=ratio(design.r2),
        mp=mp,
        rp=rp,
        Ip_com=IG,
    )


class ControllerKind(str, enum.Enum):
    """The controllers of :mod:`.control` (``docs/control.md`` gives their equations)."""

    FEEDFORWARD = "feedforward"
    JOINT_PD = "joint_pd"
    COMPUTED_TORQUE = "computed_torque"
    LQR = "lqr"


class LqrObserver(str, enum.Enum):
    """How ``lqr`` estimates its state without the platform sensor (``lqr_observer``)."""

    DAMPED = "damped"
    """The actuated joints' errors through the damped inverse of dq/dx
    (:func:`~decoupled_rrr.simulation.lqr.damped_inverse`)."""
    KALMAN = "kalman"
    """A time-varying Kalman filter along the plan (:func:`~decoupled_rrr.simulation.lqr.kalman_gains`)."""


LQR_Q = (1e6, 1e6, 1e4, 1e2, 1e2, 1.0)
"""Default ``lqr_q``: the diagonal of Q on the errors of (x, y, phi, xd, yd, phid), per s and per
(m^2, m^2, rad^2, (m/s)^2, (m/s)^2, (rad/s)^2): Bryson's rule for 1 mm, 1 mm, 0.01 rad, 0.1 m/s,
0.1 m/s, 1 rad/s against ``lqr_r``'s 1 N m (tuned on Case 2 and the optimised plan, docs/control.md)."""

LQR_R = (1.0, 1.0, 1.0)
"""Default ``lqr_r``: the diagonal of R on the torque corrections (per s and per (N m)^2)."""


@dataclass(frozen=True)
class ControllerSpec:
    """A controller and its gains. Only the fields of its kind are used.

    Attributes
    ----------
    kind : ControllerKind
    name : str
        Label in tables and plots (default: the kind's value).
    kp, kd : float
        Joint PD gains on q11, q12, q13 (N m/rad, N m s/rad): ``joint_pd`` and the near-singular
        part of ``computed_torque``.
    wn, zeta : float
        ``computed_torque``: natural frequency (rad/s) and damping ratio of the task-space error
        dynamics e'' + 2 zeta wn e' + wn^2 e = 0 on [x, y, phi].
    sine_full, sine_zero : float
        ``computed_torque``: |sin| s of leg 3's transmission angle (C B3, A3 B3) above which the
        commanded phidd is the task-space law's, and below which it is the phidd* that makes
        t_s^T w_p = 0; the weight of the law is (s - sine_zero) / (sine_full - sine_zero) between.
        With sine_zero = 0 the torque stays bounded through the singularity (w_p,3 ~ s, a33 ~ s).
    observe_full, observe_zero : float
        ``computed_torque`` without the platform sensor: |sin| of leg 3's transmission angle above
        which phi from leg 3's direct geometry is trusted in full, and below which the controller is
        JOINT_PD; linear blend between.
    lqr_q, lqr_r : tuple of tuple of float
        ``lqr``: the weights Q (6 x 6, on the error of [x, y, phi, xd, yd, phid]) and R (3 x 3, on the
        torque correction) of the time-varying LQR along the plan (:mod:`.lqr`), symmetric positive
        definite; given as their diagonal (6 and 3 numbers) or as full matrices (lists of rows).
    lqr_observer : LqrObserver
        ``lqr`` with the actuated encoders only: its state error from the joints' errors through the
        damped inverse of dq/dx (``"damped"``, default) or from a time-varying Kalman filter along the
        plan (``"kalman"``); with the platform sensor the pose is measured and this is not used.
    velocity_cutoff_hz : float
        Cut-off of the first-order filter on the velocities differenced from encoder counts (Hz).
    """

    # each field's unit and meaning: the units of the robustness summary (robustness.results.SUMMARY_KEYS)
    kind: ControllerKind = field(
        default=ControllerKind.FEEDFORWARD, metadata={"unit": "", "meaning": "the controller"}
    )
    name: str = field(default="", metadata={"unit": "", "meaning": "its label"})
    kp: float = field(default=200.0, metadata={"unit": "N m/rad", "meaning": "joint PD stiffness"})
    kd: float = field(default=10.0, metadata={"unit": "N m s/rad", "meaning": "joint PD damping"})
    wn: float = field(default=40.0, metadata={"unit": "rad/s", "meaning": "task-space natural frequency"})
    zeta: float = field(default=1.0, metadata={"unit": "1", "meaning": "damping ratio"})
    sine_full: float = field(
        default=0.05, metadata={"unit": "1", "meaning": "transmission sine of the full law (docs/control.md)"}
    )
    sine_zero: float = field(
        default=0.0, metadata={"unit": "1", "meaning": "transmission sine of the crossing condition alone"}
    )
    observe_full: float = field(
        default=0.3, metadata={"unit": "1", "meaning": "transmission sine above which phi is observed"}
    )
    observe_zero: float = field(
        default=0.1, metadata={"unit": "1", "meaning": "transmission sine below which it is not"}
    )
    lqr_q: tuple = field(
        default=LQR_Q,
        metadata={"unit": "(m, rad, m/s, rad/s)^-2 s^-1", "meaning": "LQR state weight Q (6 x 6)"},
    )
    lqr_r: tuple = field(default=LQR_R, metadata={"unit": "1/(N^2 m^2 s)", "meaning": "LQR torque weight R"})
    lqr_observer: LqrObserver = field(
        default=LqrObserver.DAMPED, metadata={"unit": "", "meaning": "LQR state estimate, encoders only"}
    )
    velocity_cutoff_hz: float = field(
        default=200.0, metadata={"unit": "Hz", "meaning": "velocity filter cut-off"}
    )

    def __post_init__(self):
        for k, v in check_controller(self.__dict__).items():
            object.__setattr__(self, k, v)  # frozen

    def as_dict(self) -> dict:
        """JSON-ready fields (the kind as its value)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["kind"] = self.kind.value
        out["lqr_observer"] = self.lqr_observer.value
        return out


# ---- the checks of both dataclasses, at the source, under the caller's names for the keys ------
def _bare(name: str) -> str:
    return name


def check_conditions(
    values: dict, *, key=_bare, where: str = "", error: type[InputError] = InputError
) -> dict:
    """The fields of :class:`Conditions` in ``values`` (every field), checked and converted.

    ``key`` gives the name a message uses for a field (``"rate_hz"`` in Python, the TOML reader's
    ``"conditions.rate_hz"``) and ``where`` what comes before it (``"study.toml: "``), so that each
    error names the key as its reader wrote it; ``error`` is the exception raised.
    """

    def num(name, **bounds):
        return checks.number(where + key(name), values[name], error=error, **bounds)

    def whole(name, low, high):
        return checks.integer(where + key(name), values[name], minimum=low, maximum=high, error=error)

    out = {
        "rate_hz": num("rate_hz", above=0),
        "delay_periods": whole("delay_periods", 0, 100),
        "encoder_bits": whole("encoder_bits", 4, 32),
        "torque_factor": num("torque_factor", above=0),
        "timestep": num("timestep", above=0, maximum=0.01),
    }
    for name in ("mass_error", "inertia_error", "com_error"):
        out[name] = num(name, minimum=0, below=1)
    for name in ("length_error", "viscous", "coulomb", "ripple", "hold"):
        out[name] = num(name, minimum=0)
    out["sensors"] = _sensors(values["sensors"], where + key("sensors"), error)
    rate, step = out["rate_hz"], out["timestep"]
    steps = 1.0 / (rate * step)
    if abs(max(1, round(steps)) - steps) > 1e-9:
        raise error(
            f"{where}{key('rate_hz')} * {key('timestep')} must divide 1: {rate:g} Hz with a {step:g} s step "
            f"gives {steps:.6g} steps per period"
        )
    periods = out["hold"] * rate
    if periods > MAX_PERIODS:
        raise error(
            f"{where}{key('hold')} = {out['hold']:g} s needs {periods:.3g} control periods at "
            f"{key('rate_hz')} = {rate:g} Hz, more than {MAX_PERIODS} (a run's limit, "
            "simulation.conditions.MAX_PERIODS); hold for a shorter time"
        )
    return out


def _sensors(v, name: str, error) -> tuple:
    values = [s.value for s in Sensor]
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__"):
        raise error(f"{name} must be a list of {values}, got {v!r}")
    v = list(v)
    bad = [s for s in v if not isinstance(s, str) or s not in values]
    if bad:
        raise error(
            f"{name} must be a list of {values}, got {bad[0]!r} in {[getattr(s, 'value', s) for s in v]!r}"
        )
    given = [Sensor(s) for s in v]
    if len(set(given)) != len(given):
        raise error(f"{name} lists a sensor twice: {[s.value for s in given]!r}")
    if Sensor.ACTUATORS not in given:
        raise error(f"{name} must include 'actuators', got {[s.value for s in given]}")
    return tuple(given)


def check_controller(
    values: dict, *, key=None, where: str = "", error: type[InputError] = InputError
) -> dict:
    """The fields of :class:`ControllerSpec` in ``values`` (every field), checked and converted;
    ``key``, ``where`` and ``error`` as for :func:`check_conditions` (``key`` None: the gains are
    named ``"controller NAME: kp"``)."""
    kinds = [k.value for k in ControllerKind]
    kind = values["kind"]
    if isinstance(kind, bool) or kind not in kinds:
        raise error(
            f"{where}{key('kind') if key else 'controller kind'} must be one of {kinds}, got {kind!r}"
        )
    kind = ControllerKind(kind)
    name = values["name"]
    if not isinstance(name, str):
        raise error(f"{where}{key('name') if key else 'controller name'} must be a string, got {name!r}")
    name = name or kind.value
    if key is None:
        key = lambda gain: f"controller {name}: {gain}"  # noqa: E731

    def num(gain, **bounds):
        return checks.number(where + key(gain), values[gain], error=error, **bounds)

    out: dict = {"kind": kind, "name": name}
    for gain in ("kp", "kd", "wn", "zeta", "sine_zero", "observe_zero"):
        out[gain] = num(gain, minimum=0)
    out["velocity_cutoff_hz"] = num("velocity_cutoff_hz", above=0)
    out["lqr_q"] = _weight(values["lqr_q"], 6, "[x, y, phi, xd, yd, phid]", where + key("lqr_q"), error)
    out["lqr_r"] = _weight(values["lqr_r"], 3, "the three torques", where + key("lqr_r"), error)
    observers = [o.value for o in LqrObserver]
    observer = values["lqr_observer"]
    if isinstance(observer, bool) or observer not in observers:
        raise error(f"{where}{key('lqr_observer')} must be one of {observers}, got {observer!r}")
    out["lqr_observer"] = LqrObserver(observer)
    for full, zero in (("sine_full", "sine_zero"), ("observe_full", "observe_zero")):
        out[full] = checks.number(where + key(full), values[full], maximum=1, error=error)
        if not out[full] > out[zero]:
            raise error(f"{where}{key(full)} must be > {zero} ({out[zero]:g}), got {out[full]:g}")
    return out


def _weight(v, n: int, what: str, name: str, error) -> tuple:
    """An LQR weight: ``n`` numbers (its diagonal) or an ``n`` x ``n`` list of rows, symmetric positive
    definite; returned as a tuple of ``n`` rows."""
    shape = f"{n} numbers (the diagonal of the weight on {what}) or a {n} x {n} matrix (a list of rows)"
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__len__"):
        raise error(f"{name} must be {shape}, got {v!r}")
    rows = list(v)
    try:
        if all(isinstance(r, (list, tuple, np.ndarray)) for r in rows) and rows:
            m = np.array([[float(c) for c in r] for r in rows]) if all(len(r) == n for r in rows) else None
            if m is None or m.shape != (n, n):
                raise error(
                    f"{name} must be {shape}, got {len(rows)} rows of {[len(r) for r in rows]} numbers"
                )
        else:
            if any(isinstance(r, (bool, str)) for r in rows):
                raise TypeError
            if len(rows) != n:
                raise error(f"{name} must be {shape}, got {len(rows)} numbers")
            m = np.diag([float(c) for c in rows])
    except (TypeError, ValueError):
        raise error(f"{name} must be {shape}, got {v!r}") from None
    if not np.all(np.isfinite(m)):
        raise error(f"{name} must be finite, got {v!r}")
    if not np.allclose(m, m.T, rtol=1e-12, atol=0.0):
        raise error(f"{name} must be symmetric, got {m.tolist()!r}")
    low = float(np.linalg.eigvalsh(m).min())
    if not low > 0.0:
        raise error(
            f"{name} must be positive definite (the weight on {what}): its smallest eigenvalue is {low:g}"
        )
    return tuple(tuple(float(c) for c in r) for r in m)


STRESS = Conditions(mass_error=0.2, inertia_error=0.2, length_error=1e-3, viscous=0.02, coulomb=0.05)
"""The issue's stress conditions: +-20 % mass and inertia, +-1 mm, 0.02 N m s/rad + 0.05 N m."""
