"""One unit convention (issue 16): SI with radians in the API, CSV and JSON; headers and keys that
carry their unit; every column and key in one table of docs/conventions.md; files of the earlier
column names still read; CSV cells that read back bit-identical; spec angles with explicit units.
"""

from __future__ import annotations

import csv
import json
import math
import re
import struct

import numpy as np
import pytest
from test_trust_cli import ROOT, cli, one_line

from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.errors import InputError
from decoupled_rrr.formats.plans import read_plan, write_plan
from decoupled_rrr.formats.simulation_csv import SIMULATION_COLUMNS
from decoupled_rrr.formats.trajectory_csv import (
    INPUT_COLUMNS,
    JERK_COLUMNS,
    OUTPUT_COLUMNS,
    read_trajectory_csv,
    write_csv_table,
)
from decoupled_rrr.io import units
from decoupled_rrr.io.columns import CSV_COLUMNS
from decoupled_rrr.io.json_io import json_ready
from decoupled_rrr.io.json_keys import JSON_KEYS, KIND_KEYS
from decoupled_rrr.planning import MotionSpec, plan_motion
from decoupled_rrr.planning.spec import load_spec
from decoupled_rrr.planning.summary import SUMMARY_KEYS as PLAN_KEYS

DOC = ROOT / "docs" / "conventions.md"


def robustness_keys():
    from decoupled_rrr.robustness.results import SUMMARY_KEYS

    return SUMMARY_KEYS


def all_keys():
    """Every JSON key of the docs' table: a plan's summary, io.json_keys' files, the robustness summary."""
    return (*PLAN_KEYS, *JSON_KEYS, *robustness_keys())


KEYS = {  # the table each file is written with (the first name that ends the file's)
    "simulation/summary.json": (*PLAN_KEYS, *JSON_KEYS),
    "summary.json": (*PLAN_KEYS, *KIND_KEYS),  # a plan folder's
    "singularities": JSON_KEYS,
}


def json_paths(obj, prefix=""):
    """(dotted path, value) of every leaf of a JSON document; list items share their list's path,
    an empty object or list is a leaf."""
    if isinstance(obj, dict) and obj:
        for k, v in obj.items():
            yield from json_paths(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(obj, list) and any(isinstance(v, dict) for v in obj):
        for v in obj:
            yield from json_paths(v, prefix)
    else:
        yield prefix, obj


def numeric(v) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) or (
        isinstance(v, list) and bool(v) and all(x is None or numeric(x) for x in v)
    )


