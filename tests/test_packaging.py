"""The package as a user gets it: the wheel and the sdist of ``python -m build``, the wheel installed
into fresh virtual environments and run from outside the source tree, the extras that its imports
need, ``python -m decoupled_rrr``, ``CITATION.cff`` and ``CHANGELOG.md``.

Installing each extra from the registry into a fresh environment costs 10 s (the core), 16 s
(``[sim]``) and 46 s (``[all]``) on this project's 2-core machine with the packages already on it
(measured), and minutes, or a failure, where they must be downloaded. So the environments are
built here without the registry: the wheel is installed ``--no-deps`` into a fresh venv whose
dependencies are those of one extra, taken from this environment's installed distributions (the
closure of the wheel's ``Requires-Dist`` for that extra, linked into a folder that a ``.pth`` file
puts on the path). A module the package imports but the extra does not install, a data file
missing from the wheel, or an import that works only from the source tree then fails here, at
the cost of a few seconds per environment.
"""

from __future__ import annotations

import ast
import email
import importlib.metadata
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest
import yaml
from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from decoupled_rrr.cli.guard import error_line

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "decoupled_rrr"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
VERSION = PYPROJECT["project"]["version"]
NAME = canonicalize_name(PYPROJECT["project"]["name"])


def _clean_env() -> dict[str, str]:
    """The environment without this interpreter's paths: no source tree (PYTHONPATH), no venv."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}


# -- the distributions ---------------------------------------------------------------------------


def _tracked(*folders: str) -> set[str]:
    """The files git tracks (in ``folders``, or all), as paths from the root."""
    p = subprocess.run(["git", "-C", str(ROOT), "ls-files", "--", *folders], capture_output=True, text=True)
    if p.returncode != 0:
        pytest.skip("not a git checkout: the package is built from the files git tracks")
    return set(p.stdout.split())


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    """``(wheel, sdist)`` of ``python -m build``: the sdist first, then the wheel built from it
    (so the sdist holds all the wheel needs). Built from a copy of the tracked files, as in a fresh
    clone: an old ``src/*.egg-info`` (an editable install leaves one) would add its files to the
    sdist whatever the configuration says. ``--no-isolation``: setuptools comes from the test
    extras, and the build needs no registry."""
    pytest.importorskip("build", reason="python -m build comes with the test extras")
    tree, out = tmp_path_factory.mktemp("tree"), tmp_path_factory.mktemp("dist")
    for name in _tracked():
        if (ROOT / name).is_file():  # a file deleted but not yet committed is left out
            (tree / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, tree / name)
    p = subprocess.run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(tree)],
        env=_clean_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    (wheel,) = out.glob("decoupled_rrr-*.whl")
    (sdist,) = out.glob("decoupled_rrr-*.tar.gz")
    return wheel, sdist


def _metadata(wheel: Path) -> email.message.Message:
    with zipfile.ZipFile(wheel) as z:
        return email.message_from_bytes(z.read(f"decoupled_rrr-{VERSION}.dist-info/METADATA"))


def _source_files() -> set[str]:
    """The package's tracked files (modules and data), as paths inside the wheel."""
    return {name.removeprefix("src/") for name in _tracked("src/decoupled_rrr")}


@pytest.mark.slow
def test_wheel_holds_every_module_and_data_file_and_nothing_else(dists):
    wheel, _ = dists
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    info = f"decoupled_rrr-{VERSION}.dist-info/"
    # the package's files and the C kernels built from kernels/c (issue 24)
    (ext,) = [
        n for n in names if n.startswith("decoupled_rrr/kernels/_ckernels.") and n.endswith((".so", ".pyd"))
    ]
    # and the controller's C library built from controller/ (issue 24)
    (crossing,) = [
        n
        for n in names
        if n.startswith("decoupled_rrr/simulation/_crossing.") and n.endswith((".so", ".pyd"))
    ]
    assert {n for n in names if not n.startswith(info)} == _source_files() | {ext, crossing}
    assert "decoupled_rrr/report/templates/player.js" in names  # not vacuous: the data files are there
    with zipfile.ZipFile(wheel) as z:
        entry_points = z.read(info + "entry_points.txt").decode()
    assert re.search(r"^decoupled-rrr = decoupled_rrr\.cli:main$", entry_points, re.M)
    meta = _metadata(wheel)
    assert (meta["Name"], meta["Version"]) == ("decoupled-rrr", VERSION)
    assert meta["Requires-Python"] == PYPROJECT["project"]["requires-python"]
    assert set(meta.get_all("Provides-Extra")) == set(PYPROJECT["project"]["optional-dependencies"])


@pytest.mark.slow
def test_sdist_holds_what_builds_tests_and_documents_the_package(dists):
    _, sdist = dists
    with tarfile.open(sdist) as t:
        top = f"decoupled_rrr-{VERSION}/"
        names = {m.name.removeprefix(top) for m in t.getmembers() if m.isfile()}
    wanted = _tracked("src", "tests", "docs", "examples", "benchmarks", ".ci", "controller") | {
        "pyproject.toml",
        "README.md",
        "CHANGELOG.md",
        "CITATION.cff",
        "Makefile",
    }
    assert "docs/conf.py" in wanted and "examples/tour.ipynb" in wanted  # not vacuous
    assert not wanted - names, sorted(wanted - names)


# -- the extras the imports need -----------------------------------------------------------------


def _requirements(wheel: Path) -> dict[str, list[Requirement]]:
    """The wheel's ``Requires-Dist``, by extra (``""`` for ``dependencies``)."""
    out: dict[str, list[Requirement]] = {"": []}
    for line in _metadata(wheel).get_all("Requires-Dist"):
        req = Requirement(line)
        extra = ""
        if req.marker is not None:
            extra = next(
                e for e in PYPROJECT["project"]["optional-dependencies"] if req.marker.evaluate({"extra": e})
            )
        out.setdefault(extra, []).append(req)
    return out


def _closure(wheel: Path, extras: set[str]) -> set[str]:
    """The installed distributions (canonical names) that ``decoupled-rrr[extras]`` needs: the
    wheel's requirements for them, then each installed distribution's own, with their extras."""
    reqs = _requirements(wheel)
    todo = [r for e in {""} | extras for r in reqs.get(e, [])]
    seen: set[str] = set()
    env = default_environment()
    while todo:
        req = todo.pop()
        name = canonicalize_name(req.name)
        if name == NAME:  # the extras' own form, decoupled-rrr[fast,plot,...]
            todo += [r for e in req.extras for r in reqs.get(e, [])]
            continue
        if name in seen:
            continue
        seen.add(name)
        for line in importlib.metadata.distribution(name).requires or ():
            sub = Requirement(line)
            if sub.marker is None or any(sub.marker.evaluate({**env, "extra": e}) for e in {"", *req.extras}):
                todo.append(sub)
    return seen


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """The third-party top-level modules a file imports at module level, and inside functions."""
    top: set[str] = set()
    lazy: set[str] = set()

    def visit(node, in_function: bool):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                names = [child.module]
            for n in names:
                root = n.split(".")[0]
                if root not in sys.stdlib_module_names and root != "decoupled_rrr":
                    (lazy if inner else top).add(root)
            visit(child, inner)

    visit(ast.parse(path.read_text()), False)
    return top, lazy


def extra_named_for(module: str) -> str | None:
    """The extra the command line names when ``module`` is missing (its one-line hint), or None."""
    _, line = error_line(ModuleNotFoundError(f"No module named {module!r}", name=module))
    m = re.search(r"pip install 'decoupled-rrr\[(\w+)\]'", line)
    return m.group(1) if m else None


def undeclared_imports(files: dict[str, tuple[set[str], set[str]]], provides, closure) -> list[str]:
    """Each import that the extras do not cover. A module the command line names an extra for
    must be installed by that extra; any other must be installed by the core, or, imported at
    module level beside modules of named extras (``markupsafe`` beside ``jinja2``), by those."""
    bad = []
    for where, (top, lazy) in sorted(files.items()):
        beside = {e for m in top if (e := extra_named_for(m))}
        for module in sorted(top | lazy):
            extra = extra_named_for(module)
            allowed = {extra} if extra else beside if module in top else set()
            dist = provides(module)
            if dist is None or dist not in closure(allowed):
                extras = sorted(allowed) or "core"
                bad.append(f"{where} imports {module} ({dist or 'no distribution'}), not in {extras}")
    return bad


@pytest.mark.slow
def test_every_import_belongs_to_the_core_or_the_extra_named_for_it(dists):
    wheel, _ = dists
    owners = importlib.metadata.packages_distributions()
    cache: dict[frozenset, set[str]] = {}

    def provides(module: str) -> str | None:
        names = owners.get(module)
        return canonicalize_name(names[0]) if names else None

    def closure(extras: set[str]) -> set[str]:
        key = frozenset(extras)
        if key not in cache:
            cache[key] = _closure(wheel, set(extras))
        return cache[key]

    files = {str(p.relative_to(SRC)): _imports(p) for p in sorted(SRC.rglob("*.py"))}
    assert "mujoco" in files["simulation/engine.py"][1] and "matplotlib" in files["figures/plots.py"][0]
    assert extra_named_for("mujoco") == "sim" and extra_named_for("casadi") == "optimal"
    assert not undeclared_imports(files, provides, closure)
    # not vacuous: a module no extra installs, and one that only a named extra's module brings in
    fake = {"fake.py": ({"yaml", "numpy"}, {"mujoco"}), "html.py": ({"markupsafe"}, set())}
    bad = undeclared_imports(fake, provides, closure)
    assert len(bad) == 2 and "fake.py imports yaml" in bad[0] and "html.py imports markupsafe" in bad[1], bad


# -- the wheel installed and run -----------------------------------------------------------------

EXTRAS = {"core": set(), "sim": {"sim"}, "all": {"all"}}

_IMPORT_EVERY_MODULE = """
import importlib, json, pkgutil, decoupled_rrr
out = {}
for info in pkgutil.walk_packages(decoupled_rrr.__path__, "decoupled_rrr."):
    if info.name.rsplit(".", 1)[-1] == "__main__":
        continue
    try:
        importlib.import_module(info.name)
        out[info.name] = None
    except ModuleNotFoundError as exc:
        out[info.name] = exc.name
print(json.dumps({"file": decoupled_rrr.__file__, "version": decoupled_rrr.__version__, "modules": out}))
"""

_MAKE_CONTROLLER = """
import numpy as np
from decoupled_rrr.design import PAPER_DESIGN
from decoupled_rrr.planning import Method, plan_paper
from decoupled_rrr.simulation import c_controller as cc
from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec
from decoupled_rrr.simulation.control import make_reference
plan, cond = plan_paper(method=Method.CROSSING), Conditions()
zero = lambda t: np.zeros((len(t), 3))
ref = make_reference(PAPER_DESIGN, plan.trajectory, zero, np.arange(5) * cond.period)
law = cc.make_controller(ControllerSpec(kind=ControllerKind.COMPUTED_TORQUE), PAPER_DESIGN, ref, cond)
print(type(law).__name__, law.lib._name)
"""
"""What the closed loop's controller is (:func:`~.c_controller.make_controller`), and its library."""


def _dependency_folder(folder: Path, dists_needed: set[str]) -> None:
    """Links to the installed files of ``dists_needed`` (their top-level packages, modules and
    ``.dist-info``), the environment an extra installs."""
    folder.mkdir()
    for name in sorted(dists_needed):
        dist = importlib.metadata.distribution(name)
        for f in dist.files or ():
            if f.parts[0] in ("..", "__pycache__") or f.parts[0].endswith(".pth"):
                continue
            link = folder / f.parts[0]
            if not link.exists():
                link.symlink_to(dist.locate_file(f.parts[0]))


def _fresh_venv(where: Path, wheel: Path, deps: Path) -> Path:
    """A new virtual environment with the wheel installed alone and ``deps`` on its path."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(where)], check=True, timeout=120)
    python = where / "bin" / "python"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        env=_clean_env(),  # with the source tree on the path, pip would see decoupled-rrr installed
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    (site,) = where.glob("lib/python*/site-packages")
    (site / "dependencies.pth").write_text(f"{deps}\n")
    return python


