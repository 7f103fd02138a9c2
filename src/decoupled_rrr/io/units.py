"""Units and names of every CSV column and JSON key the package writes: the one table.

SI with radians everywhere (the API, CSV, JSON). A CSV header carries its unit (``phi_rad``,
``tau1_Nm``; a dimensionless column has none: ``sine``, ``sigma``, ``crossable``); every JSON object
the package writes has a ``"units"`` object mapping the dotted path of each numeric value to its
unit (:func:`units_of`). :data:`CSV_COLUMNS` and :data:`JSON_KEYS` are the table that
``docs/conventions.md`` prints (:func:`markdown_table`; a test keeps the two equal), and
:data:`ALIASES` maps the column names written by earlier versions (``q1``, ``tau1``, ``phi``,
``t_s``) to today's, so that old files stay readable (:func:`canonical`).

Examples
--------
>>> canonical("q1"), canonical("q11_rad"), canonical("comment")
('q11_rad', 'q11_rad', 'comment')
>>> units_of({"duration": 1.5, "limits": {"tau_max": [5.0, 5.0, 5.0]}, "method": "crossing"})
{'duration': 's', 'limits.tau_max': 'N m'}
>>> format_cell(-0.0), format_cell(0.1), format_cell(1e-300), format_cell(float("inf"))
('0', '0.1', '1e-300', 'inf')
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

from ..errors import InputError

__all__ = [
    "Quantity",
    "CSV_COLUMNS",
    "JSON_KEYS",
    "ALIASES",
    "canonical",
    "documented",
    "unit_of",
    "units_of",
    "with_units",
    "plausible_radians",
    "format_cell",
    "markdown_table",
]


class Quantity(NamedTuple):
    """One row of the table: a CSV column or a JSON key (dotted path; ``*`` stands for any one key,
    ``{a,b}`` for either part)."""

    name: str
    unit: str  # "1" for a dimensionless number, "" for a value that is not a number (text, true/false)
    meaning: str
    equation: str = ""
    old: str = ""  # the column's older names, space-separated (read as aliases)
    files: str = ""


_TRAJ, _SIM, _BOTH = "trajectory.csv, torques", "simulation.csv", "trajectory.csv, torques, simulation.csv"


def _legs(name: str, unit: str, meaning: str, equation: str, old: str, files: str) -> list[Quantity]:
    """Three columns, one per leg/actuator: ``name`` with ``{i}`` for the index."""
    return [
        Quantity(name.format(i=i), unit, meaning.format(i=i), equation, old.format(i=i), files)
        for i in (1, 2, 3)
    ]


def _xyphi(order: str, linear: tuple[str, str], angular: tuple[str, str], meaning: str) -> list[Quantity]:
    """x, y and phi derivatives of one order (``"d"``: ``xd_m_s``, ``yd_m_s``, ``phid_rad_s``);
    ``linear`` and ``angular`` are (name suffix, unit)."""
    return [
        Quantity(f"{c}{order}_{suffix}", unit, meaning.format(c=c), "", f"{c}{order}", _TRAJ)
        for c, (suffix, unit) in (("x", linear), ("y", linear), ("phi", angular))
    ]


_ROBOT_CSV = "torques --robot, simulation.csv (--robot)"


def _robot_columns() -> list[Quantity]:
    """The columns a robot file names (``formats.robot_csv``): JOINT is an actuated joint's key in the
    file (``q11_rad``, ``q11d_rad_s``); x, y, phi and their derivatives are the rows above."""
    return [
        Quantity(
            "JOINT_{rad,m}",
            "rad, m",
            "an actuated joint of a robot file, named by its key, in the file's order (m: prismatic)",
            "",
            "",
            _ROBOT_CSV,
        ),
        Quantity("JOINTd_{rad_s,m_s}", "rad/s, m/s", "its rate", "Eq. 7", "", "torques --robot"),
        Quantity("JOINTdd_{rad_s2,m_s2}", "rad/s2, m/s2", "its acceleration", "Eq. 7", "", "torques --robot"),
        Quantity(
            "tau{i}_N",
            "N",
            "effort of actuator i of a robot file that is a prismatic joint (tau{i}_Nm: a revolute one)",
            "Eq. 3",
            "",
            _ROBOT_CSV,
        ),
        Quantity(
            "position_error_m",
            "m",
            "|P simulated - P planned|, the task point's distance to its plan",
            "",
            "",
            "simulation.csv (--robot)",
        ),
    ]


CSV_COLUMNS: tuple[Quantity, ...] = (
    Quantity("time_s", "s", "time", "", "t t_s", _BOTH),  # t_s: between issue 16 and f38ba50
    Quantity("x_m", "m", "x of C, the platform's point shared by legs 1 and 2", "", "x", _BOTH),
    Quantity("y_m", "m", "y of C", "", "y", _BOTH),
    Quantity("phi_rad", "rad", "platform angle phi (absolute, turns accumulate)", "", "phi", _BOTH),
    *_xyphi("d", ("m_s", "m/s"), ("rad_s", "rad/s"), "rate of {c}"),
    *_xyphi("dd", ("m_s2", "m/s2"), ("rad_s2", "rad/s2"), "acceleration of {c}"),
    *_xyphi(
        "ddd",
        ("m_s3", "m/s3"),
        ("rad_s3", "rad/s3"),
        "jerk of {c} (optional on input: gives the exact torque at a singular sample)",
    ),
    *_legs(
        "q1{i}_rad",
        "rad",
        "actuated angle q1{i} (absolute, from x0; unwrapped in simulation.csv)",
        "",
        "q{i}",
        _BOTH,
    ),
    *_legs("qd1{i}_rad_s", "rad/s", "rate of q1{i}", "Eq. 7", "qd{i}", _TRAJ),
    *_legs("qdd1{i}_rad_s2", "rad/s2", "acceleration of q1{i}", "Eq. 7", "qdd{i}", _TRAJ),
    *_legs(
        "tau{i}_Nm",
        "N m",
        "torque of actuator {i} (trajectory.csv: planned, inf where unbounded; "
        "simulation.csv: applied, after any limit)",
        "Eq. 3",
        "tau{i}",
        _BOTH,
    ),
    *_legs("lam{i}_N_per_m", "N/m", "Lagrange multiplier {i}", "Eq. 3", "lam{i}", _TRAJ),
    Quantity(
        "sine",
        "1",
        "orientation-singularity indicator: sin of the angle from C B3 to A3 B3, 0 at a Type 2 "
        "singularity of leg 3",
        "",
        "sine",
        _TRAJ,
    ),
    Quantity(
        "residual_Nm",
        "N m",
        "leg 3's crossing condition t_s^T w_p = w_p,3 with t_s = [0, 0, 1] (0: crossable)",
        "Eqs. 5-6",
        "residual",
        _TRAJ,
    ),
    Quantity(
        "crossable",
        "1",
        "1 where tau is finite; 0 where a singular sample violates Eq. 5 (or its higher-order "
        "conditions) or a leg is at a Type 1 singularity, tau inf there",
        "Eqs. 5-6",
        "crossable",
        _TRAJ,
    ),
    *_robot_columns(),
    Quantity("phi_error_rad", "rad", "phi simulated - phi planned", "", "phi_error", _SIM),
    Quantity(
        "closure_error_m",
        "m",
        "larger of the two loop-closure distances of the MuJoCo model",
        "",
        "closure_error",
        _SIM,
    ),
    Quantity(
        "sigma",
        "1",
        "platform assembly mode sign cross(C B3, A3 B3) (+1, -1; 0 exactly singular)",
        "",
        "sigma",
        _SIM,
    ),
)
"""Every CSV column, in the order written."""

_PLAN, _SIMJ, _SING = "plan summary.json", "summary.json simulation", "singularities --json"
_SWEEP, _ROBUST = "sweep summary.json", "robustness summary.json"
_GEOMETRY = (
    "R",
    "L1_1",
    "L1_2",
    "L1_3",
    "L2_1",
    "L2_2",
    "L2_3",
    "xO2",
    "xO3",
    "yO3",
)  # sweep.settings.PARAMETERS
_DESIGNS = "{best_all_full_rotation,pareto}"


def _keys(files: str, rows) -> list[Quantity]:
    """JSON keys from rows (name, unit, meaning[, equation])."""
    return [Quantity(*r[:3], r[3] if len(r) > 3 else "", "", files) for r in rows]


JSON_KEYS: tuple[Quantity, ...] = (
    *_keys(
        "every summary.json",
        [
            (
                "kind",
                "",
                "what wrote the folder: plan, simulation, robustness, sweep or reproduce "
                "(formats.folders.FolderKind)",
            )
        ],
    ),
    *_keys(
        _PLAN,
        [
            ("method", "", "planning method: polynomial (Case 1), crossing (Case 2), optimal"),
            ("duration", "s", "motion duration T"),
            ("turns", "1", "signed platform turns (negative: clockwise)"),
            ("samples", "1", "rows of trajectory.csv (uniform samples plus the singular instants)"),
            ("singular_times", "s", "instants of the orientation singularities met", "Eq. 9"),
            ("singular_phi", "rad", "phi at those instants"),
            ("singular_phi_deg", "deg", "the same in degrees, for reading"),
            (
                "peak_tau",
                "N m",
                "max |tau_i| per actuator; null for an actuator whose torque is unbounded",
                "Eq. 3",
            ),
            ("unbounded", "", "true when tau is infinite at a singular instant (Case 1)"),
            (
                "pole_coefficient_Nms",
                "N m s",
                "c of |tau_i| ~ c / |t - t_s| at each Type 2 crossing of crossings (k, 3); "
                "only when unbounded",
                "Eqs. 3, 5",
            ),
            ("max_condition_residual", "N m", "largest |t_s^T w_p| at the crossings", "Eqs. 5-6"),
            ("planning_seconds", "s", "wall time of the planning"),
            ("crossing_speeds", "rad/s", "|phid| at each crossing"),
            (
                "sensors_needed",
                "",
                "sensors a digital controller needs for these crossings (docs/control.md)",
            ),
            ("crossings.kind", "", 'each Type 2 crossing of the plan: "leg 3" (orientation) or "five-bar"'),
            ("crossings.time", "s", "its instant"),
            ("crossings.pose", "m, m, rad", "x = [x, y, phi] there"),
            (
                "crossings.t_s",
                "1, 1, 1 (leg 3); 1, 1, rad/m (five-bar)",
                "the uncontrollable twist t_s (kernel of A)",
                "Eq. 5",
            ),
            (
                "crossings.speed",
                "rad/s (leg 3); m/s (five-bar)",
                "speed along t_s: phid, or C's speed along n",
            ),
            (
                "crossings.residual",
                "N m (leg 3); N (five-bar)",
                "t_s^T w_p, 0 where the crossing condition holds",
                "Eqs. 5-6",
            ),
            ("crossings.modes", "1", "the assembly mode that flips (sigma or mu), just before and after"),
            ("limits", "", "the [limits] of the spec checked (empty without one)"),
            ("spin", "", "a spin's period and speeds (empty unless [phi] spin = true)"),
            ("optimiser", "", "the optimiser's report (empty unless method = optimal)"),
            ("units", "", "this table's unit of each numeric value, by dotted path"),
            ("limits.tau_max", "N m", "[limits] tau_max of the spec"),
            ("limits.tau_ok", "", "peak |tau| within tau_max"),
            ("limits.qd_max", "rad/s", "[limits] qd_max of the spec"),
            ("limits.qd_peak", "rad/s", "max |qd1i| per actuator"),
            ("limits.qd_ok", "", "qd_peak within qd_max"),
            ("spin.period", "s", "a spin's period (one turn)"),
            ("spin.periods", "1", "periods of a spin"),
            ("spin.mean_speed", "rad/s", "a spin's mean phid"),
            ("spin.end_speed", "rad/s", "phid at a period's ends"),
            ("optimiser.evaluations", "1", "objective evaluations"),
            ("optimiser.evaluations_per_second", "1/s", "their rate"),
            ("optimiser.objective", "", "what is minimised"),
            ("optimiser.objective_start", "N m", "objective of the crossing plan (the start)"),
            ("optimiser.objective_end", "N m", "objective of the optimised plan"),
            (
                "optimiser.crossing_plan_peak_tau",
                "N m",
                "peak |tau_i| of the crossing plan of the same motion",
            ),
            ("optimiser.crossing_times", "s", "optimised crossing instants", "Eq. 9"),
            (
                "optimiser.crossing_rates",
                "1/s",
                "optimised crossing rates (phid at a crossing / segment angle)",
            ),
            ("optimiser.parameters", "1", "free parameters"),
            ("optimiser.segments_evaluated", "1", "segments of the law evaluated"),
            ("optimiser.grid_samples", "1", "samples per objective evaluation"),
            ("optimiser.converged", "", "the optimiser's own verdict"),
            ("optimiser.end_speed", "rad/s", "optimised phid at a spin period's ends"),
            ("spin.optimiser.*", "", "for a spin: the optimiser.* keys above, on the period"),
        ],
    ),
    *_keys(
        _SIMJ,
        [
            ("simulation.peak_phi_error", "rad", "max |phi simulated - phi planned|"),
            ("simulation.peak_closure_error", "m", "max loop-closure distance of the MuJoCo model"),
            (
                "simulation.crossings_made",
                "",
                "every planned flip of sigma happened on time, no other, phi tracked",
            ),
            ("simulation.feedback", "", "the PD on q added to the feedforward ({kp, kd}), or null"),
            ("simulation.feedback.kp", "N m/rad", "its stiffness"),
            ("simulation.feedback.kd", "N m s/rad", "its damping"),
            ("simulation.torque_limit", "N m", "|tau| limit applied, or null"),
            ("simulation.outcome", "", "one-line verdict"),
            ("simulation.completed", "", "the run reached the plan's end"),
            ("simulation.final_phi_error", "rad", "phi error at the end"),
            ("simulation.rms_phi_error", "rad", "root mean square phi error"),
            ("simulation.peak_q_error", "rad", "max |q1i simulated - planned|, per actuator"),
            ("simulation.peak_C_error", "m", "max |C simulated - planned|"),
            ("simulation.planned_flips", "s, 1", "[t, new sigma] of each planned flip of sigma"),
            ("simulation.simulated_flips", "s, 1", "[t, new sigma] of each simulated flip"),
            (
                "simulation.planned_fivebar_flips",
                "s, 1",
                "[t, new sign] of each planned flip of the five-bar's assembly "
                "mode (sign of cross(A1 C, A2 C))",
            ),
            (
                "simulation.simulated_fivebar_flips",
                "s, 1",
                "[t, new sign] of each simulated flip of the five-bar's mode",
            ),
            ("simulation.saturated_fraction", "1", "share of steps with a torque at the limit"),
            ("simulation.phi_tolerance", "rad", "|phi error| above which the plan counts as lost"),
            ("simulation.crossing_window", "s", "how far from its planned instant a flip may happen"),
            ("simulation.timestep", "s", "MuJoCo time step"),
            ("simulation.integrator", "", "MuJoCo integrator"),
            ("simulation.hold", "", "torque within a step: stage or midpoint"),
            ("simulation.interpolation", "", "interpolation of the planned torques between samples"),
            ("simulation.steps", "1", "MuJoCo steps"),
            ("simulation.wall_seconds", "s", "wall time of the run"),
            ("simulation.plan_singular_times", "s", "the plan's singular_times"),
            ("simulation.design", "", "the design file simulated"),
            ("simulation.plan", "", "the plan folder simulated"),
            (
                "simulation.time_phi_error_exceeded",
                "s",
                "when |phi error| first exceeded phi_tolerance, or null",
            ),
        ],
    ),
    *_keys(
        _SING,
        [
            ("C", "m", "the point C asked for"),
            ("phi_singular_rad", "rad", "orientation-singular phi at C, in [0, 2 pi)", "Eq. 5"),
            ("phi_singular_deg", "deg", "the same in degrees"),
            ("q13_singular_rad", "rad", "q13 at each orientation singularity"),
            (
                "t_s",
                "1, 1, 1",
                "the paper's t_s: the uncontrollable twist at the singularity ([0, 0, 1])",
                "Eq. 5",
            ),
            ("full_rotation", "", "the platform can turn fully at C"),
            ("q13_range_rad", "rad", "[min, max] of q13 over a turn, or null"),
            ("margin", "m", "leg 3's margin to the end of its reach over a turn"),
            ("reason", "", "why the platform cannot turn, or null"),
        ],
    ),
    *_keys(
        _SWEEP,
        [
            ("designs", "1", "designs swept"),
            ("workspace_points", "1", "points of C per design"),
            ("all_full_rotation", "1", "designs whose platform turns fully at every point"),
            ("fivebar_mode_change", "1", "designs whose workspace crosses the five-bar's singularity"),
            ("fraction_full_rotation_mean", "1", "mean share of points with full rotation"),
            ("selected_points", "m", "points of C where the torque is evaluated"),
            ("torque.top_k", "1", "designs ranked for the torque stage"),
            ("torque.max_iter", "1", "optimiser iterations"),
            ("torque.status.*", "1", "designs per torque-stage status"),
            (f"{_DESIGNS}.design", "1", "design index (row of designs.parquet)"),
            (f"{_DESIGNS}.{{{','.join(_GEOMETRY)}}}", "m", "the design's geometric parameters"),
            (f"{_DESIGNS}.fraction_full_rotation", "1", "share of points with full rotation"),
            (f"{_DESIGNS}.all_full_rotation", "", "full rotation at every point"),
            (f"{_DESIGNS}.type1_margin", "m", "smallest margin to a Type 1 singularity"),
            (f"{_DESIGNS}.peak_tau", "N m", "peak |tau| of the torque stage, or null"),
            (f"{_DESIGNS}.toml", "", "the design as a TOML file ready for plan --design"),
            (
                f"{_DESIGNS}.start_mode",
                "1",
                "the five-bar's assembly mode mu at the spec's start point (0: not reached)",
            ),
            (
                f"{_DESIGNS}.{{area_full_mode_pos,area_full_mode_neg}}",
                "m2",
                "full-rotation area of C in mode mu = +1, -1",
            ),
            (
                f"{_DESIGNS}.area_full_today",
                "m2",
                "full-rotation area of C in the start's mode (reached without crossing)",
            ),
            (
                f"{_DESIGNS}.area_gained_by_crossing",
                "m2",
                "full-rotation area of C in the other mode (added by crossing the five-bar's singularity)",
            ),
            (
                "{chunks.geometry,chunks.torque,parts}.{total,reused,computed}",
                "1",
                "tasks of a stage: all, read back, computed",
            ),
            ("{chunks.geometry,chunks.torque,parts}.task_seconds", "s", "summed task time"),
            ("{chunks.geometry,chunks.torque,parts}.seconds", "s", "wall time of the stage"),
            ("{chunks.geometry,chunks.torque,parts}.evaluations", "1", "model evaluations"),
            ("{chunks.geometry,chunks.torque,parts}.evaluations_per_second", "1/s", "their rate"),
            (
                "spec_normalised.*",
                "",
                "the spec as read, every default filled in: its keys are the sweep spec's",
            ),
            (
                "spec_normalised.{sampling.n,sampling.seed,chunks.designs,chunks.points,chunks.torque,torque.selected,"
                "torque.top_k,torque.samples,torque.max_iter,torque.turns,workers}",
                "1",
                "counts and seeds of the spec",
            ),
            (
                "spec_normalised.{workspace.center,workspace.radius,workspace.box,workspace.resolution}",
                "m",
                "the workspace of the spec",
            ),
            (
                "spec_normalised.workspace.fivebar_tol",
                "1",
                "|five-bar sine| below which C counts as singular",
            ),
            ("spec_normalised.torque.duration", "s", "motion duration of the torque stage"),
            ("spec_normalised.start", "m", "start point of C whose five-bar mode is kept without crossing"),
        ],
    ),
    *_keys(
        _ROBUST,
        [
            ("seed", "1", "master seed"),
            ("seeds", "1", "runs per plan and controller"),
            ("runs", "1", "runs in all"),
            ("conditions.rate_hz", "Hz", "controller rate"),
            ("conditions.{delay_periods,encoder_bits}", "1", "computation delay (periods), encoder bits"),
            (
                "conditions.{mass_error,inertia_error,com_error,ripple,torque_factor}",
                "1",
                "relative model errors, torque ripple, saturation factor",
            ),
            ("conditions.length_error", "m", "error on each length"),
            ("conditions.viscous", "N m s/rad", "viscous friction"),
            ("conditions.coulomb", "N m", "Coulomb friction"),
            ("conditions.{hold,timestep}", "s", "hold after the plan's end; physics step"),
            ("controllers.kp", "N m/rad", "joint PD stiffness"),
            ("controllers.kd", "N m s/rad", "joint PD damping"),
            ("controllers.wn", "rad/s", "task-space natural frequency"),
            (
                "controllers.{zeta,sine_full,sine_zero,observe_full,observe_zero}",
                "1",
                "damping ratio; transmission-sine thresholds (docs/control.md)",
            ),
            ("controllers.velocity_cutoff_hz", "Hz", "velocity filter cut-off"),
            ("plans.*.samples", "1", "samples of the plan"),
            ("plans.*.duration", "s", "its duration"),
            ("plans.*.crossings", "s", "its singular instants (leg 3's)"),
            ("plans.*.fivebar_crossings", "s", "its crossings of the five-bar's singularity"),
            ("results.*.*.{runs,successes}", "1", "runs and successes of a plan and controller"),
            (
                "results.*.*.{leg3_crossed,fivebar_crossed}",
                "1",
                "runs whose crossings of leg 3, of the five-bar were made exactly as planned (mode flips)",
            ),
            (
                "results.*.*.{success_rate,p_fail_upper_95}",
                "1",
                "success rate; 95 % upper bound on the failure rate",
            ),
            (
                "results.*.*.{peak_phi_error,final_phi_error}.{median,p95,max}",
                "rad",
                "phi error over the runs",
            ),
            ("results.*.*.peak_tau_max", "N m", "largest peak |tau| over the runs"),
        ],
    ),
    *_keys(
        "singularities --robot --json",
        [
            ("robot", "", "the robot's name"),
            ("pose", "m, m, rad", "the task pose asked for: x, y (and phi for a 3-DOF robot)"),
            ("working_mode", "", "the working mode of the inverse geometry"),
            ("assembly_mode", "", "the named assembly mode the pose is in, or null"),
            ("joints.*", "rad, m", "every tree joint's coordinate at the pose, by its key in the file"),
            (
                "type2",
                "1",
                "Type 2 indicator, |det Phi_p| over the product of its columns' norms (0: singular)",
                "Eq. 5",
            ),
            ("type1", "1", "Type 1 indicator, the same of K (0: singular)"),
            (
                "uncontrollable_twist",
                "m/rad, m/rad, 1",
                "t_s = f_p v_p (v_p the unit kernel of Phi_p): the task twist that spans ker A",
                "Eq. 5",
            ),
            ("loops", "", "the loops (their cut joints) concerned by the Type 2 singularity"),
            ("legs", "", "the actuated joints concerned by the Type 1 singularity"),
        ],
    ),
    *_keys(
        "simulate --robot summary.json",
        [
            ("simulation.robot", "", "the robot's name"),
            ("simulation.robot_file", "", "the robot file simulated"),
            ("simulation.trajectory", "", "the trajectory CSV followed"),
            ("simulation.peak_position_error", "m", "max |P simulated - P planned|"),
            ("simulation.peak_angle_error", "rad", "max |phi simulated - phi planned| (3-DOF), or null"),
            ("simulation.peak_tau", "N m", "max |tau_i| applied per actuator (N for a prismatic one)"),
            ("simulation.tracked", "", "the run completed within the tolerance"),
            (
                "simulation.tolerance",
                "m, rad",
                "|P error| and |phi error| above which the run does not track",
            ),
        ],
    ),
)
"""Every JSON key of plan summaries, their simulation entry, ``singularities --json``, sweep and
robustness summaries (``{a,b}`` in a name: either; ``*``: any one key)."""

ALIASES: dict[str, str] = {o: q.name for q in CSV_COLUMNS for o in q.old.split() if o != q.name}
"""Old CSV column name -> today's (``q1`` -> ``q11_rad``, ``tau1`` -> ``tau1_Nm``, ``t`` and ``t_s``
-> ``time_s``)."""

_SUFFIX_UNITS = (("_deg", "deg"), ("_rad", "rad"), ("_seconds", "s"), ("_hz", "Hz"), ("_Nm", "N m"))
"""A key ending so carries its unit in its name."""


def _pattern(name: str) -> re.Pattern:
    """A key of the table as a regular expression: ``*`` any one key, ``{a,b.c}`` any listed part."""
    out, k = [], 0
    for m in re.finditer(r"\{([^}]*)\}|\*", name):
        out.append(re.escape(name[k : m.start()]))
        out.append("[^.]+" if m[0] == "*" else "(?:" + "|".join(map(re.escape, m[1].split(","))) + ")")
        k = m.end()
    return re.compile("".join(out) + re.escape(name[k:]))


_EXACT = {q.name: q.unit for q in JSON_KEYS if not re.search(r"[*{]", q.name)}
_WILD = sorted(
    ((_pattern(q.name), q.unit, q.name.count("*")) for q in JSON_KEYS if re.search(r"[*{]", q.name)),
    key=lambda w: w[2],
)  # the fewest "any key" first: the most specific wins


def canonical(name: str) -> str:
    """Today's name of a CSV column given by either name (unknown names unchanged)."""
    return ALIASES.get(name, name)