# ---- 1. one table, and it cannot go stale ------------------------------------------------------
def test_the_docs_table_is_the_code_table():
    text = DOC.read_text()
    m = re.search(
        r"<!-- units table: io.units.markdown_table\(planning.summary.SUMMARY_KEYS \+ "
        r"io.json_keys.JSON_KEYS \+ robustness.results.SUMMARY_KEYS\) -->\n"
        r"(.*?)<!-- end of the units table -->",
        text,
        re.S,
    )
    assert m and m.group(1) == units.markdown_table(all_keys())
    for table in (CSV_COLUMNS, all_keys()):
        assert len({q.name for q in table}) == len(table)
    names = [q.name for q in CSV_COLUMNS + all_keys()]
    for q in CSV_COLUMNS:  # a header names its unit, except a dimensionless column
        assert q.unit and (q.unit == "1") == (q.name in ("sine", "crossable", "sigma")), q
    # the undocumented columns are documented
    assert {"sine", "residual_Nm", "crossable", "sigma", "lam1_N_per_m", "lam3_N_per_m"} <= set(names)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """What plan (Case 1 with limits, an optimal spin, Case 2), torques, simulate and singularities
    --json write: {file name: header or parsed JSON}."""
    d = tmp_path_factory.mktemp("written")
    specs = {
        "case1": 'method = "polynomial"\nsamples = 201\n[limits]\ntau_max = [5.0, 5.0, 5.0]\n'
        "qd_max = [1.0, 1.0, 1.0]\n",
        "spin": 'method = "optimal"\nsamples = 201\nduration = 2.0\n'
        "[phi]\nstart_deg = 90.0\nturns = 2.0\nspin = true\n"
        "[optimal]\nmax_iter = 5\n",
        "case2": "samples = 201\n[phi]\nstart_rad = 1.5707963267948966\n",
    }
    out = {}
    for name, text in specs.items():
        (d / f"{name}.toml").write_text(text)
        code, _, err = cli("plan", "--spec", d / f"{name}.toml", "--output", d / name)
        assert code in (0, 3), err
        out[f"{name}/summary.json"] = json.loads((d / name / "summary.json").read_text())
        out[f"{name}/trajectory.csv"] = (d / name / "trajectory.csv").read_text().splitlines()[0].split(",")
    code, _, err = cli("torques", "--trajectory", d / "case2" / "trajectory.csv", "--output", d / "t.csv")
    assert code == 0, err
    out["torques"] = (d / "t.csv").read_text().splitlines()[0].split(",")
    code, _, err = cli("simulate", "--plan", d / "case2", "--feedback", "50,2", "--torque-limit", "30")
    assert code == 0, err
    sim = next(d.rglob("simulation.csv"))  # where simulate writes it (its folder may change)
    out["simulation.csv"] = sim.read_text().splitlines()[0].split(",")
    summaries = [p for p in d.rglob("summary.json") if "simulation" in json.loads(p.read_text())]
    assert summaries, "simulate wrote no summary with a 'simulation' entry"
    out["simulation/summary.json"] = json.loads(summaries[0].read_text())
    code, text, err = cli("singularities", "--x", -0.1, "--y", 0.45, "--json")
    assert code == 0, err
    out["singularities"] = json.loads(text)
    return out


def test_every_column_and_key_written_is_in_the_table_with_its_unit(written):
    columns = {q.name for q in CSV_COLUMNS}
    for name, content in written.items():
        if isinstance(content, list):  # a CSV header
            assert set(content) <= columns, (name, sorted(set(content) - columns))
            continue
        paths = dict(json_paths({k: v for k, v in content.items() if k != "units"}))
        keys = next(k for suffix, k in KEYS.items() if name.endswith(suffix))
        missing = sorted(p for p in paths if units.documented(p, keys) is None)
        assert not missing, f"{name}: keys not in docs/conventions.md's table: {missing}"
        # every numeric value has its unit in the file, the table's
        want = {p: units.documented(p, keys) for p, v in paths.items() if numeric(v)}
        assert content["units"] == {p: u for p, u in want.items() if u}, name
        assert all(want.values()), (
            f"{name}: numeric keys documented as text: {[p for p, u in want.items() if not u]}"
        )
    # not vacuous: the plans' and the simulation's own keys were there
    assert written["case1/summary.json"]["units"]["pole_coefficient_Nms"] == "N m s"
    assert written["spin/summary.json"]["units"]["spin.optimiser.crossing_times"] == "s"
    assert written["simulation/summary.json"]["units"]["simulation.feedback.kp"] == "N m/rad"
    assert written["singularities"]["units"]["q13_singular_rad"] == "rad"
    assert set(written["torques"]) == set(INPUT_COLUMNS + JERK_COLUMNS + OUTPUT_COLUMNS)
    assert written["simulation.csv"] == list(SIMULATION_COLUMNS)


