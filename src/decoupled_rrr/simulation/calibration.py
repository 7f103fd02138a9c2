"""Calibration of a perturbed robot: an excitation motion, then least squares on what it measured.

A lab calibrates before it crosses. Here the robot of one seed (:func:`~.conditions.perturbed_design`)
runs :func:`calibration_motion` under a joint PD controller in the sampled-data loop of
:mod:`.closed_loop` (same rate, delay, encoders, saturation and friction as the study's runs); what it
measured identifies

* the **kinematic parameters** p = (R, L1_1, L1_2, L1_3, L2_1, L2_2, L2_3, xO2, xO3, yO3) from the
  closure of leg 3 at every sample k (:func:`~.identification.identify_kinematics`,
  ``scipy.optimize.least_squares`` with the analytic Jacobian, on readings smoothed over
  :data:`SMOOTHING_TIME` seconds, :func:`smoothing_samples`):

      C_k = five-bar's direct geometry of (q11, q12)_k,  B3_k = C_k + R e(phi_k),
      A3_k = O3 + L1_3 e(q13_k),                          g_k(p) = |B3_k - A3_k| - L2_3 = 0

  with e(a) = (cos a, sin a), q the actuated encoders and phi the platform sensor's reading;
* the **friction** of each actuated joint i (viscous f_v,i, N m s/rad, and Coulomb f_c,i, N m) by linear
  least squares on the torque the model does not explain (:func:`~.identification.identify_friction`):
  u_i - tau_i(x, xd, xdd; identified design) = f_v,i qd_i + f_c,i sign(qd_i), with x from the
  identified direct geometry of the readings and its rates from a Savitzky-Golay filter.

**What is identifiable from what.** With the three actuated encoders alone the robot has no
redundant measurement (3 readings, 3 degrees of freedom: every q is reached by every design near the
nominal one), so *no* kinematic parameter can be identified from them: the model keeps the nominal
geometry and only the friction is identified. The platform sensor (phi) adds one closure equation per
sample. Its readings are angles, and angles do not change when the whole robot is turned, moved or
scaled: the frame (O1 at the origin, O2 on its x axis: the design's convention, with encoder and phi
zeros along O1 O2) and the size are a **gauge**: g is homogeneous of degree 1 in p, so dg/dp p = g and
the scale is in the Jacobian's null space on the closure. The gauge fixed here is the size,
sum(p) = sum(p_nominal) (:data:`~.identification.GAUGE`); the shape (nine directions) is identified.
The gauge costs nothing in phi: the direct geometry q -> phi is scale-free; C is off by the size's
relative error (about 3e-4 here). The masses and inertias are not identified (kept nominal); neither
are encoder offsets (exact in this simulation).

A robot calibrated with the platform sensor may then run with the actuated encoders only (a lab
mounts the sensor for its calibration): :class:`CalibrationSpec` ``sensors``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from .. import checks
from ..design import Design
from ..errors import InputError
from ..geometry import MODES, alignment_sines, assembly_modes, direct_geometry, inverse_geometry
from ..trajectory import Trajectory
from .conditions import Conditions, ControllerKind, ControllerSpec, Sensor, check_conditions
from .identification import five_bar_point, identify_friction, identify_kinematics, kinematic_vector

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "CalibrationSpec",
    "CalibratedModel",
    "CalibrationMeasurements",
    "calibration_motion",
    "calibration_controller",
    "estimated_poses",
    "measure_calibration",
    "calibrate",
    "smoothed",
    "MIN_RATE",
    "SMOOTHING_TIME",
    "smoothing_samples",
    "check_calibration",
]

MIN_SINE = 0.2
"""Smallest |alignment sine| (Type 1 of each leg, the five-bar's, leg 3's orientation) the calibration
motion may reach on the nominal robot: it stays away from every singularity."""


@dataclass(frozen=True)
class CalibrationSpec:
    """The calibration's motion and measurements (the robustness spec's ``[calibration]`` table).

    The motion (:func:`calibration_motion`) is a Lissajous figure of C about ``centre`` with half-width
    ``amplitude`` in x and y (1 and 2 periods in ``duration``) and phi about the middle of the widest
    non-singular range of orientations there, +- ``rotation`` (3 periods), all sines.

    Attributes
    ----------
    duration : float
        Length of the motion (s).
    amplitude : float
        C's excursion from ``centre`` in x and in y (m).
    rotation : float
        phi's excursion (rad).
    centre : tuple of 2 float
        C's centre (m): default the paper's fixed C (Section 3.2), where the plans run.
    noise : float
        Standard deviation (rad) of white noise added to every calibration reading, after the encoders'
        quantisation (the conditions' ``encoder_bits``).
    sensors : tuple of Sensor
        What the calibration reads: ``(ACTUATORS,)`` identifies the friction only; with ``PLATFORM``
        (a sensor on phi mounted for the calibration) the kinematics too.
    """

    duration: float = field(default=4.0, metadata={"unit": "s", "meaning": "calibration motion's length"})
    amplitude: float = field(default=0.04, metadata={"unit": "m", "meaning": "C's excursion"})
    rotation: float = field(default=0.8, metadata={"unit": "rad", "meaning": "phi's excursion"})
    centre: tuple = field(default=(-0.1, 0.45), metadata={"unit": "m", "meaning": "C's centre"})
    noise: float = field(default=0.0, metadata={"unit": "rad", "meaning": "reading noise (std)"})
    sensors: tuple = field(
        default=(Sensor.ACTUATORS, Sensor.PLATFORM), metadata={"unit": "", "meaning": "what it reads"}
    )

    def __post_init__(self):
        for k, v in check_calibration(self.__dict__).items():
            object.__setattr__(self, k, v)  # frozen

    def as_dict(self) -> dict:
        """JSON-ready fields (sensors as their values)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["centre"] = list(self.centre)
        out["sensors"] = [s.value for s in self.sensors]
        return out


def _bare(name: str) -> str:
    return name


def check_calibration(
    values: dict, *, key=_bare, where: str = "", error: type[InputError] = InputError
) -> dict:
    """The fields of :class:`CalibrationSpec` in ``values`` (every field), checked; ``key``, ``where`` and
    ``error`` as for :func:`~.conditions.check_conditions`."""

    def num(name, **bounds):
        return checks.number(where + key(name), values[name], error=error, **bounds)

    out = {
        "duration": num("duration", above=0, maximum=600),
        "amplitude": num("amplitude", minimum=0, maximum=0.2),
        "rotation": num("rotation", minimum=0, maximum=math.pi),
        "noise": num("noise", minimum=0, maximum=0.1),
    }
    c = values["centre"]
    if isinstance(c, (str, bytes, dict)) or not hasattr(c, "__len__") or len(c) != 2:
        raise error(f"{where}{key('centre')} must be a list of 2 numbers (m), got {c!r}")
    out["centre"] = tuple(
        checks.number(f"{where}{key('centre')}[{i}]", v, error=error) for i, v in enumerate(c)
    )
    sensors = values["sensors"]
    defaults = {f.name: f.default for f in fields(Conditions)}
    out["sensors"] = check_conditions(
        defaults | {"sensors": sensors},
        key=lambda n: key("sensors") if n == "sensors" else n,
        where=where,
        error=error,
    )["sensors"]
    return out


@dataclass(frozen=True)
class CalibratedModel:
    """What a calibration identified: the controllers' model of one robot.

    Attributes
    ----------
    design : Design
        The nominal design with the identified kinematic parameters
        (:data:`~decoupled_rrr.simulation.identification.KINEMATIC_PARAMETERS`; nominal ones where not
        identifiable) and nominal masses and inertias.
    viscous, coulomb : ndarray, shape (3,)
        Identified friction of q11, q12, q13 (N m s/rad, N m).
    kinematics_identified : bool
        False when the calibration read no platform sensor (the geometry is the nominal one).
    closure_rms : float
        RMS of the closure residual g at the solution (m; 0 without the platform sensor).
    samples : int
        Samples the identification used.
    """

    design: Design
    viscous: np.ndarray
    coulomb: np.ndarray
    kinematics_identified: bool
    closure_rms: float
    samples: int

    def friction_torque(self, qd: ArrayLike) -> np.ndarray:
        """f_v qd + f_c sign(qd) (N m), shape of ``qd`` (..., 3) (rad/s)."""
        qd = np.asarray(qd, dtype=float)
        return self.viscous * qd + self.coulomb * np.sign(qd)


def calibration_motion(design: Design, spec: CalibrationSpec, *, samples_per_second: int = 500) -> Trajectory:
    """The excitation motion of :class:`CalibrationSpec` (s, m, rad; derivatives exact).

    x(t) = cx + a sin(w t), y(t) = cy + a sin(2 w t), phi(t) = phi_c + r sin(3 w t), w = 2 pi / duration;
    phi_c is the middle of the widest interval of orientations at C = centre whose |orientation sine|
    exceeds :data:`MIN_SINE` on ``design``.

    Raises
    ------
    InputError
        When the motion comes closer than :data:`MIN_SINE` to a singularity (or out of reach) of the
        design, naming the spec's keys to change.
    """
    s = spec
    cx, cy = s.centre
    grid = np.linspace(-math.pi, math.pi, 721)[:-1]
    poses = np.column_stack([np.full_like(grid, cx), np.full_like(grid, cy), grid])
    with np.errstate(invalid="ignore", divide="ignore"):
        sine = alignment_sines(design, inverse_geometry(design, poses, mask=True)).orientation
    good = np.abs(np.nan_to_num(sine)) > MIN_SINE
    if not np.isfinite(sine).any():  # no leg reaches it, whatever the orientation
        raise InputError(
            f"calibration.centre = {list(s.centre)} m is out of reach of the design at every orientation"
        )
    if not good.any():
        raise InputError(
            f"calibration.centre = {list(s.centre)} m: no orientation there is away from leg 3's singularity"
        )
    # the widest run of good orientations, on the circle
    start = int(np.argmin(good)) if not good.all() else 0
    roll = np.roll(good, -start)
    best, length, run_at = (0, 0), 0, 0
    for i, g in enumerate(np.append(roll, False)):
        if g:
            length += 1
            if length == 1:
                run_at = i
            if length > best[1]:
                best = (run_at, length)
        else:
            length = 0
    step = grid[1] - grid[0]
    phi_c = grid[0] + step * (start + best[0] + (best[1] - 1) / 2)
    n = max(2, int(round(s.duration * samples_per_second)) + 1)
    t = np.linspace(0.0, s.duration, n)
    w = 2.0 * math.pi / s.duration
    k = np.array([1.0, 2.0, 3.0])
    amp = np.array([s.amplitude, s.amplitude, s.rotation])
    arg = t[:, None] * w * k
    x = np.array([cx, cy, phi_c]) + amp * np.sin(arg)
    xd = amp * w * k * np.cos(arg)
    xdd = -amp * (w * k) ** 2 * np.sin(arg)
    xddd = -amp * (w * k) ** 3 * np.cos(arg)
    with np.errstate(invalid="ignore"):
        sines = alignment_sines(design, inverse_geometry(design, x, mask=True))
    worst = {
        "leg 3's orientation": np.abs(sines.orientation),
        "the five-bar's": np.abs(sines.fivebar),
        "a leg's Type 1": np.abs(sines.type1).min(axis=-1),
    }
    for what, v in worst.items():
        low = float(np.nanmin(np.where(np.isfinite(v), v, -1.0)))
        if low < MIN_SINE:
            raise InputError(
                f"calibration: the motion (centre {list(s.centre)} m, amplitude {s.amplitude:g} m, rotation "
                f"{s.rotation:g} rad) comes within |sine| = {low:.3g} of {what} singularity or out of reach "
                f"(at least {MIN_SINE}); lower calibration.amplitude or calibration.rotation"
            )
    return Trajectory(time=t, x=x, xd=xd, xdd=xdd, xddd=xddd)


# ---- the run and the identification -------------------------------------------------------------------
@dataclass(frozen=True)
class CalibrationMeasurements:
    """What the calibration motion measured on one robot, at the control instants (M samples).

    Attributes
    ----------
    time : ndarray, shape (M,)
        s.
    q : ndarray, shape (M, 3)
        Actuated encoder readings (rad): quantised, with the spec's noise.
    phi : ndarray, shape (M,) or None
        Platform sensor readings (rad), None without that sensor.
    tau : ndarray, shape (M, 3)
        Torque applied over each period (N m).
    mu, sigma : int
        The five-bar's and the platform's assembly modes of the motion (+1 or -1; constant along it).
    """

    time: np.ndarray
    q: np.ndarray
    phi: np.ndarray | None
    tau: np.ndarray
    mu: int
    sigma: int


def calibration_controller() -> ControllerSpec:
    """The controller of the calibration motion: joint PD with its default gains (it needs no model
    beyond the nominal inverse geometry and holds any motion away from the singularities)."""
    return ControllerSpec(kind=ControllerKind.JOINT_PD, name="calibration")


def measure_calibration(
    design: Design, conditions: Conditions, spec: CalibrationSpec, *, seed: int
) -> CalibrationMeasurements:
    """Run :func:`calibration_motion` on the robot of ``seed`` (the one ``run_closed_loop(..., seed=seed)``
    simulates) under :func:`calibration_controller` and ``conditions`` (its sensors replaced by the
    spec's), and read it: encoders quantised at the conditions' resolution plus white noise of std
    ``spec.noise`` (rad, from ``numpy.random.default_rng([seed, 1])``).

    Raises
    ------
    InputError
        When the calibration motion fails on that robot (the run says why).
    """
    from dataclasses import replace

    from ..dynamics.inverse import inverse_dynamics
    from .closed_loop import run_closed_loop

    motion = calibration_motion(design, spec)
    tau = inverse_dynamics(design, motion.x, motion.xd, motion.xdd).tau
    c = replace(conditions, sensors=spec.sensors, hold=0.0)
    run = run_closed_loop(design, motion, tau, calibration_controller(), c, seed=seed)
    assert run.q is not None  # run_closed_loop records q
    if not np.isfinite(run.q).all() or not np.isfinite(run.phi).all():
        raise InputError(f"calibration: the calibration motion failed on robot {seed}: {run.reason}")
    rng = np.random.default_rng([seed, 1])
    res = c.resolution

    def read(v):
        return np.round(v / res) * res + (rng.normal(0.0, spec.noise, np.shape(v)) if spec.noise else 0.0)

    phi = read(run.phi) if Sensor.PLATFORM in spec.sensors else None
    mu, sigma = (int(v) for v in assembly_modes(design, motion.x[0]))
    return CalibrationMeasurements(time=run.time, q=read(run.q), phi=phi, tau=run.tau, mu=mu, sigma=sigma)


def estimated_poses(design: Design, m: CalibrationMeasurements) -> np.ndarray:
    """Poses (M, 3) of ``design`` at the readings: C by the five-bar (mode ``m.mu``), phi read or, without
    the platform sensor, leg 3's direct geometry in the motion's platform mode ``m.sigma``."""
    C = five_bar_point(kinematic_vector(design), m.q, m.mu)[0]
    if m.phi is not None:
        return np.column_stack([C, m.phi])
    phi = direct_geometry(design, m.q).phi[:, MODES.index(m.mu), MODES.index(m.sigma)]
    return np.column_stack([C, np.unwrap(phi)])


SMOOTHING_TIME = 0.051
"""Length (s) of the Savitzky-Golay filter (cubic) the readings are smoothed with before the kinematic
identification (51 samples at 1 kHz): the motion is smooth, the quantisation and the noise are not, and an
error in the readings biases a nonlinear least squares (errors in variables) by its variance. A fixed
duration, not a fixed count of samples: 51 samples at 200 Hz (0.255 s) flatten the motion itself by
ten times the quantisation, and the model identified was worse than the nominal one (docs/control.md)."""


MIN_RATE = 300.0
"""Slowest control rate (Hz) a calibration is run at (robustness ``--calibrate`` refuses a slower one).
Measured on the default calibration (examples/robustness_calibration.toml, seeds 0-4, docs/control.md):
at 300, 400, 500, 1000 and 2000 Hz every robot's identified model is closer than the nominal one; at
250 and 200 Hz one robot of five comes out farther (0.54 mm against 0.42, 0.38 against 0.36), with any
window, none included; at 100 and 50 Hz the largest error is twice the nominal model's."""


def smoothing_samples(period: float) -> int:
    """Samples (odd, >= 5) of the smoothing at the control ``period`` (s): :data:`SMOOTHING_TIME` /
    period rounded, the next odd number if even (51 at 1 kHz, 27 at 500 Hz, 13 at 250 Hz)."""
    return max(5, int(round(SMOOTHING_TIME / period)) | 1)


def smoothed(v: ArrayLike, period: float) -> np.ndarray:
    """``v`` (M, ...) read every ``period`` s, smoothed along its first axis by
    :func:`smoothing_samples` samples (cubic)."""
    from scipy.signal import savgol_filter

    v = np.asarray(v, dtype=float)
    return savgol_filter(v, min(smoothing_samples(period), len(v) - (1 - len(v) % 2)), 3, axis=0)


def calibrate(
    design: Design, conditions: Conditions, spec: CalibrationSpec | None = None, *, seed: int
) -> CalibratedModel:
    """Calibrate the robot of ``seed``: :func:`measure_calibration`, then :func:`identify_kinematics`
    (with the platform sensor) and :func:`identify_friction` on the identified design."""
    spec = CalibrationSpec() if spec is None else spec
    m = measure_calibration(design, conditions, spec, seed=seed)
    if m.phi is not None:
        T = conditions.period
        model, rms = identify_kinematics(design, smoothed(m.q, T), smoothed(m.phi, T), mu=m.mu)
    else:
        model, rms = design, 0.0
    viscous, coulomb = identify_friction(model, m.time, estimated_poses(model, m), m.q, m.tau)
    return CalibratedModel(
        design=model,
        viscous=viscous,
        coulomb=coulomb,
        kinematics_identified=m.phi is not None,
        closure_rms=rms,
        samples=len(m.time),
    )