def documented(path: str) -> str | None:
    """The table's unit of the JSON key at a dotted ``path`` (list indices left out), None if the
    table does not have it."""
    if path in _EXACT:
        return _EXACT[path]
    if path.startswith("spin.optimiser."):  # a spin's optimiser report has the optimiser's keys
        return documented(path.removeprefix("spin."))
    for pattern, unit, _ in _WILD:
        if pattern.fullmatch(path):
            return unit
    return None


def unit_of(path: str) -> str | None:
    """The unit of the JSON value at a dotted ``path``: the table's (:func:`documented`), else the
    one its name ends with (``_deg``, ``_rad``, ``_seconds``, ``_hz``, ``_Nm``), else None."""
    unit = documented(path)
    if unit is not None:
        return unit
    leaf = path.rsplit(".", 1)[-1]
    return next((u for suffix, u in _SUFFIX_UNITS if leaf.endswith(suffix)), None)


def _numeric(v) -> bool:
    """A number, or a non-empty list (of lists) of numbers and nulls (a non-finite value is null)."""
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, float)):
        return True
    return isinstance(v, list) and bool(v) and all(x is None or _numeric(x) for x in v)


def units_of(obj, prefix: str = "") -> dict[str, str]:
    """{dotted path: unit} for every numeric value (number or list of numbers) of a JSON-ready
    ``obj`` whose unit is known; a list of objects shares one path (no index); ``"units"`` is skipped."""
    out: dict[str, str] = {}
    if isinstance(obj, list):
        for v in obj:
            if isinstance(v, (dict, list)):
                out.update(units_of(v, prefix))
        return out
    if not isinstance(obj, dict):
        return out
    for k, v in obj.items():
        if k == "units" and not prefix:
            continue
        path = f"{prefix}.{k}" if prefix else str(k)
        if _numeric(v):
            unit = unit_of(path)
            if unit:
                out[path] = unit
        elif isinstance(v, (dict, list)):
            out.update(units_of(v, path))
    return out