def test_sweep_and_robustness_summaries_carry_their_units(tmp_path):
    import pandas as pd
    from test_sweep import small_spec

    from decoupled_rrr.robustness import RobustnessSpec
    from decoupled_rrr.robustness.stats import summarise
    from decoupled_rrr.sweep import parse_spec, run_sweep

    run_sweep(parse_spec(small_spec()), tmp_path, scheduler="synchronous")
    sweep = json.loads((tmp_path / "summary.json").read_text())
    spec = RobustnessSpec()
    runs = pd.DataFrame(
        {
            "plan": ["a", "a"],
            "controller": ["pd", "pd"],
            "kind": ["joint_pd"] * 2,
            "success": [True, False],
            "peak_phi_error": [0.01, 0.3],
            "final_phi_error": [0.0, 0.2],
            "peak_tau": [3.0, 4.0],
        }
    )
    robust = {
        "seed": 1,
        "seeds": 2,
        "runs": 2,
        "conditions": spec.conditions.as_dict(),
        "controllers": [c.as_dict() for c in spec.controllers],
        "results": summarise(runs),
        "plans": {"a": {"samples": 3, "duration": 1.5, "crossings": [0.5]}},
    }
    robust_keys = (*JSON_KEYS, *robustness_keys())  # what results.write_outputs writes it with
    for content, keys in ((sweep, JSON_KEYS), (units.with_units(robust, robust_keys), robust_keys)):
        paths = dict(json_paths({k: v for k, v in content.items() if k != "units"}))
        undocumented = sorted(p for p, v in paths.items() if numeric(v) and not units.unit_of(p, keys))
        assert not undocumented
        assert all(content["units"][p] for p, v in paths.items() if numeric(v))
    assert sweep["units"]["pareto.L2_3"] == "m" and sweep["units"]["chunks.geometry.seconds"] == "s"
    assert units.with_units(robust, robust_keys)["units"]["results.a.pd.peak_phi_error.p95"] == "rad"


# ---- 2. files written by the earlier version stay readable ----------------------------------------
OLD_TRAJECTORY = (
    "t,x,y,phi,xd,yd,phid,xdd,ydd,phidd,xddd,yddd,phiddd,q1,q2,q3,qd1,qd2,qd3,qdd1,qdd2,qdd3,"
    "tau1,tau2,tau3,lam1,lam2,lam3,sine,residual,crossable"
).split(",")
"""The header ``plan`` wrote before issue 16."""


def test_a_plan_folder_written_the_old_way_reads_the_same(tmp_path):
    plan = plan_motion(PAPER_DESIGN, MotionSpec(samples=101))
    write_plan(plan, tmp_path / "new")
    new = read_plan(tmp_path / "new")
    write_plan(plan, tmp_path / "old")
    rows = (tmp_path / "old" / "trajectory.csv").read_text().splitlines()
    assert [units.canonical(c) for c in OLD_TRAJECTORY] == rows[0].split(",")
    # the old writer: repr of every float, -0.0 kept
    table = np.genfromtxt(tmp_path / "new" / "trajectory.csv", delimiter=",", skip_header=1)
    text = (
        ",".join(OLD_TRAJECTORY) + "\n" + "".join(",".join(repr(v) for v in r) + "\n" for r in table.tolist())
    )
    (tmp_path / "old" / "trajectory.csv").write_text(text)
    old = read_plan(tmp_path / "old")
    for field in ("tau", "q", "qd", "qdd"):  # a folder read back is a Plan (issue 21)
        np.testing.assert_array_equal(getattr(old.dynamics, field), getattr(new.dynamics, field))
        np.testing.assert_array_equal(getattr(new.dynamics, field), getattr(plan.dynamics, field))
    np.testing.assert_array_equal(old.trajectory.x, plan.trajectory.x)
    np.testing.assert_array_equal(old.trajectory.xddd, plan.trajectory.xddd)
    # torques on the old file: today's header, the same numbers
    code, _, err = cli(
        "torques", "--trajectory", tmp_path / "old" / "trajectory.csv", "--output", tmp_path / "t.csv"
    )
    assert code == 0, err
    again = np.genfromtxt(tmp_path / "t.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(
        np.column_stack([again[f"tau{i}_Nm"] for i in (1, 2, 3)]), plan.dynamics.tau
    )


