"""The controllers of :mod:`.control` run by the C library of ``controller/`` (issue 24), through ctypes.

``controller/controller.c`` is the computed-torque controller (and the feedforward and joint-PD
laws) as C99 for a real robot's real-time loop; the closed-loop simulation and the robustness study
call that very code by default (:func:`make_controller`), so what is simulated is what a robot runs.
The Python :class:`~.control.Controller` stays the reference: the C library performs its operations
in its order, on the package's C model generated from the one kernel source (``kernels/c``), and gives
its torques (``tests/test_c_controller.py``: to 1e-12 over whole closed-loop runs).

The shared library is, in this order: ``DECOUPLED_RRR_CONTROLLER_LIB``; the package's own
``decoupled_rrr.simulation._crossing`` (the same C, built by ``setup.py`` when the package is installed:
a wheel's; in a source checkout only if not older than ``controller/``'s sources); or
``controller/libcrossing.so``, built on first use by ``make -C controller libcrossing.so`` (under a
file lock: the study's workers start together). Without any (no compiler, no source tree) the
Python controller runs and a warning says so, once. ``DECOUPLED_RRR_CONTROLLER=python`` chooses the
Python controller.

:func:`export_plan` writes a plan as the library's plan file (``docs/control.md``, "The C library").
"""

from __future__ import annotations

import ctypes
import enum
import functools
import importlib.util
import math
import os
import subprocess
import warnings
from pathlib import Path

import numpy as np

from ..design import Design
from ..dynamics.kernel import constants, flat_constants
from ..errors import InputError
from ..trajectory import Trajectory
from . import lqr
from .conditions import Conditions, ControllerKind, ControllerSpec, LqrObserver, Sensor
from .control import FIVEBAR_SINE_FULL, Controller, Reference, make_reference
from .plan_checks import check_controller_rate, check_plan_conditions
from .reference import checked_torques, torque_interpolant
from .settings import Interpolation

__all__ = [
    "ControllerCode",
    "CController",
    "CONTROLLER_DIR",
    "MAX_LOST",
    "library",
    "load_library",
    "packaged",
    "make_controller",
    "plan_table",
    "export_plan",
    "FORMAT_VERSION",
    "ROW",
    "LQR_ROW",
    "KALMAN_ROW",
    "ControllerParams",
]

CONTROLLER_DIR = Path(__file__).resolve().parents[3] / "controller"
"""The C library's sources (the repository's ``controller/``)."""

FORMAT_VERSION = 3
"""The plan file's format (its first line, ``crossing-plan 3``; 2 adds ``has_point``, the sensor on C;
3 the kind ``lqr``, whose rows carry its gain and damped inverse, :data:`LQR_ROW`)."""

MAX_LOST = 3
"""Lost samples in a row the library bridges by prediction before it reports a fault (3 ms at 1 kHz)."""

ROW = 19
"""Doubles per table row: t_a (s), x, xd, xdd (3 each, SI), q, qd (rad, rad/s), tau (N m)."""

LQR_ROW = 46
"""Doubles per row of an LQR table: :data:`ROW`'s, then :func:`~.lqr.step_columns`' 27 (K, then P)."""

KALMAN_ROW = 139
"""Doubles per row of an LQR table with its Kalman filter (``lqr_observer = "kalman"``, encoders only):
:data:`LQR_ROW`'s, then the filter's 93 (:func:`~.lqr.step_columns`)."""

_KINDS = {
    ControllerKind.FEEDFORWARD: 0,
    ControllerKind.JOINT_PD: 1,
    ControllerKind.COMPUTED_TORQUE: 2,
    ControllerKind.LQR: 3,
}
_STATUS = {-1: "out of reach", -2: "not finite", -3: "lost samples"}


class ControllerCode(str, enum.Enum):
    """Which code runs a controller: the C library (default where it is built) or the Python reference."""

    C = "c"
    PYTHON = "python"


