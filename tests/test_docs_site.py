"""The documentation site: every public name has a docstring, a cross-reference to a name that does
not exist fails the build, and the whole site (API reference, pages, notebook, example gallery)
builds offline with warnings as errors."""

from __future__ import annotations

import ast
import dataclasses
import enum
import functools
import importlib
import inspect
import pkgutil
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

import decoupled_rrr

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

pytest.importorskip("sphinx")


# -- the public API has docstrings ---------------------------------------------------------------


def public_packages() -> list[str]:
    """``decoupled_rrr`` and each subpackage whose ``__init__`` declares an ``__all__``."""
    out = ["decoupled_rrr"]
    for info in pkgutil.walk_packages(decoupled_rrr.__path__, "decoupled_rrr."):
        if info.ispkg and "__all__" in vars(importlib.import_module(info.name)):
            out.append(info.name)
    return out


@functools.cache
def _top_level(module) -> list:
    """The top-level statements of ``module``'s source (parsed once), [] without a source."""
    try:
        return ast.parse(inspect.getsource(module)).body
    except (OSError, TypeError):
        return []


def attribute_docstring(module, name: str) -> str | None:
    """The string literal right after ``name = ...`` at the top level of ``module``'s source."""
    body = _top_level(module)
    for node, after in zip(body, body[1:], strict=False):
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        names = [e for t in targets for e in (t.elts if isinstance(t, ast.Tuple) else [t])]  # A, B = ...
        if any(isinstance(t, ast.Name) and t.id == name for t in names):
            if isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant):
                return after.value.value if isinstance(after.value.value, str) else None
    return None


def own_docstring(obj) -> str | None:
    """``obj``'s own docstring: not inherited, and not the signature that ``dataclass`` or
    ``NamedTuple`` write when there is none."""
    doc = vars(obj).get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    if not isinstance(doc, str) or not doc.strip():
        return None
    if inspect.isclass(obj) and re.fullmatch(rf"{re.escape(obj.__name__)}\(.*\)", doc.strip(), re.S):
        return None
    return doc


def missing_docstrings(package: str, names) -> list[str]:
    """The public names of ``package`` (and the public methods and properties of its classes)
    that have no docstring. A constant's docstring is the string after its assignment in the
    module that defines it; a property may instead be an entry of its class's ``Attributes``."""
    missing = []
    face = importlib.import_module(package)
    for name in names:
        obj = getattr(face, name)
        where = f"{package}.{name}"
        if inspect.ismodule(obj) or inspect.isclass(obj) or inspect.isroutine(obj):
            if own_docstring(obj) is None and not (
                inspect.isclass(obj) and attribute_docstring(sys.modules[obj.__module__], name)
            ):  # a namedtuple's docstring follows its assignment, as a constant's does
                missing.append(where)
        elif not any(
            vars(m).get(name) is obj and attribute_docstring(m, name)
            for n, m in list(sys.modules.items())
            if n.split(".")[0] == "decoupled_rrr"
        ):
            missing.append(f"{where} (a constant: a docstring after its assignment)")
        if not inspect.isclass(obj) or issubclass(obj, enum.Enum):
            continue
        class_doc = own_docstring(obj) or ""
        for attr, value in vars(obj).items():
            if attr.startswith("_") or (dataclasses.is_dataclass(obj) and attr in obj.__dataclass_fields__):
                continue
            func = value.__func__ if isinstance(value, (staticmethod, classmethod)) else value
            if not (inspect.isfunction(func) or isinstance(func, property)):
                continue
            if not (func.__doc__ or "").strip():
                if isinstance(func, property) and re.search(rf"^\s*{attr}\s*:", class_doc, re.M):
                    continue  # numpydoc: a property described in the class's Attributes
                missing.append(f"{where}.{attr}")
    return missing


def test_every_public_name_has_a_docstring():
    packages = public_packages()
    assert {"decoupled_rrr", "decoupled_rrr.planning", "decoupled_rrr.simulation"} <= set(packages)
    names = {p: importlib.import_module(p).__all__ for p in packages}
    assert sum(len(n) for n in names.values()) > 120  # the walk sees the whole public API
    missing = [m for p in packages for m in missing_docstrings(p, names[p])]
    assert not missing, "public names without a docstring:\n" + "\n".join(missing)