def test_a_column_given_under_both_names_is_refused(tmp_path):
    f = tmp_path / "both.csv"
    f.write_text("t,x_m,y,phi,xd,yd,phid,xdd,ydd,phidd,x\n" + "0,-0.1,0.45,1,0,0,0,0,0,0,-0.1\n")
    with pytest.raises(
        InputError, match=r"column 'x' appears twice \(as 'x_m' and 'x'\) \(columns 2 and 11\)"
    ):
        read_trajectory_csv(f)
    f.write_text(
        "time_s,x_m,y_m,phi_rad,xd_m_s,yd_m_s,phid_rad_s,xdd_m_s2,ydd_m_s2\n0,-0.1,0.45,1,0,0,0,0,0\n"
    )
    with pytest.raises(InputError, match=r"missing column\(s\) phidd_rad_s2 \(or phidd\)"):
        read_trajectory_csv(f)
    # the caller's names (old or new) find the column under either name in the file
    f.write_text("t,x,y,phi,xd,yd,phid,xdd,ydd,phidd,tau1_Nm\n0,-0.1,0.45,1,0,0,0,0,0,0,2.5\n")
    assert read_trajectory_csv(f, extra=["tau1"])[2]["tau1"].tolist() == [2.5]
    assert read_trajectory_csv(f, optional=["tau1_Nm"])[2]["tau1_Nm"].tolist() == [2.5]


# ---- 3. round-trip precision, no noise ----------------------------------------------------------
def test_csv_cells_read_back_bit_identical_and_shortest(tmp_path):
    rng = np.random.default_rng(16)
    bits = rng.integers(0, 2**64 - 1, size=4000, dtype=np.uint64)
    values = bits.view(np.float64)
    values = values[np.isfinite(values)]  # every finite float: subnormals, huge, tiny
    values = np.concatenate(
        [
            values,
            rng.normal(size=500),
            rng.normal(size=500) * 1e-12,
            [0.0, -0.0, 1.0, -2.0, 0.1, 1 / 3, 2.0**53, 2.0**53 + 2, 5e-324, -np.inf, np.inf],
        ]
    )
    table = values[: len(values) // 4 * 4].reshape(-1, 4)
    write_csv_table(tmp_path / "a.csv", ["a", "b", "c", "d"], table)
    with open(tmp_path / "a.csv", newline="") as f:
        cells = list(csv.reader(f))[1:]
    back = np.array([[float(c) for c in row] for row in cells])
    want = np.where(table == 0.0, 0.0, table)  # -0.0 written 0
    assert [struct.pack("<d", v) for v in back.ravel()] == [struct.pack("<d", v) for v in want.ravel()]
    flat = [c for row in cells for c in row]
    assert "-0.0" not in flat and "-0" not in flat
    for c, v in zip(flat, table.ravel(), strict=True):  # shortest: no longer than repr, which is shortest
        assert len(c) <= len(repr(float(v))), (c, v)
    # the plan's file reads back to the model's arrays, bit for bit
    plan = plan_motion(PAPER_DESIGN, MotionSpec(samples=51))
    write_plan(plan, tmp_path / "P")
    cells = {
        c
        for line in (tmp_path / "P" / "trajectory.csv").read_text().splitlines()[1:]
        for c in line.split(",")
    }
    assert "0" in cells and not cells & {"-0.0", "-0", "0.0"}  # the rest state's zeros, signed or not: 0
    assert np.signbit(plan.dynamics.tau[0]).any()  # not vacuous: the model gives -0.0 there
    np.testing.assert_array_equal(read_plan(tmp_path / "P").dynamics.tau, plan.dynamics.tau)


# ---- 4. spec TOMLs: every angle names its unit ------------------------------------------------
CIRCLE = '[path]\nkind = "circle"\ncenter = [-0.1, 0.45]\nradius = 0.02\n'


@pytest.mark.parametrize(
    "text, needle",
    [
        (
            "[phi]\nstart = 90.0\n",
            r"phi.start has no unit: write start_deg = 90.0 \(degrees\) or start_rad = 90.0 \(rad\)",
        ),
        ("[phi]\nstart_deg = 90.0\nstart_rad = 1.5\n", r"phi.start_deg and phi.start_rad are both given"),
        (CIRCLE + "arc = 180.0\n", r"path.arc has no unit"),
        (CIRCLE + "arc_deg = 180.0\narc_rad = 3.14\n", r"path.arc_deg and path.arc_rad are both given"),
        (CIRCLE + "start_deg = 0.0\n", r"path.arc_deg \(or path.arc_rad\) is missing"),
        ("[phi]\nstart_rad = 1e5\n", r"phi.start_rad must be <= 10000"),
        ("[phi]\nstart_deg = 1e7\n", r"phi.start_deg must be <= 572958"),
    ],
)
def test_an_angle_without_its_unit_or_in_two_is_one_line_naming_file_and_key(tmp_path, text, needle):
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=needle) as e:
        load_spec(f)
    assert str(f) in str(e.value) and "\n" not in str(e.value)
    code, _, err = cli("plan", "--spec", f, "--output", tmp_path / "P")
    assert code == 2 and re.search(needle, one_line(err, "plan"))