@pytest.mark.slow
@pytest.mark.parametrize("extra", list(EXTRAS))
def test_installed_wheel_plans_and_simulates_outside_the_source_tree(dists, extra, tmp_path):
    wheel, _ = dists
    _dependency_folder(tmp_path / "deps", _closure(wheel, EXTRAS[extra]))
    python = _fresh_venv(tmp_path / "venv", wheel, tmp_path / "deps")
    command = str(python.parent / "decoupled-rrr")
    work = tmp_path / "work"
    work.mkdir()
    env = _clean_env()

    def run(*args):
        return subprocess.run(args, cwd=work, env=env, capture_output=True, text=True, timeout=300)

    p = run(str(python), "-c", _IMPORT_EVERY_MODULE)
    assert p.returncode == 0, p.stderr
    found = json.loads(p.stdout)
    site = python.parents[1] / "lib"
    assert Path(found["file"]).resolve().is_relative_to(site.resolve()), found["file"]  # not the source tree
    assert found["version"] == VERSION
    failed = {m: missing for m, missing in found["modules"].items() if missing}
    assert len(found["modules"]) > 80  # every module was tried
    if extra == "all":
        assert not failed
    else:  # a module may fail only for want of another extra's module
        assert all(extra_named_for(missing) not in (None, *EXTRAS[extra]) for missing in failed.values()), (
            failed
        )
        assert failed.get("decoupled_rrr.figures.plots") == "matplotlib"  # not vacuous: plot is not installed
        # matplotlib and jinja2 at module level only in the figures and the report (the plot extra's
        # layers, figures/__init__.py): every layer below them imports without the plot extra
        assert all(m.startswith(("decoupled_rrr.figures.", "decoupled_rrr.report.")) for m in failed), failed

    # the C kernels came with the wheel and load from it, with no warning (issue 24)
    p = run(
        str(python),
        "-W",
        "error",
        "-c",
        "from decoupled_rrr.kernels import backends; print(backends.compiled().__file__)",
    )
    assert p.returncode == 0, p.stderr
    assert Path(p.stdout.strip()).resolve().is_relative_to(site.resolve()), p.stdout

    # so did the controller's C library: the closed loop's controller is the C one, with no warning
    p = run(str(python), "-W", "error", "-c", _MAKE_CONTROLLER)
    assert p.returncode == 0, p.stderr
    kind, lib = p.stdout.split()
    assert kind == "CController", p.stdout
    assert Path(lib).resolve().is_relative_to(site.resolve()) and Path(lib).name.startswith("_crossing.")

    p = run(command, "plan", "--output", "case2")
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in (work / "case2").iterdir()) == [
        "design.toml",
        "spec.toml",
        "summary.json",
        "trajectory.csv",
    ]
    peak = json.loads((work / "case2" / "summary.json").read_text())["peak_tau"]
    assert [round(v, 2) for v in peak] == [8.07, 18.44, 12.32]  # the README's Case 2 peaks (N m)

    if (
        extra == "core"
    ):  # a robot from a file (examples/robots/, as a user's file) through the general planner
        robot, spec = (
            ROOT / "examples" / "robots" / "scherbot.toml",
            ROOT / "examples" / "scherbot_crossing.toml",
        )
        p = run(command, "plan", "--robot", str(robot), "--spec", str(spec), "--output", "scherbot")
        assert p.returncode == 0, p.stderr
        from decoupled_rrr.planning.robot_plans import plan_robot
        from decoupled_rrr.planning.robot_spec import load_robot_spec
        from decoupled_rrr.robots import load_robot

        here = plan_robot(load_robot(robot), load_robot_spec(spec, 2))  # the source tree's plan
        installed = json.loads((work / "scherbot" / "summary.json").read_text())
        assert installed["peak_effort"] == pytest.approx(list(here.peak_effort), rel=1e-12)
        assert len(installed["crossings"]) == len(here.crossings) >= 1

    p = run(command, "simulate", "--plan", "case2")
    if extra == "core":
        assert p.returncode == 2 and "pip install 'decoupled-rrr[sim]'" in p.stderr, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and not (work / "case2" / "simulation").exists()
    else:
        assert p.returncode == 0, p.stderr
        sim = json.loads((work / "case2" / "simulation" / "summary.json").read_text())["simulation"]
        assert sim["crossings_made"] is True and sim["peak_phi_error"] < 1e-3

    versions = [run(*c, "--version") for c in ([command], [str(python), "-m", "decoupled_rrr"])]
    assert [(v.returncode, v.stdout + v.stderr) for v in versions] == [(0, f"decoupled-rrr {VERSION}\n")] * 2

    if extra == "all":  # the report's data files, read from the installed package
        p = run(
            str(python),
            "-c",
            "import jinja2; from decoupled_rrr.report.player import player_script;"
            "env = jinja2.Environment(loader=jinja2.PackageLoader('decoupled_rrr.report', 'templates'));"
            "print(sorted(env.list_templates()), len(player_script()))",
        )
        assert p.returncode == 0, p.stderr
        js = (SRC / "report" / "templates" / "player.js").read_text(encoding="utf-8")
        assert p.stdout.strip() == f"['player.js', 'report.css', 'report.html.j2'] {len(js)}"