class _Params(ctypes.Structure):
    _fields_ = [
        ("constants", ctypes.c_double * 26),
        ("kind", ctypes.c_int),
        ("period", ctypes.c_double),
        ("lead", ctypes.c_double),
        ("has_phi", ctypes.c_int),
        ("has_point", ctypes.c_int),
        ("mu", ctypes.c_double),
        ("fivebar_crossing", ctypes.c_int),
        ("kp", ctypes.c_double),
        ("kd", ctypes.c_double),
        ("wn", ctypes.c_double),
        ("zeta", ctypes.c_double),
        ("sine_full", ctypes.c_double),
        ("sine_zero", ctypes.c_double),
        ("observe_full", ctypes.c_double),
        ("observe_zero", ctypes.c_double),
        ("velocity_cutoff_hz", ctypes.c_double),
        ("fivebar_sine_full", ctypes.c_double),
        ("max_lost", ctypes.c_int),
    ]


class _State(ctypes.Structure):
    _fields_ = [
        ("p", _Params),
        ("table", ctypes.c_void_p),
        ("rows", ctypes.c_size_t),
        ("a", ctypes.c_double),
        ("q_p", ctypes.c_double * 3),
        ("q_v", ctypes.c_double * 3),
        ("x_p", ctypes.c_double * 3),
        ("x_v", ctypes.c_double * 3),
        ("k", ctypes.c_uint64),
        ("lost", ctypes.c_int),
        ("issue_leg", ctypes.c_int),
        ("pose", ctypes.c_double * 3),
        ("sine", ctypes.c_double),
        ("z", ctypes.c_double * 6),
        ("row", ctypes.c_size_t),
        ("delay", ctypes.c_int),
        ("z_hat", ctypes.c_double * 6),
        ("u", ctypes.c_double * 27),
    ]


ControllerParams = _Params
"""controller.h's ``crossing_params`` (ctypes), what ``crossing_load`` fills from a plan file."""

_D3 = ctypes.c_double * 3
_D2 = ctypes.c_double * 2


def _stale(lib: Path) -> bool:
    kernels = Path(__file__).resolve().parents[1] / "kernels" / "c"  # the model: drr_kernels.c
    sources = [CONTROLLER_DIR / n for n in ("controller.c", "controller.h", "model.c", "Makefile")]
    sources += [kernels / n for n in ("drr_kernels.c", "drr_generated.c", "drr_source.h")]
    return not lib.exists() or any(s.stat().st_mtime > lib.stat().st_mtime for s in sources if s.exists())