def with_units(obj):
    """A JSON-ready dict with its ``"units"`` object (:func:`units_of`) set, last; other values unchanged."""
    if not isinstance(obj, dict):
        return obj
    body = {k: v for k, v in obj.items() if k != "units"}
    return {**body, "units": units_of(body)}


def plausible_radians(value: float, what: str) -> float:
    """``value`` (rad) of an angle given without its unit (a command-line option), refused in one
    line when |value| > 2 pi: most likely degrees (``--pose X Y 90``), not 14 turns.

    >>> plausible_radians(1.5708, "--pose PHI")
    1.5708
    >>> plausible_radians(90, "--pose PHI")
    Traceback (most recent call last):
    ...
    decoupled_rrr.errors.InputError: --pose PHI = 90 is in rad, beyond one turn (|PHI| > 2 pi): 90 deg is 1.5708 rad
    """
    if abs(value) > 2.0 * math.pi:
        raise InputError(
            f"{what} = {value:g} is in rad, beyond one turn (|{what.split()[-1]}| > 2 pi): "
            f"{value:g} deg is {math.radians(value):.5g} rad"
        )
    return value


def format_cell(v: float) -> str:
    """A CSV cell: the shortest text that reads back as the same float (``repr``), ``-0.0`` as ``0``,
    a whole number below 2**53 without its ``.0`` (``0``, ``1``, ``-2``)."""
    if v == 0.0:
        return "0"
    if math.isfinite(v) and v == int(v) and abs(v) < 2.0**53:
        return str(int(v))
    return repr(v)


def markdown_table() -> str:
    """The table of ``docs/conventions.md``: CSV columns, then JSON keys (quoted, as in ``"units"``)."""
    head = "| name | unit | meaning | equation | older names | written in |\n|---|---|---|---|---|---|\n"
    rows = [
        f"| `{q.name}` | {q.unit or '–'} | {q.meaning} | {q.equation} | "
        f"{', '.join(f'`{o}`' for o in q.old.split())} | "
        f"{q.files} |"
        for q in CSV_COLUMNS
    ]
    rows += [
        f'| `"{q.name}"` | {q.unit or "–"} | {q.meaning} | {q.equation} | | {q.files} |' for q in JSON_KEYS
    ]
    return head + "\n".join(rows) + "\n"