# -- python -m decoupled_rrr -------------------------------------------------------------------------


def _run(args, cwd):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_python_m_runs_the_command_line(tmp_path):
    """``python -m decoupled_rrr`` is the command: the same help, the same files, the same errors."""
    script = Path(sys.executable).with_name("decoupled-rrr")  # the console script of this environment
    if not script.exists():
        pytest.skip("decoupled-rrr is not installed in this environment")
    command, module = [str(script)], [sys.executable, "-m", "decoupled_rrr"]
    helps = [_run([*c, "--help"], tmp_path) for c in (command, module)]
    assert helps[0].returncode == helps[1].returncode == 0
    assert helps[1].stdout == helps[0].stdout and helps[1].stdout.startswith("usage: decoupled-rrr ")
    for c, out in ((command, "a"), (module, "b")):
        assert _run([*c, "plan", "--output", out], tmp_path).returncode == 0
    assert (tmp_path / "a" / "trajectory.csv").read_text() == (tmp_path / "b" / "trajectory.csv").read_text()
    bad = [_run([*c, "singularities", "--x", "5", "--y", "5"], tmp_path) for c in (command, module)]
    assert bad[0].returncode == bad[1].returncode == 2
    assert bad[1].stderr == bad[0].stderr and len(bad[1].stderr.splitlines()) == 1