def test_degrees_and_radians_give_the_same_spec(tmp_path):
    rng = np.random.default_rng(3)
    for _ in range(20):
        phi, start, arc = rng.uniform(-400, 400, 3).tolist()
        deg = f"[phi]\nstart_deg = {phi!r}\n{CIRCLE}start_deg = {start!r}\narc_deg = {arc!r}\n"
        rad = (
            f"[phi]\nstart_rad = {math.radians(phi)!r}\n{CIRCLE}start_rad = {math.radians(start)!r}\n"
            f"arc_rad = {math.radians(arc)!r}\n"
        )
        (tmp_path / "d.toml").write_text(deg)
        (tmp_path / "r.toml").write_text(rad)
        a, b = load_spec(tmp_path / "d.toml"), load_spec(tmp_path / "r.toml")
        assert (a.phi_start, a.path.start_angle, a.path.arc) == (b.phi_start, b.path.start_angle, b.path.arc)
        assert a.phi_start == pytest.approx(math.radians(phi), rel=1e-15)


@pytest.mark.parametrize(
    "example",
    sorted(
        p.name
        for p in (ROOT / "examples").glob("*.toml")
        if ("start_deg" in p.read_text() or "arc_deg" in p.read_text())
        and not re.search(r"(?m)^robot\s*=", p.read_text())  # a robot spec: test_robot_plans.py
    ),
)
def test_each_example_plans_the_same_motion_in_either_unit(tmp_path, example):
    """An example with its angles in radians instead (``X_deg = v`` -> ``X_rad = radians(v)``) is
    the same spec, so the examples' explicit degrees plan what they planned before."""
    text = (ROOT / "examples" / example).read_text()
    assert not re.search(
        r"(?m)^\s*(start|arc)\s*=\s*[-+.0-9]", text
    )  # every angle names its unit (a segment's
    # start = [x, y] is a point)
    rad = re.sub(
        r"(?m)^(\s*)(start|arc)_deg\s*=\s*([-+0-9.eE]+)",
        lambda m: f"{m[1]}{m[2]}_rad = {math.radians(float(m[3]))!r}",
        text,
    )
    assert rad != text
    (tmp_path / example).write_text(rad)
    a, b = load_spec(ROOT / "examples" / example), load_spec(tmp_path / example)
    assert repr(a) == repr(b)  # the spec (frozen, its arrays included) fixes the motion planned