def public_modules() -> list[str]:
    """Every module of the package whose dotted name has no part starting with ``_``."""
    return ["decoupled_rrr"] + [
        info.name
        for info in pkgutil.walk_packages(decoupled_rrr.__path__, "decoupled_rrr.")
        if not any(part.startswith("_") for part in info.name.split("."))
    ]


def module_names(module: str) -> list[str]:
    """A module's public names: its ``__all__``, or without one the public classes and functions it
    defines."""
    mod = importlib.import_module(module)
    if "__all__" in vars(mod):
        return list(mod.__all__)
    return [
        n
        for n, obj in vars(mod).items()
        if not n.startswith("_")
        and (inspect.isclass(obj) or inspect.isfunction(obj))
        and obj.__module__ == module
    ]


KNOWN_GAPS = {
    # formats/trajectory_csv.py is changed on another branch this session: its column tuples (the
    # same objects in formats.plans) get their docstrings there, and the test below then fails
    # until these entries go
    f"decoupled_rrr.formats.{module}.{name}"
    for module in ("trajectory_csv", "plans")
    for name in ("INPUT_COLUMNS", "JERK_COLUMNS", "OUTPUT_COLUMNS")
}


def test_every_public_module_name_has_a_docstring():
    """Not only the packages' faces: every name in every public module's ``__all__`` (or, in a
    module without one, every public class and function it defines), and its classes' public
    methods and properties."""
    modules = public_modules()
    assert {
        "decoupled_rrr.simulation.lqr",
        "decoupled_rrr.robots.robot",
        "decoupled_rrr.kernels.codegen",
    } <= set(modules)
    names = {m: module_names(m) for m in modules}
    assert sum(len(n) for n in names.values()) > 900  # the walk sees every module's names
    missing = {m.split(" ")[0] for module in modules for m in missing_docstrings(module, names[module])}
    assert missing <= set(KNOWN_GAPS), "public names without a docstring:\n" + "\n".join(
        sorted(missing - set(KNOWN_GAPS))
    )
    assert missing == set(KNOWN_GAPS), sorted(set(KNOWN_GAPS) - missing)  # a gap filled: drop it above