# -- CITATION.cff and CHANGELOG.md -----------------------------------------------------------------------


# The keys of Citation File Format 1.2.0 (its schema's properties, top level and reference)
CFF_KEYS = set(
    "abstract authors cff-version commit contact date-released doi identifiers keywords license "
    "license-url message preferred-citation references repository repository-artifact repository-code "
    "title type url version".split()
)
CFF_REFERENCE_KEYS = set(
    "abbreviation abstract authors collection-doi collection-title collection-type commit conference "
    "contact copyright data-type database database-provider date-accessed date-downloaded date-published "
    "date-released department doi edition editors editors-series end entry filename format identifiers "
    "institution isbn issn issue issue-date issue-title journal keywords languages license license-url "
    "loc-end loc-start location medium month nihmsid notes number number-volumes pages patent-states pmcid "
    "publisher recipients repository repository-artifact repository-code scope section senders start "
    "status term thesis-type title translators type url version volume volume-title year "
    "year-original".split()
)


def test_citation_file_is_valid_cff_citing_the_toolkit_and_the_seed_paper():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert set(cff) <= CFF_KEYS, set(cff) - CFF_KEYS  # no key the format does not define
    assert all(set(r) <= CFF_REFERENCE_KEYS for r in cff["references"]), cff["references"]
    # the keys Citation File Format 1.2.0 requires, with their types
    assert cff["cff-version"] == "1.2.0"
    assert isinstance(cff["message"], str) and cff["message"].strip()
    assert isinstance(cff["title"], str) and cff["title"].startswith("decoupled-rrr")
    assert cff["authors"] and all("name" in a or "family-names" in a for a in cff["authors"])
    assert cff["type"] == "software" and cff["version"] == VERSION
    assert cff["license"] == PYPROJECT["project"]["license"]
    (paper,) = [r for r in cff["references"] if r["type"] == "conference-paper"]
    assert [a["family-names"] for a in paper["authors"]] == ["Briot", "Arakelian", "Chablat", "Wenger"]
    assert (paper["year"], paper["start"], paper["end"], paper["publisher"]["name"]) == (
        2012,
        109,
        116,
        "Springer",
    )
    assert re.fullmatch(r"10\.\d{4,9}/\S+", paper["doi"]) and paper["doi"] == "10.1007/978-3-7091-1379-0_14"
    assert "RoManSy 19" in paper["collection-title"]
    # the same paper as the code cites (decoupled_rrr.paper.PAPER_CITATION)
    from decoupled_rrr.paper import PAPER_CITATION

    assert paper["title"] in PAPER_CITATION and "hal-00687694" in PAPER_CITATION
    assert {"type": "other", "value": "hal-00687694"}.items() <= paper["identifiers"][1].items()


KEEP_A_CHANGELOG_SECTIONS = {"Added", "Changed", "Deprecated", "Removed", "Fixed", "Security"}


def test_changelog_has_this_version_in_keep_a_changelog_form():
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert text.startswith("# Changelog\n") and "keepachangelog.com" in text
    versions = re.findall(r"^## \[([^\]]+)\](?: - (\S+))?$", text, re.M)
    assert versions and versions[0][0] == VERSION, versions
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}|Unreleased", versions[0][1]), versions[0]
    body = text.split(f"## [{VERSION}]", 1)[1].split("\n## [", 1)[0]
    sections = re.findall(r"^### (.+)$", body, re.M)
    assert {"Added", "Changed"} <= set(sections) <= KEEP_A_CHANGELOG_SECTIONS, sections
    for issue in (11, 12, 13, 14, 15, 16, 20, 21, 22, 23, 24, 25, 26):  # this wave's and the earlier waves'
        assert re.search(rf"\bissues? [\d\-, ]*\b{issue}\b", body), issue
