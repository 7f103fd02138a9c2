"""The command line a robotics user expects (issue 16) and its start-up (issue 13).

Each test runs the command line as a user does (a subprocess with stderr to a pipe, or ``main`` in
this process) and checks what a user sees: help texts, the pose option, standard output, the
simulation folder and its exit code, progress bars off in logs, the design template's round trip,
plots of plan and simulation folders, lazy imports and the kernel backend chosen by size.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.cli import COMMANDS, main, split_tuples
from decoupled_rrr.design import PAPER_DESIGN, Design, design_to_toml, load_design
from decoupled_rrr.formats.plans import find_simulation, new_simulation_folder, read_simulation, write_plan
from decoupled_rrr.planning import MotionSpec, plan_motion

EXE = shutil.which("decoupled-rrr", path=str(Path(sys.executable).parent)) or "decoupled-rrr"
ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=None, env=None, timeout=300):
    return subprocess.run(
        [EXE, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env
    )


def cli(*args) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan") / "P"
    write_plan(plan_motion(PAPER_DESIGN, MotionSpec(samples=201)), d)
    return d


# ---- 1. help: a description, an example, units; --pose X Y PHI ----------------------------------
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_every_command_help_has_a_description_and_an_example(command):
    code, out, _ = cli(command, "--help")
    assert code == 0
    usage, _, rest = out.partition("\n\n")
    description = rest.split("\n\n")[0]
    assert len(description.split()) >= 8 and not description.startswith(("options:", "positional")), out
    examples = re.findall(r"^  (decoupled-rrr .+)$", out.split("Example")[-1], re.M)
    assert "Example" in out and examples and all(e.split()[1] == command for e in examples), out
    for option, unit in (
        ("--torque-limit", "N m"),
        ("--dt", "in s"),
        ("--timestep", "in s"),
        ("--x", "in m"),
        ("--pose", "in m"),
        ("--feedback", "N m/rad"),
    ):
        if f"  {option} " in out:
            block = out.split(f"  {option} ", 1)[1].split("\n  -")[0]
            assert unit in " ".join(block.split()), (option, block)


def test_top_level_help_lists_every_command_without_importing_them():
    code = (
        "import sys; from decoupled_rrr.cli import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "print(sorted(m for m in sys.modules if m.startswith('decoupled_rrr.cli.') and m not in "
        "('decoupled_rrr.cli.guard',)), 'numpy' in sys.modules)"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    for name in COMMANDS:
        assert name in p.stdout
    assert p.stdout.strip().splitlines()[-1] == "[] False", p.stdout


@pytest.mark.parametrize(
    "form", [["--pose", "-0.1", "0.45", "2.5"], ["--pose=-0.1,0.45,2.5"], ["--pose", "-0.1,0.45,2.5"]]
)
def test_pose_takes_three_numbers_negatives_and_the_comma_form(tmp_path, form):
    assert split_tuples(form) == ["--pose", "-0.1", "0.45", "2.5"]
    out = tmp_path / "r.xml"
    code, _, err = cli("export-mjcf", *form, "--output", out)
    assert code == 0, err
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.qpos0[0] + m.qpos0[1] + m.qpos0[2] == pytest.approx(2.5)  # phi = q11 + (q21 - q11) + (phi - q21)
    code, _, err = cli("export-mjcf", "--pose", "1", "2", "--output", out)
    assert code == 2 and "--pose" in err and len(err.splitlines()) == 1


# ---- 2. --output -: standard output for one text file, refused for a folder ----------------------
def test_output_dash_is_stdout_for_torques_mjcf_and_design(tmp_path, plan_dir):
    p = run("torques", "--trajectory", plan_dir / "trajectory.csv", "--output", "-", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert not (tmp_path / "-").exists() and not list(tmp_path.iterdir())
    run("torques", "--trajectory", plan_dir / "trajectory.csv", "--output", tmp_path / "t.csv")
    assert p.stdout == (tmp_path / "t.csv").read_text()  # the same bytes as the file
    p = run("export-mjcf", "--output", "-", cwd=tmp_path)
    assert p.returncode == 0 and ET.fromstring(p.stdout).tag == "mujoco" and not (tmp_path / "-").exists()
    p = run("design", "--template", "--output", "-")
    assert p.returncode == 0 and p.stdout == design_to_toml(PAPER_DESIGN, comments=True)


@pytest.mark.parametrize("args", [["plan"], ["reproduce"], ["simulate", "--plan", "P"], ["show", "P"]])
def test_output_dash_is_refused_for_a_folder_or_an_image(tmp_path, plan_dir, args):
    args = [str(plan_dir) if a == "P" else a for a in args]
    code, out, err = cli(*args, "--output", "-")
    assert code == 2 and "standard output" in err and len(err.splitlines()) == 1, err
    assert not (Path.cwd() / "-").exists()


# ---- 3. simulate --output: a new folder, never an old run overwritten; exit 3 when lost ----------
def test_simulate_writes_a_new_folder_each_run_and_exit_3_when_lost(tmp_path, plan_dir):
    P = tmp_path / "P"
    shutil.copytree(plan_dir, P)
    before = (P / "summary.json").read_text()
    p = run("simulate", "--plan", P, "--dt", 1e-3)
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in (P / "simulation").iterdir()) == ["simulation.csv", "summary.json"]
    assert (P / "summary.json").read_text() == before  # the plan folder's own files untouched
    first = (P / "simulation" / "simulation.csv").read_bytes()
    s = json.loads((P / "simulation" / "summary.json").read_text())["simulation"]
    assert s["crossings_made"] is True and s["plan"] == str(P)
    cols = read_simulation(P / "simulation" / "simulation.csv")
    assert cols["time_s"][-1] == pytest.approx(1.5) and np.max(
        np.abs(cols["phi_error_rad"])
    ) == pytest.approx(s["peak_phi_error"], rel=1e-9)
    # a torque limit far below the plan's peak loses it: exit 3, one line on stderr saying when and what
    p = run("simulate", "--plan", P, "--dt", 1e-3, "--torque-limit", 1.0)
    assert p.returncode == 3, (p.stdout, p.stderr)
    assert (P / "simulation" / "simulation.csv").read_bytes() == first  # the first run is kept
    lost = json.loads((P / "simulation-2" / "summary.json").read_text())["simulation"]
    line = p.stderr.strip()
    assert len(p.stderr.splitlines()) == 1 and line.startswith(
        "decoupled-rrr simulate: lost the plan at t = "
    )
    t_lost = float(re.search(r"at t = ([\d.e+-]+) s", line)[1])
    assert t_lost == pytest.approx(lost["time_phi_error_exceeded"], rel=1e-3)
    assert f"exceeded {lost['phi_tolerance']:g} rad" in line
    cols = read_simulation(P / "simulation-2" / "simulation.csv")
    k = np.searchsorted(cols["time_s"], t_lost)
    assert np.all(
        np.abs(cols["phi_error_rad"][: k - 1]) < lost["phi_tolerance"]
    )  # the first instant it exceeded
    assert abs(cols["phi_error_rad"][k]) >= lost["phi_tolerance"] * 0.999
    # an explicit --output that exists is replaced only with --force
    assert run("simulate", "--plan", P, "--dt", 1e-3, "--output", P / "simulation").returncode == 2
    p = run(
        "simulate", "--plan", P, "--dt", 1e-3, "--output", P / "simulation", "--force", "--feedback", "50,1"
    )
    assert p.returncode == 0, p.stderr
    assert json.loads((P / "simulation" / "summary.json").read_text())["simulation"]["feedback"] == {
        "kp": 50.0,
        "kd": 1.0,
    }
    assert new_simulation_folder(P) == P / "simulation-3"


def test_old_plan_folders_with_a_top_level_simulation_csv_stay_readable(tmp_path, plan_dir):
    P = tmp_path / "old"
    shutil.copytree(plan_dir, P)
    assert find_simulation(P) is None
    t = np.linspace(0, 1, 5)
    header = "t,x,y,phi,phi_error,q1,q2,q3,closure_error,sigma,tau1,tau2,tau3"  # before issue 16
    rows = np.column_stack([t, *np.zeros((3, 5)), 1e-3 * t, *np.zeros((8, 5))])
    (P / "simulation.csv").write_text(
        header + "\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist()) + "\n"
    )
    assert find_simulation(P) == P / "simulation.csv"
    cols = read_simulation(find_simulation(P))
    assert cols["phi_error_rad"].tolist() == (1e-3 * t).tolist() and "tau3_Nm" in cols
    (P / "simulation").mkdir()
    shutil.copy(P / "simulation.csv", P / "simulation" / "simulation.csv")
    assert find_simulation(P) == P / "simulation" / "simulation.csv"  # a new run is found first
    assert find_simulation(P / "simulation") == P / "simulation" / "simulation.csv"


# ---- 4. progress bars only on a terminal ----------------------------------------------------------
def test_no_progress_bar_escapes_in_logs(tmp_path, plan_dir):
    """simulate with stderr to a pipe draws no bar; --progress forces it (so the check can fail). The
    README's lines (reproduce, sweep, robustness, simulate) are checked the same way in
    tests/test_readme_examples.py."""
    p = run("simulate", "--plan", plan_dir, "--dt", 2e-3, "--output", tmp_path / "sim")
    assert p.returncode == 0 and "\x1b[" not in p.stderr and "\r" not in p.stderr and "750" not in p.stderr, (
        p.stderr
    )
    p = run("simulate", "--plan", plan_dir, "--dt", 2e-3, "--output", tmp_path / "sim2", "--progress")
    assert p.returncode == 0 and re.search(r"simulate: .*\d+/750", p.stderr), p.stderr


def test_sweep_passes_no_progress_bar_to_a_pipe(tmp_path, monkeypatch):
    """sweep's bar is the Dask runner's tqdm, disabled with quiet: the CLI asks for quiet when stderr
    is a pipe."""
    import decoupled_rrr.sweep as sweep_pkg

    seen = {}

    class Stop(Exception):
        pass

    def fake_run_sweep(spec, output, *, quiet, **kw):
        seen["quiet"] = quiet
        raise Stop

    monkeypatch.setattr(sweep_pkg, "run_sweep", fake_run_sweep)
    for flag, quiet in (([], True), (["--progress"], False), (["--no-progress"], True)):
        with pytest.raises(Stop):
            main(
                [
                    "--debug",
                    "sweep",
                    "--spec",
                    ROOT / "examples" / "sweep.toml",
                    "--output",
                    tmp_path / "s",
                    *flag,
                ]
            )
        assert seen["quiet"] is quiet, flag  # pytest's stderr is not a terminal


# ---- 5. design --template: every field commented, reads back to the same design ------------------
def test_design_template_round_trips_and_comments_every_field(tmp_path):
    p = run("design", "--template")
    assert p.returncode == 0
    (tmp_path / "my.toml").write_text(p.stdout)
    assert load_design(tmp_path / "my.toml") == PAPER_DESIGN
    fields = [f for f in Design.__dataclass_fields__ if f != "source"]
    for f in fields:
        line = next(ln for ln in p.stdout.splitlines() if ln.startswith(f"{f} = "))
        assert "#" in line and len(line.split("#", 1)[1].split()) >= 2, line
    units = {ln.split("#", 1)[1].split(":")[0].strip() for ln in p.stdout.splitlines() if " = " in ln}
    assert units == {"m", "kg", "kg m^2", "1", "sign"}
    other = PAPER_DESIGN.replace(L1=(0.31, 0.32, 0.29), mp=0.7, Ip=0.0031, working=(-1, 1, -1))
    (tmp_path / "other.toml").write_text(design_to_toml(other, comments=True))
    assert load_design(tmp_path / "other.toml") == other
    # only the paper's robot is said to be the paper's
    assert "Section 3.2" in p.stdout and "Section 3.2" not in (tmp_path / "other.toml").read_text()
    assert (
        run("design", "--design", tmp_path / "other.toml", "--output", tmp_path / "again.toml").returncode
        == 0
    )
    assert load_design(tmp_path / "again.toml") == other
    code, out, err = cli("plan", "--design", tmp_path / "my.toml", "--output", tmp_path / "P")
    assert code == 0, err


# ---- 6. show DIR ----------------------------------------------------------------------------------
def test_show_plots_a_plan_folder_and_a_simulation_folder(tmp_path, plan_dir):
    from decoupled_rrr.figures.plots import plan_figure
    from decoupled_rrr.figures.style import find_lines
    from decoupled_rrr.figures.tracking import tracking_error_figure
    from decoupled_rrr.formats.plans import read_plan
    from decoupled_rrr.simulation.folder import read_simulation_folder, simulated_plan

    def simulation_figure(
        folder,
    ):  # what show draws of a simulation folder, from the typed objects (issue 21)
        return tracking_error_figure([("run", simulated_plan(folder), read_simulation_folder(folder))])

    P = tmp_path / "P"
    shutil.copytree(plan_dir, P)
    code, out, err = cli("show", P)
    assert code == 0 and (P / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", err
    fig = plan_figure(read_plan(P))
    a = np.genfromtxt(P / "trajectory.csv", delimiter=",", names=True)
    tau3 = find_lines(fig, "tau3")[0].get_ydata()
    np.testing.assert_array_equal(tau3, a["tau3_Nm"])
    np.testing.assert_allclose(find_lines(fig, "phi")[0].get_ydata(), np.degrees(a["phi_rad"]))
    s = json.loads((P / "summary.json").read_text())
    instants = sorted({float(ln.get_xdata()[0]) for ln in find_lines(fig, "singular")})
    assert instants == pytest.approx(s["singular_times"])
    assert run("simulate", "--plan", P, "--dt", 1e-3).returncode == 0
    code, out, err = cli("show", P / "simulation", "--output", tmp_path / "t.svg")
    assert code == 0 and (tmp_path / "t.svg").read_text().lstrip().startswith("<?xml"), err
    fig = simulation_figure(P / "simulation")
    cols = read_simulation(P / "simulation" / "simulation.csv")
    y = find_lines(fig, "phi_error_0")[0].get_ydata()
    assert np.max(y) == pytest.approx(np.degrees(np.max(np.abs(cols["phi_error_rad"]))), rel=1e-9)
    code, _, err = cli("show", tmp_path)
    assert code == 2 and "neither a plan folder" in err and len(err.splitlines()) == 1
    code, _, err = cli("show", P, "--output", tmp_path / "x.pdf")
    assert code == 2 and ".png or .svg" in err


# ---- 8. start-up: lazy imports, the backend by size -----------------------------------------------
TODAY = {
    "decoupled_rrr": "Design PAPER_DESIGN PAPER_START_POSE load_design save_design inverse_geometry "
    "direct_geometry "
    "joint_motion kinematic_matrices platform_twist singularity_indicators orientation_singularities "
    "full_rotation "
    "full_rotation_region inverse_dynamics torques reduced_parameters DynamicModel InputError DesignError "
    "UnreachableError SingularityError __version__",
    "decoupled_rrr.dynamics": "ReducedParameters reduced_parameters point_masses kinetic_energy "
    "kinetic_energy_rate "
    "InverseDynamics inverse_dynamics DynamicModel torques crossing_residual crossing_acceleration "
    "singular_lam3 "
    "SINGULAR_SINE",
    "decoupled_rrr.planning": "Method Objective septic_law CPath MotionSpec PhiLaw Motion Plan plan_motion "
    "plan_paper "
    "plan_turn find_crossings",
    "decoupled_rrr.simulation": "Integrator Interpolation ControlHold DEFAULT_TIMESTEP PHI_TOLERANCE "
    "CROSSING_WINDOW "
    "JOINTS ACTUATED INERTIA_EPS build_mjcf load_model assembled_state closure_errors KKTTorques kkt_torques "
    "SimulationResult simulate read_plan write_simulation_csv simulation_summary import_mujoco",
    "decoupled_rrr.report": "PAPER_CITATION PAPER_SINGULAR_DEG PAPER_S_COEFFICIENTS ReproduceResult "
    "reproduce "
    "segment_coefficients implied_singular_angles STEPS job",
    "decoupled_rrr.robustness": "SpecError RobustnessSpec DEFAULT_SEEDS CONTROLLER_GAINS default_controllers "
    "parse_spec "
    "load_spec StudyPlan load_plans plan_digest run_seed run_seeds clopper_pearson_upper summarise envelope "
    "RUN_COLUMNS PART_COLUMNS run_part OUTPUT_FILES runs_table envelope_table plot_success plot_envelopes "
    "DEFAULT_CHUNK RobustnessResult run_robustness",
    "decoupled_rrr.sweep": "PARAMETERS FIVEBAR_TOL KERNEL_VERSION SpecError SamplingMethod WorkspaceShape "
    "Eligibility "
    "Ranking LocalScheduler Sampling Workspace Chunks TorqueSettings SweepSpec load_spec parse_spec "
    "design_row "
    "make_design sample_designs workspace_points select_points RotationVerdicts evaluate_points "
    "evaluate_chunk "
    "torque_chunk pareto_front SweepResult run_sweep plot_slice plot_pareto",
}
"""Every name the packages exported before their faces became lazy (issue 13)."""


@pytest.mark.parametrize("package", sorted(TODAY))
def test_every_name_exported_before_is_still_importable(package):
    names = TODAY[package].split()
    code = (
        f"import sys\nfrom {package} import {', '.join(names)}\n"
        f"import {package} as p\nprint(all(hasattr(p, n) for n in {names!r}), sorted(set(p.__all__)))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    ok, _, listed = r.stdout.strip().partition(" ")
    assert ok == "True"
    assert {n for n in names if not n.startswith("_")} <= set(eval(listed))  # star-imports keep them


def test_import_decoupled_rrr_is_light_and_a_plan_needs_no_numba_nor_scipy(tmp_path):
    code = (
        "import sys; import decoupled_rrr\nlight = sorted(m for m in ('numpy', 'scipy', 'numba') if m in "
        "sys.modules)\n"
        "from decoupled_rrr.cli import main\ncode = main(['plan', '--output', sys.argv[1]])\n"
        "print(light, code, sorted(m for m in ('numba', 'scipy.interpolate', 'scipy.optimize', 'matplotlib') "
        "if m in sys.modules))"
    )
    env = {k: v for k, v in os.environ.items() if k != "DECOUPLED_RRR_NO_C"}
    r = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "P")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert r.stdout.strip().splitlines()[-1] == "[] 0 []", (r.stdout, r.stderr)


def test_piecewise_polynomial_matches_scipy_ppoly():
    """The planner's own piecewise polynomial (no scipy.interpolate at start-up) against scipy's PPoly:
    values and derivatives 0..8, inside, at the knots and extrapolated."""
    from scipy.interpolate import PPoly

    from decoupled_rrr.planning.laws import PiecewisePolynomial

    rng = np.random.default_rng(16)
    x = np.cumsum(rng.uniform(0.1, 1.0, 6))
    c = rng.normal(size=(8, 5))
    mine, ref = PiecewisePolynomial(c, x), PPoly(c, x)
    t = np.concatenate([rng.uniform(x[0] - 0.5, x[-1] + 0.5, 200), x])
    for nu in range(9):
        np.testing.assert_allclose(mine(t, nu), ref(t, nu), rtol=1e-12, atol=1e-9 * np.abs(ref(t, nu)).max())
    assert np.asarray(mine(x[2], 1)).shape == ()


def test_plan_line_names_each_crossing_kind_and_gives_case_1_its_pole_coefficients(tmp_path):
    """Case 1's line says unbounded with c of |tau| ~ c/|t - t_s| (the summary's values, not grid
    peaks); the five-bar example's line lists both kinds of crossing at the summary's instants."""
    code, out, _ = cli(
        "plan", "--spec", ROOT / "examples" / "case1_polynomial.toml", "--output", tmp_path / "c1"
    )
    s = json.loads((tmp_path / "c1" / "summary.json").read_text())
    assert code == 0 and s["unbounded"] and "peak |tau| =" not in out
    for row in s["pole_coefficient_Nms"]:
        assert "[" + ", ".join(f"{c:.3g}" for c in row) + "] N m s" in out
    code, out, _ = cli(
        "plan", "--spec", ROOT / "examples" / "fivebar_crossing.toml", "--output", tmp_path / "fb"
    )
    s = json.loads((tmp_path / "fb" / "summary.json").read_text())
    kinds = {c["kind"] for c in s["crossings"]}
    assert code == 0 and kinds == {"leg 3", "five-bar"} and f"{len(s['crossings'])} crossing(s)" in out
    for c in s["crossings"]:
        assert f"{c['time']:.4f}" in out.split(c["kind"] + " at t = ")[1].split(" s")[0]
