"""The CSV columns the package writes, with their units and older names, and
:class:`~decoupled_rrr.io.columns.Quantity`, the
row of every unit table (a CSV column here, a JSON key in :mod:`decoupled_rrr.io.json_keys` or beside
a dataclass).

SI with radians: a CSV header carries its unit (``phi_rad``, ``tau1_Nm``; a dimensionless column
has none: ``sine``, ``sigma``, ``crossable``). :mod:`decoupled_rrr.io.units` reads these tables
(aliases, lookups, the docs' table).

Examples
--------
>>> [q.name for q in CSV_COLUMNS[:4]]
['time_s', 'x_m', 'y_m', 'phi_rad']
>>> CSV_COLUMNS[3].unit, CSV_COLUMNS[3].old
('rad', 'phi')
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Quantity", "CSV_COLUMNS"]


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