def test_a_cli_angle_without_unit_is_refused_when_it_looks_like_degrees(tmp_path):
    code, _, err = cli("export-mjcf", "--pose", "-0.1", "0.45", "90", "--output", tmp_path / "m.xml")
    assert (
        code == 2
        and "90 deg is 1.5708 rad" in one_line(err, "export-mjcf")
        and not (tmp_path / "m.xml").exists()
    )
    code, _, err = cli("export-mjcf", "--pose", "-0.1", "0.45", "-6.2", "--output", tmp_path / "m.xml")
    assert code == 0, err  # within one turn: radians, as documented
    assert units.plausible_radians(-2 * math.pi, "x") == -2 * math.pi
    with pytest.raises(InputError, match=r"x = 6.28319 is in rad, beyond one turn"):
        units.plausible_radians(math.nextafter(2 * math.pi, 7), "x")


# ---- 5. the report's tables name the unit of their angles ------------------------------------------
def test_report_table_headers_name_degrees_as_the_files_do():
    template = (ROOT / "src" / "decoupled_rrr" / "report" / "templates" / "report.html.j2").read_text()
    headers = [
        h
        for block in re.findall(r"table\(\[(.*?)\]", template, re.S)
        for h in re.findall(r'"([^"]*)"', block)
    ]
    assert len(headers) > 30  # not vacuous: the report's tables were found
    in_degrees = [h for h in headers if "deg" in h or "°" in h]
    assert in_degrees and all(
        re.search(r"\b(phi|q13|phi_error|peak_phi_error|final_phi_error)_deg\b", h) for h in in_degrees
    ), in_degrees
    assert "q13_deg" in headers and "phi_deg" in headers


# ---- 6. the keys of a dataclass come from its fields ------------------------------------------
def test_the_robustness_keys_of_conditions_and_controllers_are_their_fields():
    import dataclasses

    from decoupled_rrr.simulation.conditions import Conditions, ControllerSpec

    rows = {q.name: q for q in robustness_keys()}
    for prefix, cls in (("conditions", Conditions), ("controllers", ControllerSpec)):
        fields = dataclasses.fields(cls)
        assert [n for n in rows if n.startswith(prefix + ".")] == [f"{prefix}.{f.name}" for f in fields]
        for f in fields:
            assert rows[f"{prefix}.{f.name}"].unit == f.metadata["unit"]
    # what the study writes: every numeric field has the unit of its metadata
    spec_units = units.with_units(
        {"conditions": Conditions().as_dict(), "controllers": [ControllerSpec().as_dict()]},
        robustness_keys(),
    )["units"]
    assert spec_units["conditions.viscous"] == "N m s/rad" and spec_units["controllers.wn"] == "rad/s"
    assert len(spec_units) == 13 + 9  # every number: 14 and 11 fields, less the sensors, kind and name


def test_a_new_field_comes_with_its_unit_or_is_refused():
    import dataclasses

    from decoupled_rrr.simulation.conditions import Conditions

    @dataclasses.dataclass(frozen=True)
    class Wider(Conditions):
        backlash: float = dataclasses.field(default=0.0, metadata={"unit": "rad", "meaning": "gear backlash"})

    keys = units.dataclass_keys("conditions", Wider, "x.json")
    assert keys[-1][:3] == ("conditions.backlash", "rad", "gear backlash")
    assert units.with_units({"conditions": Wider().as_dict()}, keys)["units"]["conditions.backlash"] == "rad"

    @dataclasses.dataclass(frozen=True)
    class Forgotten(Conditions):
        backlash: float = 0.0

    with pytest.raises(TypeError, match=r"Forgotten.backlash has no unit and meaning in its field metadata"):
        units.dataclass_keys("conditions", Forgotten, "x.json")

    from decoupled_rrr.planning.robot_summary import (
        CROSSING_UNITS,
        SUMMARY_UNITS,
        RobotPlanSummary,
        summary_units,
    )

    @dataclasses.dataclass(frozen=True)
    class Longer(RobotPlanSummary):
        peak_power: float = dataclasses.field(default=0.0, metadata={"unit": "W", "meaning": "peak power"})

    assert summary_units(Longer) == {**SUMMARY_UNITS, "peak_power": "W"}
    assert list(summary_units(Longer)).index("peak_power") == len(SUMMARY_UNITS) - len(CROSSING_UNITS)
    assert Longer(peak_power=3.0).as_dict()["peak_power"] == 3.0

    @dataclasses.dataclass(frozen=True)
    class Unitless(RobotPlanSummary):
        peak_power: float = 0.0

    with pytest.raises(TypeError, match=r"Unitless.peak_power has no unit and meaning in its field metadata"):
        summary_units(Unitless)