def test_the_docstring_check_catches_what_is_missing(tmp_path, monkeypatch):
    """Not vacuous: a function, a dataclass, a method, a constant and a namedtuple without docstrings
    are each found; a documented constant (alone or in a tuple assignment), a namedtuple with the
    docstring after its assignment and a property listed in its class's Attributes are not."""
    (tmp_path / "fake_face").mkdir()
    (tmp_path / "fake_face" / "__init__.py").write_text(
        "from dataclasses import dataclass\n"
        "def f(x):\n    return x\n"
        "@dataclass\nclass D:\n    a: int = 0\n"
        "    def m(self):\n        return 1\n"
        "    @property\n    def p(self):\n        return 2\n"
        "class E:\n    '''E.\n\n    Attributes\n    ----------\n    p : int\n        Two.\n    '''\n"
        "    @property\n    def p(self):\n        return 2\n"
        "LIMIT = 3.5\n"
        "TOL = 1e-9\n'''Tolerance (rad).'''\n"
        "from collections import namedtuple\n"
        "N = namedtuple('N', ['a'])\n'''A pair (m).'''\n"
        "M = namedtuple('M', ['a'])\n"
        "LO, HI = 1.0, 2.0\n'''The bounds (s).'''\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(sys.modules, "decoupled_rrr.fake_face", importlib.import_module("fake_face"))
    found = missing_docstrings(
        "decoupled_rrr.fake_face", ["f", "D", "E", "LIMIT", "TOL", "N", "M", "LO", "HI"]
    )
    assert [m.split(" ")[0] for m in found] == [
        "decoupled_rrr.fake_face.f",
        "decoupled_rrr.fake_face.D",
        "decoupled_rrr.fake_face.D.m",
        "decoupled_rrr.fake_face.D.p",
        "decoupled_rrr.fake_face.LIMIT",
        "decoupled_rrr.fake_face.M",
    ], found


# -- cross-references resolve, or the build fails ------------------------------------------------------

_MINI_CONF = """
import importlib.util
spec = importlib.util.spec_from_file_location("site_conf", {conf!r})
site = importlib.util.module_from_spec(spec)
spec.loader.exec_module(site)
extensions = ["sphinx.ext.autodoc"]
nitpicky = True
nitpick_ignore_regex = site.nitpick_ignore_regex
autodoc_typehints = site.autodoc_typehints
setup = site.setup
"""


def test_a_renamed_function_breaks_the_build(tmp_path):
    """A reference by the public name (the package's face) links to the definition; the same
    reference to a name that no longer exists is an error; another library's name is checked
    too, and shown unlinked (the site is built offline)."""
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(_MINI_CONF.format(conf=str(DOCS / "conf.py")))
    (src / "index.rst").write_text(
        "Mini\n====\n\n.. automodule:: decoupled_rrr.planning.plan\n   :members: plan_paper\n\n"
        ":func:`decoupled_rrr.planning.plan_paper`, :func:`math.hypot`; stale:\n"
        ":func:`decoupled_rrr.planning.plan_papers`, :func:`math.hypotenuse`.\n"
    )
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-b",
            "html",
            "-W",
            "--keep-going",
            "-n",
            "-q",
            str(src),
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode != 0
    assert re.findall(r"reference target not found: (\S+)", p.stderr) == [
        "decoupled_rrr.planning.plan_papers",
        "math.hypotenuse",
    ], p.stderr
    html = (tmp_path / "out" / "index.html").read_text()
    assert 'href="#decoupled_rrr.planning.plan.plan_paper"' in html


# -- the whole site ---------------------------------------------------------------------------------------


@pytest.mark.slow
def test_site_builds_offline_with_warnings_as_errors(tmp_path):
    out = tmp_path / "html"
    tic, cpu = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(
        [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-n", "-E", "-j", "auto"]
        + ["-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    seconds = time.perf_counter() - tic
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert p.returncode == 0, p.stderr[-6000:]
    cpu_seconds = after.ru_utime + after.ru_stime - cpu.ru_utime - cpu.ru_stime
    print(f"docs built in {seconds:.1f} s ({cpu_seconds:.1f} s of CPU, the notebook's kernel included)")

    # the README as the front page, the docs pages, the changelog
    assert "What it finds on the paper" in (out / "index.html").read_text()
    for page in ("conventions", "paper-notes", "control", "architecture", "changelog"):
        assert (out / f"{page}.html").stat().st_size > 5_000, page
    assert "Keep a Changelog" in (out / "changelog.html").read_text()
    assert (out / "_images" / "conventions.png").exists()  # the pages' figures are copied

    # the API reference: a page for every public module (robots/, kernels/codegen, simulation/lqr, ...)
    pages = {f.stem for f in (out / "api" / "generated").glob("decoupled_rrr*.html")}
    assert set(public_modules()) <= pages, sorted(set(public_modules()) - pages)
    # ... and each public name documented where it is defined
    ids = set()
    for page in (out / "api" / "generated").glob("*.html"):
        ids |= set(re.findall(r'id="(decoupled_rrr[\w.]*)"', page.read_text()))
    for package in public_packages():
        face = importlib.import_module(package)
        for name in face.__all__:
            obj = getattr(face, name)
            if inspect.isclass(obj) or inspect.isroutine(obj):
                assert f"{obj.__module__}.{obj.__qualname__}" in ids, f"{package}.{name}"
            elif not inspect.ismodule(obj):
                assert any(i.endswith("." + name) for i in ids), f"{package}.{name}"

    # the notebook, executed, and the example gallery, with their figures
    tour = (out / "notebooks" / "tour.html").read_text()
    assert "singular platform angles phi (deg): [128.53 356.55]" in tour
    assert len(re.findall(r"<img[^>]+(?:src=\"data:image/png|\.png)", tour)) >= 3
    gallery = (out / "gallery" / "api_tour.html").read_text()
    assert "orientation singularities (deg): [128.5275 356.5486]" in gallery
    figures = re.findall(r'src="(\.\./_images/sphx_glr_api_tour_\d+\.png)"', gallery)
    assert figures and all((out / "gallery" / f).stat().st_size > 10_000 for f in figures), figures
    assert seconds < 300, seconds  # 50 s at a load of 4.5 on the 2-core machine, 36 s of CPU