def _build() -> tuple[Path | None, str]:
    """Build ``controller/libcrossing.so`` if it is missing or older than its sources."""
    lib = CONTROLLER_DIR / "libcrossing.so"
    if not (CONTROLLER_DIR / "controller.c").exists():
        return None, f"its sources are not here ({CONTROLLER_DIR} has no controller.c)"
    if not _stale(lib):
        return lib, ""
    import fcntl

    with open(CONTROLLER_DIR / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one builder at a time; the others then find it built
        if _stale(lib):
            try:
                run = subprocess.run(
                    ["make", "-s", "-C", str(CONTROLLER_DIR), "libcrossing.so"],
                    capture_output=True,
                    text=True,
                )
            except OSError as err:
                return None, f"make could not run ({err})"
            if run.returncode != 0:
                last = (run.stderr.strip().splitlines() or ["no message"])[-1]
                return None, f"make -C {CONTROLLER_DIR} libcrossing.so failed: {last}"
    return lib, ""


def packaged() -> Path | None:
    """The library ``setup.py`` built into the package (``simulation/_crossing*.so``), or None if it
    is not there or, in a source checkout, older than ``controller/``'s sources."""
    spec = importlib.util.find_spec(f"{__package__}._crossing")  # found, not imported (a ctypes library)
    if spec is None or not spec.origin:
        return None
    path = Path(spec.origin)
    if (CONTROLLER_DIR / "controller.c").exists() and _stale(path):
        return None
    return path


@functools.cache
def library() -> ctypes.CDLL | None:
    """The loaded C library, or None (a warning, once, says why; the Python controller then runs)."""
    given = os.environ.get("DECOUPLED_RRR_CONTROLLER_LIB")
    skipped = ""
    if not given and (own := packaged()) is not None:
        try:
            return load_library(own)
        except (OSError, RuntimeError, AttributeError) as err:  # a foreign or broken build, or one
            # without controller.h's functions: controller/'s instead
            skipped = f"{own} cannot be loaded ({err}); "
    path, why = (Path(given), "") if given else _build()
    why = skipped + why
    if path is None:
        warnings.warn(f"the C controller is not available ({why}): the Python controller runs", stacklevel=2)
        return None
    try:
        return load_library(path)
    except OSError as err:
        warnings.warn(
            f"the C controller {path} cannot be loaded ({err}): the Python controller runs", stacklevel=2
        )
        return None


def load_library(path) -> ctypes.CDLL:
    """The library at ``path`` (a ``libcrossing.so``), its functions typed; raises OSError if it cannot
    be loaded and RuntimeError if its structures are not this binding's."""
    lib = ctypes.CDLL(str(path))
    lib.crossing_sizeof.restype = ctypes.c_size_t
    lib.crossing_sizeof.argtypes = [ctypes.c_int]
    sizes = (lib.crossing_sizeof(0), lib.crossing_sizeof(1), lib.crossing_sizeof(2))
    if sizes != (ctypes.sizeof(_Params), ctypes.sizeof(_State), FORMAT_VERSION):
        raise RuntimeError(
            f"{path}: its structures ({sizes[:2]} bytes) or its version ({sizes[2]}) are not this "
            f"binding's ({ctypes.sizeof(_Params)}, {ctypes.sizeof(_State)}; {FORMAT_VERSION}); rebuild it"
        )
    lib.crossing_init.restype = ctypes.c_int
    lib.crossing_init.argtypes = [
        ctypes.POINTER(_State),
        ctypes.POINTER(_Params),
        ctypes.c_void_p,
        ctypes.c_size_t,
    ]
    lib.crossing_step.restype = ctypes.c_int
    lib.crossing_step.argtypes = [
        ctypes.POINTER(_State),
        _D3,
        ctypes.c_double,
        ctypes.POINTER(ctypes.c_double),
        ctypes.c_int,
        _D3,
    ]
    lib.crossing_load.restype = ctypes.c_int
    lib.crossing_load.argtypes = [
        ctypes.c_char_p,
        ctypes.POINTER(_Params),
        ctypes.c_void_p,
        ctypes.c_size_t,
        ctypes.POINTER(ctypes.c_size_t),
        ctypes.POINTER(ctypes.c_int),
    ]
    lib.crossing_model.restype = None
    lib.crossing_model.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    return lib


def _params(
    spec: ControllerSpec, design: Design, reference: Reference, conditions: Conditions, max_lost: int
):
    p = _Params()
    p.constants[:] = flat_constants(constants(design)).tolist()
    p.kind = 4 if _kalman(spec, conditions) else _KINDS[spec.kind]  # 4: CROSSING_LQR_KALMAN
    p.period = conditions.period
    p.lead = (conditions.delay_periods + 0.5) * conditions.period
    p.has_phi = int(Sensor.PLATFORM in conditions.sensors)
    p.has_point = int(Sensor.POINT in conditions.sensors)
    p.mu = float(reference.mu)
    p.fivebar_crossing = int(reference.fivebar_crossing)
    for name in ("kp", "kd", "wn", "zeta", "sine_full", "sine_zero", "observe_full", "observe_zero"):
        setattr(p, name, float(getattr(spec, name)))
    p.velocity_cutoff_hz = float(spec.velocity_cutoff_hz)
    p.fivebar_sine_full = FIVEBAR_SINE_FULL
    p.max_lost = int(max_lost)
    return p


def plan_table(reference: Reference, times, lqr_columns=None) -> np.ndarray:
    """The library's table (K, 19) of a reference tabulated at the aim instants ``times`` (K,), s:
    t_a, x, xd, xdd, q, qd, tau per row (C order, float64); (K, 46) with ``lqr_columns`` (K, 27), the
    LQR's gain and damped inverse per row (:func:`~.lqr.step_columns`)."""
    r = reference
    t = np.asarray(times, dtype=float).reshape(-1, 1)
    parts = [t, r.x, r.xd, r.xdd, r.q, r.qd, r.tau] + ([] if lqr_columns is None else [lqr_columns])
    return np.ascontiguousarray(np.hstack(parts), dtype=np.float64)


def _lqr_columns(spec: ControllerSpec, design: Design, reference: Reference, conditions: Conditions):
    if spec.kind is not ControllerKind.LQR:
        return None
    c = conditions
    kalman = ((c.delay_periods + 0.5) * c.period, c.delay_periods) if _kalman(spec, c) else None
    return lqr.step_columns(design, reference, spec.lqr_q, spec.lqr_r, c.period, kalman)


class CController:
    """A :class:`~.control.Controller` run by the C library: the same constructor and ``torque``.

    ``torque(k, q_m, phi_m)`` must be called at k = 0, 1, 2, ... in turn (the library counts its
    instants); ``issue`` says, as the Python controller's, why the last torque is not finite.
    ``status`` is the library's last ``crossing_status`` (0: OK).
    """

    def __init__(
        self,
        spec: ControllerSpec,
        design: Design,
        reference: Reference,
        conditions: Conditions,
        *,
        times=None,
        max_lost: int = MAX_LOST,
        lib: ctypes.CDLL | None = None,
    ):
        self.lib = lib or library()
        if self.lib is None:
            raise RuntimeError("the C controller library is not available (see the warning)")
        self.spec, self.kind = spec, spec.kind
        if times is None:
            times = np.arange(len(reference.tau)) * conditions.period
        lqr_columns = _lqr_columns(spec, design, reference, conditions)
        self.table = plan_table(reference, times, lqr_columns)  # kept alive: the library reads it in place
        self.params = _params(spec, design, reference, conditions, max_lost)
        self.state = _State()
        code = self.lib.crossing_init(
            ctypes.byref(self.state), ctypes.byref(self.params), self.table.ctypes.data, len(self.table)
        )
        if code != 0:
            raise InputError(
                f"the C controller refuses the {spec.name} controller's parameters or plan (code {code})"
            )
        self._q, self._C, self._tau = _D3(), _D2(), _D3()
        self._step = self.lib.crossing_step
        self._has_phi = bool(self.params.has_phi)
        self._has_point = bool(self.params.has_point)
        self.issue = ""
        self.status = 0

    def torque(self, k: int, q_m, phi_m=None, C_m=None, *, valid: bool = True) -> np.ndarray:
        """The torque (3,), N m, at control instant k (``valid`` False: a lost sample), from the
        encoders ``q_m`` (3, rad), ``phi_m`` (rad; None without the platform sensor) and ``C_m``
        (m, a pair: C measured, ``Sensor.POINT``; None without that sensor)."""
        if k != self.state.k:
            raise ValueError(f"the C controller steps in turn: instant {self.state.k} is next, not {k}")
        if (C_m is not None) != self._has_point:
            raise ValueError(
                f"the C controller {'has' if self._has_point else 'has no'} sensor on C (conditions' "
                f"sensors), but C_m is {'None' if C_m is None else 'given'} at instant {k}"
            )
        q, C = self._q, self._C
        q[0], q[1], q[2] = q_m
        if C_m is not None:
            C[0], C[1] = C_m
        phi = float(phi_m) if phi_m is not None else 0.0
        self.status = self._step(ctypes.byref(self.state), q, phi, C, int(valid), self._tau)
        tau = np.array(self._tau[:])
        self.issue = ""
        if self.status == -1:
            xp, leg = self.state.pose, self.state.issue_leg
            L = self.params.lead
            self.issue = (
                f"its predicted pose [{xp[0]:.6g} m, {xp[1]:.6g} m, {xp[2]:.6g} rad] (the measured one "
                f"moved on by the estimated velocity over {L:.3g} s) is out of reach of leg {leg} of the "
                "nominal design"
            )
        return tau


def _kalman(spec: ControllerSpec, conditions: Conditions) -> bool:
    """The LQR on its Kalman filter (encoders only): the library's kind CROSSING_LQR_KALMAN."""
    kalman = spec.lqr_observer is LqrObserver.KALMAN and Sensor.PLATFORM not in conditions.sensors
    return spec.kind is ControllerKind.LQR and kalman


def make_controller(
    spec: ControllerSpec,
    design: Design,
    reference: Reference,
    conditions: Conditions,
    *,
    code: ControllerCode | str | None = None,
):
    """The controller of a run: a :class:`CController` (every kind) when the library is built and
    ``code`` is C (default: ``DECOUPLED_RRR_CONTROLLER``, else C), else the Python
    :class:`~.control.Controller`. The library has the sensor on C and, for a plan through the
    five-bar's singularity, the three-circle estimate of C (:func:`~.estimation.three_circle_point`)."""
    if code is None:
        code = os.environ.get("DECOUPLED_RRR_CONTROLLER", ControllerCode.C.value)
    try:
        code = ControllerCode(code)
    except ValueError:
        raise InputError(
            f"the controller code must be one of {[c.value for c in ControllerCode]}, got {code!r}"
        ) from None
    if code is ControllerCode.C and library() is not None:
        return CController(spec, design, reference, conditions)
    return Controller(spec, design, reference, conditions)


def export_plan(
    path,
    design: Design,
    trajectory: Trajectory,
    tau,
    spec: ControllerSpec,
    conditions: Conditions,
    *,
    max_lost: int = MAX_LOST,
) -> int:
    """Write a plan as the C library's plan file (text; ``docs/control.md``); returns its rows.

    The table is the reference the simulator's controller reads: the plan tabulated at the aim
    instants t_a,k = t_0 + k T + (d + 1/2) T of every control period of the run (the plan, then the
    conditions' hold at its final pose), with the plan's torque through the same cubic interpolant
    (and, for the LQR, its gain and damped inverse per row, with its Kalman filter that filter's
    matrices: :func:`~.lqr.step_columns`). Every number is written as Python's ``repr`` (shortest
    round-trip), so the library reads back the very doubles. Refused (:class:`InputError`), as a run
    would be: a rate too slow for the plan, a ``wn`` above the rate's Nyquist pulsation
    (:func:`~decoupled_rrr.simulation.plan_checks.check_plan_conditions`,
    :func:`~decoupled_rrr.simulation.plan_checks.check_controller_rate`).
    """
    check_plan_conditions(design, trajectory, conditions)
    check_controller_rate(spec, conditions)
    tr, c = trajectory, conditions
    tau = np.asarray(tau, dtype=float)
    tau, _ = checked_torques(tr, tau, None)
    T, lead = c.period, (c.delay_periods + 0.5) * c.period
    periods = math.ceil((float(tr.time[-1] - tr.time[0]) + c.hold) / T)  # as run_closed_loop's
    t_a = tr.time[0] + T * np.arange(periods) + lead
    ref = make_reference(design, tr, torque_interpolant(tr.time, tau, Interpolation.CUBIC), t_a)
    p = _params(spec, design, ref, c, max_lost)
    table = plan_table(ref, t_a, _lqr_columns(spec, design, ref, c))
    gains = (
        p.kp, p.kd, p.wn, p.zeta, p.sine_full, p.sine_zero, p.observe_full, p.observe_zero,
        p.velocity_cutoff_hz, p.fivebar_sine_full,
    )  # fmt: skip
    lines = [
        f"crossing-plan {FORMAT_VERSION}",
        f"# {spec.name} controller of a {float(tr.time[-1] - tr.time[0]):g} s plan, hold {c.hold:g} s, "
        f"{c.rate_hz:g} Hz, {c.delay_periods} period(s) of delay; written by decoupled_rrr",
        f"kind {spec.kind.value}{'_kalman' if _kalman(spec, c) else ''}",
        f"period {p.period!r}",
        f"lead {p.lead!r}",
        f"has_phi {p.has_phi}",
        f"has_point {p.has_point}",
        f"mu {p.mu!r}",
        f"fivebar_crossing {p.fivebar_crossing}",
        "constants " + " ".join(repr(float(v)) for v in p.constants),
        "# kp kd wn zeta sine_full sine_zero observe_full observe_zero velocity_cutoff_hz fivebar_sine_full",
        "gains " + " ".join(repr(float(v)) for v in gains),
        f"max_lost {p.max_lost}",
        f"rows {len(table)}",
        "# t_a x y phi xd yd phid xdd ydd phidd q11 q12 q13 qd11 qd12 qd13 tau1 tau2 tau3"
        + (" K (3 x 6, by rows) P (3 x 3, by rows)" if table.shape[1] >= LQR_ROW else "")
        + (" L (6 x 3) Phi (6 x 6) Gam (6 x 3) H (3 x 6) q (3)" if table.shape[1] > LQR_ROW else ""),
    ]
    if not np.isfinite(table).all():
        raise InputError("the plan's reference is not finite: it cannot be written as a controller table")
    body = "\n".join(" ".join(map(repr, row)) for row in table.tolist())
    Path(path).write_text("\n".join(lines) + "\n" + body + "\n")
    return len(table)
