"""The JSON keys, with their units, of the files whose writers sit on the ``io`` layer or read no
dataclass: a plan folder's simulation entry, ``singularities --json`` (and ``--robot``), the sweep's
summary and ``simulate --robot``'s.

Every JSON object the package writes has a ``"units"`` object mapping the dotted path of each
numeric value to its unit (:func:`decoupled_rrr.io.units.units_of`, by this table by default); a
file made from a dataclass documents its keys beside it
(:func:`decoupled_rrr.io.units.dataclass_keys`).

Examples
--------
>>> {q.name: q.unit for q in JSON_KEYS}["simulation.timestep"]
's'
"""

from __future__ import annotations

from .columns import Quantity

__all__ = ["JSON_KEYS", "KIND_KEYS"]

_SIMJ, _SING, _SWEEP = "summary.json simulation", "singularities --json", "sweep summary.json"
_GEOMETRY = tuple("R L1_1 L1_2 L1_3 L2_1 L2_2 L2_3 xO2 xO3 yO3".split())  # sweep.settings.PARAMETERS
_DESIGNS = "{best_all_full_rotation,pareto}"


def _keys(files: str, rows) -> list[Quantity]:
    """JSON keys from rows (name, unit, meaning[, equation])."""
    return [Quantity(r[0], r[1], r[2], r[3] if len(r) > 3 else "", "", files) for r in rows]


KIND_KEYS: tuple[Quantity, ...] = tuple(
    _keys(
        "every summary.json",
        [
            (
                "kind",
                "",
                "what wrote the folder: plan, robot plan, simulation, robustness, envelope, sweep or "
                "reproduce (formats.folders.FolderKind)",
            )
        ],
    )
)
"""The key every summary.json carries, whatever else its table holds (its ``"kind"``)."""

JSON_KEYS: tuple[Quantity, ...] = (
    *KIND_KEYS,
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
"""The JSON keys of the files whose writers sit on this layer or read no dataclass: a plan folder's
simulation entry, ``singularities --json`` and the sweep's summary (``{a,b}`` in a name: either;
``*``: any one key). A file made from a dataclass documents its keys beside it, derived from the
fields (:func:`~decoupled_rrr.io.units.dataclass_keys`):
:data:`decoupled_rrr.planning.summary.SUMMARY_KEYS` (a plan's summary.json),
:data:`decoupled_rrr.robustness.results.SUMMARY_KEYS` (the robustness study's); its writer passes
them (``write_json(..., keys=...)``)."""