def test_every_field_of_a_plan_summary_is_a_key_of_its_table_with_its_unit():
    import dataclasses

    from decoupled_rrr.planning import PlanSummary

    rows = {q.name: q.unit for q in PLAN_KEYS}
    fields = dataclasses.fields(PlanSummary)
    assert [q.name for q in PLAN_KEYS[: len(fields)]] == [f.name for f in fields]
    assert all(rows[f.name] == f.metadata["unit"] for f in fields)
    assert rows["peak_tau"] == "N m" and rows["pole_coefficient_Nms"] == "N m s"


def test_a_plan_folder_reads_back_the_summary_the_plan_made(tmp_path):
    from decoupled_rrr.planning import Method, PlanSummary

    for method in (Method.POLYNOMIAL, Method.CROSSING):
        plan = plan_motion(PAPER_DESIGN, MotionSpec(method=method, samples=101))
        write_plan(plan, tmp_path / method.value)
        back = read_plan(tmp_path / method.value).summary()
        assert isinstance(back, PlanSummary)
        s = plan.summary()
        # the file's content read back is the plan's: written again, the same text
        written = json.loads((tmp_path / method.value / "summary.json").read_text())
        assert written.pop("kind") == "plan"
        assert units.with_units(json_ready(back.as_dict()), (*PLAN_KEYS, *KIND_KEYS)) == written
        assert back.peak_tau == s.peak_tau and back.unbounded is (method is Method.POLYNOMIAL)
        assert back.pole_coefficient_Nms == s.pole_coefficient_Nms
        assert [(c.kind, c.time, c.modes) for c in back.crossings] == [
            (c.kind, c.time, c.modes) for c in plan.crossings
        ]
        np.testing.assert_array_equal(back.crossings[0].t_s, plan.crossings[0].t_s)
        np.testing.assert_array_equal(back.crossings[1].pose, plan.crossings[1].pose)
    # Case 1: no peak (null in the file, inf read back)
    assert read_plan(tmp_path / "polynomial").summary().peak_tau == [math.inf] * 3


def test_a_summary_of_an_older_folder_or_of_the_wrong_type_reads_in_one_line(tmp_path):
    from decoupled_rrr.planning import PlanSummary

    old = PlanSummary.from_dict(
        {"method": "crossing", "singular_times": [0.5, 1.0], "peak_tau": [1.0, 2.0, 3.0]}
    )
    assert old.crossings == [] and old.sensors_needed == [] and old.pole_coefficient_Nms is None
    where = str(tmp_path / "summary.json")
    for data, needle in [
        (
            {"singular_times": [0.5, "x"]},
            r"summary.json: singular_times must be a list of numbers, got \[0.5, 'x'\]",
        ),
        (
            {"crossings": [{"kind": "leg 3"}]},
            r"summary.json: crossings must be a list of objects with a kind and a numeric time",
        ),
        ({"samples": 1.5}, r"summary.json: samples must be a whole number, got 1.5"),
        ({"unbounded": "yes"}, r"summary.json: unbounded must be true or false, got 'yes'"),
        ([], r"summary.json must hold a JSON object"),
    ]:
        with pytest.raises(InputError, match=needle) as e:
            PlanSummary.from_dict(data, where)
        assert str(e.value).startswith(where) and "\n" not in str(e.value)
