"""The layout rule of docs/architecture.md: imports go down (or sideways), never up; docs point at
code that exists."""

from __future__ import annotations

import argparse
import ast
import enum
import importlib
import inspect
import re
import types
import typing
from pathlib import Path

import numpy as np
import pytest

from decoupled_rrr.design import PAPER_DESIGN, Design
from decoupled_rrr.planning import Method

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "decoupled_rrr"


def _layers() -> dict[str, int]:
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = re.search(r"```layers\n(.*?)```", text, re.S).group(1)
    out = {}
    for line in block.strip().splitlines():
        level, *names = line.split()
        for n in names:
            out[n] = int(level)
    return out


LAYERS = _layers()


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _layer(module: str) -> int | None:
    """Layer of a module of the package (``decoupled_rrr.x.y``): the longest table name that covers it."""
    name = module.removeprefix("decoupled_rrr.") if module != "decoupled_rrr" else "decoupled_rrr"
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in LAYERS:
            return LAYERS[".".join(parts[:k])]
    return None


def _imports(path: Path, mod: str):
    """(line, absolute module) of every import of the package in a file, function-level ones included."""
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("decoupled_rrr"):
                if node.module is None or node.level and not node.module:
                    for a in node.names:  # from . import x  -> decoupled_rrr.pkg.x
                        yield node.lineno, f"{target}.{a.name}"
                else:
                    yield node.lineno, target
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("decoupled_rrr"):
                    yield node.lineno, a.name


SOURCES = sorted(PKG.rglob("*.py"))


def test_every_module_has_a_layer():
    missing = [_module_name(p) for p in SOURCES if _layer(_module_name(p)) is None]
    assert not missing, f"modules with no layer in docs/architecture.md: {missing}"


def _upward(path: Path, mod: str) -> list[str]:
    here = _layer(mod)
    up = []
    for line, target in _imports(path, mod):
        there = _layer(target)
        if there is None:  # an attribute imported from a package face: judge by the package
            there = _layer(target.rsplit(".", 1)[0])
        if there is not None and there > here:
            up.append(f"{path.name}:{line} imports {target} (layer {there} > {here})")
    return up


@pytest.mark.parametrize("path", SOURCES, ids=[_module_name(p) for p in SOURCES])
def test_no_upward_import(path):
    up = _upward(path, _module_name(path))
    assert not up, "\n".join(up)


def test_the_rule_catches_an_upward_import(tmp_path):
    """Not vacuous: a planning module importing the report (inside a function too) is flagged,
    sideways is not."""
    f = tmp_path / "fake.py"
    f.write_text(
        "from ..dynamics import inverse_dynamics\nfrom .laws import Motion\n"
        "def g():\n    from ..report import reproduce\n    from .. import simulation\n"
    )
    up = _upward(f, "decoupled_rrr.planning.fake")
    assert len(up) == 2 and "decoupled_rrr.report" in up[0] and "decoupled_rrr.simulation" in up[1], up
    assert _layer("decoupled_rrr.formats.plans") == 8 and _layer("decoupled_rrr.io.atomic") == 0


def _run_imports(tree: ast.Module, mod: str, is_package: bool, modules) -> set[str]:
    """The package's modules that a module imports when it runs: at module level and inside
    functions, not under ``if TYPE_CHECKING:`` (never run). ``from .x import y`` imports ``x`` (and
    ``x.y`` where that is a module); importing ``pkg.x`` runs ``pkg`` first, which a lazy face
    makes cheap and cycle-free."""
    package = mod if is_package else mod.rsplit(".", 1)[0]

    def walk(nodes):
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                yield from walk(node.orelse)
            elif isinstance(node, ast.Import | ast.ImportFrom):
                yield node
            else:  # the statements inside (an import is a statement: expressions need no visit)
                for name in ("body", "orelse", "finalbody", "handlers", "cases"):
                    yield from walk(getattr(node, name, ()))

    out = set()
    for node in walk(tree.body):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")
            base = base[: len(base) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            names = [target] + [f"{target}.{a.name}" for a in node.names]
        else:
            names = [a.name for a in node.names]
        out |= {n for n in names if n in modules and n != mod}
    return out


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``graph`` ({module: modules it imports}): its strongly connected
    components of two or more modules (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while not comp or comp[-1] != v:
                comp.append(stack.pop())
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def _import_graph(pkg: Path = PKG) -> dict[str, set[str]]:
    paths = {_module_name(p) if pkg == PKG else _fake_name(p, pkg): p for p in sorted(pkg.rglob("*.py"))}
    trees = {p: TREES.get(p) or ast.parse(p.read_text()) for p in paths.values()}
    return {m: _run_imports(trees[p], m, p.name == "__init__.py", paths) for m, p in paths.items()}


def _fake_name(path: Path, pkg: Path) -> str:
    parts = list(path.relative_to(pkg.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


KNOWN_CYCLES: list[list[str]] = []
"""Import cycles left, to be removed at their root (none); the test fails when a listed one is gone
too, so that this list can only shrink."""


def test_no_import_cycle():
    """No module imports one that imports it back, directly or through others, at module level or
    inside a function (a function-level import defers a cycle, it does not remove it)."""
    graph = _import_graph()
    assert len(graph) > 100 and sum(map(len, graph.values())) > 300  # not vacuous: the package was read
    cycles = _cycles(graph)
    assert cycles == KNOWN_CYCLES, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_rule_catches_a_cycle(tmp_path):
    """Not vacuous: a cycle through a function-level import and a package face is found, one
    under TYPE_CHECKING is not, and an acyclic chain is not."""
    pkg = tmp_path / "fake"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .c import C\n")
    (pkg / "a.py").write_text("from .b import B\nfrom . import d\n")
    (pkg / "b.py").write_text("def f():\n    from .sub import C\n")
    (pkg / "sub" / "c.py").write_text("from ..a import A\n")
    (pkg / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import A\n")
    assert _cycles(_import_graph(pkg)) == [["fake.a", "fake.b", "fake.sub", "fake.sub.c"]]


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _is_module(dotted: str) -> bool:
    """``decoupled_rrr.a.b`` is a module or a package of the package."""
    rel = Path(*dotted.split(".")[1:]) if "." in dotted else Path()
    return (PKG / rel).with_suffix(".py").is_file() or (PKG / rel / "__init__.py").is_file()


def _private_reach_ins(path: Path, mod: str) -> list[str]:
    """Every use of another module's underscore name in a file: ``from X import _name``, ``X._name``
    on a module bound by an import, and a ``_name`` a package face exports through ``lazy_exports``."""
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text())
    bound = {}  # {local name: the package's module it is} of the imports here
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                target = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("decoupled_rrr"):
                continue
            for a in node.names:
                if _private(a.name) and target != mod:
                    out.append(f"{path.name}:{node.lineno} imports {a.name} from {target}")
                if _is_module(f"{target}.{a.name}"):
                    bound[a.asname or a.name] = f"{target}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("decoupled_rrr"):
                    local = a.asname or a.name.split(".")[0]  # import a.b binds a; import a.b as c binds a.b
                    bound[local] = a.name if a.asname else local
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            chain, root = [], node.value  # decoupled_rrr.a.b._c: a module's name, not an object's
            while isinstance(root, ast.Attribute):
                chain, root = [root.attr, *chain], root.value
            if (
                isinstance(root, ast.Name)
                and root.id in bound
                and _is_module(".".join([bound[root.id], *chain]))
            ):
                out.append(f"{path.name}:{node.lineno} reads {ast.unparse(node)}")
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "lazy_exports":
            for value in node.args[1].values if isinstance(node.args[1], ast.Dict) else ():
                text = value.value if isinstance(value, ast.Constant) else ast.unparse(value)
                out += [f"{path.name}:{node.lineno} exports {n}" for n in str(text).split() if _private(n)]
    return out


@pytest.mark.parametrize("path", SOURCES, ids=[_module_name(p) for p in SOURCES])
def test_no_private_name_of_another_module(path):
    """A name another module uses is public in its home (no underscore, in ``__all__``, documented)."""
    bad = _private_reach_ins(path, _module_name(path))
    assert not bad, "\n".join(bad)


USERS = sorted(p for d in ("examples", "benchmarks", "docs") for p in (ROOT / d).rglob("*.py"))
"""The package's own users outside it (not the tests, which may test private helpers)."""


@pytest.mark.parametrize("path", USERS, ids=[str(p.relative_to(ROOT)) for p in USERS])
def test_examples_benchmarks_and_docs_use_only_public_names(path):
    bad = _private_reach_ins(path, "decoupled_rrr_user")
    assert not bad, "\n".join(bad)


def test_the_private_rule_catches_a_reach_in(tmp_path):
    """Not vacuous: each of the three ways to reach a private name is flagged; a module's own names,
    dunders and other packages' names are not."""
    f = tmp_path / "fake.py"
    f.write_text(
        "from .reference import _Hermite, Hermite\nfrom numpy import _core\nfrom . import settings\n"
        "from ..lazy import lazy_exports\nfrom .fake import _own\nimport decoupled_rrr.design\n"
        "def g():\n    from ..figures.plots import _STYLE as S\n    return settings._mujoco(), "
        "settings.__doc__\n"
        "x = decoupled_rrr._hidden\ny = decoupled_rrr.design._TRIPLES, decoupled_rrr.design.Design._x\n"
        "__getattr__, __dir__, __all__ = lazy_exports(__name__, {'.a': 'b _c', '.lazy': '__version__'})\n"
    )
    bad = _private_reach_ins(f, "decoupled_rrr.simulation.fake")
    assert sorted(b.split(" ", 1)[1] for b in bad) == [
        "exports _c",
        "imports _Hermite from decoupled_rrr.simulation.reference",
        "imports _STYLE from decoupled_rrr.figures.plots",
        "reads decoupled_rrr._hidden",
        "reads decoupled_rrr.design._TRIPLES",
        "reads settings._mujoco",
    ], bad


def _declared(tree: ast.Module) -> tuple[set[str] | None, dict[str, bool]]:
    """(the names of a module's literal ``__all__``, None without one; {name: has a docstring} of
    its module-level functions and classes)."""
    names = None
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.List | ast.Tuple):
            if any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
                names = set(ast.literal_eval(node.value))
    documented = {
        node.name: ast.get_docstring(node) is not None
        for node in tree.body
        if isinstance(node, ast.FunctionDef | ast.ClassDef)
    }
    return names, documented


TREES = {p: ast.parse(p.read_text()) for p in SOURCES}  # parsed once, for the rules below
DECLARED = {_module_name(p): _declared(TREES[p]) for p in SOURCES}
LAZY_FACES = {m for m, p in zip(DECLARED, SOURCES, strict=True) if "lazy_exports(" in p.read_text()}


def _undeclared_uses(path: Path, mod: str, declared=DECLARED) -> list[str]:
    """Every name a file imports from another module of the package (``from .x import name``) that
    is not public in its home: the home has no literal ``__all__``, or ``__all__`` does not list the
    name, or the name (a function or class defined there) has no docstring. A lazy face
    (``lazy_exports``) declares its names by construction; a submodule imported by name is a module."""
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not (isinstance(node, ast.ImportFrom) and node.level):
            continue
        base = package.split(".")
        target = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
        if target == mod or target not in declared or target in LAZY_FACES:
            continue
        names, documented = declared[target]
        for a in node.names:
            if f"{target}.{a.name}" in declared or _private(a.name):  # a module; _name: the rule above
                continue
            if names is None:
                out.append(f"{path.name}:{node.lineno} imports {a.name} from {target}, which has no __all__")
            elif a.name not in names:
                out.append(f"{path.name}:{node.lineno} imports {a.name} from {target}, not in its __all__")
            elif not documented.get(a.name, True):
                out.append(f"{path.name}:{node.lineno} imports {a.name} from {target}: it has no docstring")
    return out


@pytest.mark.parametrize("path", SOURCES, ids=[_module_name(p) for p in SOURCES])
def test_a_name_another_module_imports_is_public_in_its_home(path):
    """docs/architecture.md: a name another module uses is public in its home (no underscore, in
    ``__all__``, documented)."""
    bad = _undeclared_uses(path, _module_name(path))
    assert not bad, "\n".join(bad)


def test_the_public_rule_catches_an_undeclared_name(tmp_path):
    """Not vacuous: a name outside its home's ``__all__``, a home with no ``__all__`` and a listed
    name without a docstring are flagged; a listed, documented name and a submodule are not."""
    home = ast.parse(
        '__all__ = ["f", "LIMIT", "g"]\ndef f():\n    """Doc."""\nLIMIT = 1\n'
        "def g(): ...\ndef h():\n    '''Doc.'''\n"
    )
    declared = {
        "decoupled_rrr.planning.home": _declared(home),
        "decoupled_rrr.planning.bare": (None, {"k": True}),
        "decoupled_rrr.planning.sub": (set(), {}),
        "decoupled_rrr.planning.sub.leaf": (set(), {}),
    }
    f = tmp_path / "fake.py"
    f.write_text("from .home import f, LIMIT, g, h\nfrom .bare import k\nfrom .sub import leaf\n")
    bad = _undeclared_uses(f, "decoupled_rrr.planning.fake", declared)
    assert [b.split(" ", 1)[1] for b in bad] == [
        "imports g from decoupled_rrr.planning.home: it has no docstring",
        "imports h from decoupled_rrr.planning.home, not in its __all__",
        "imports k from decoupled_rrr.planning.bare, which has no __all__",
    ], bad


FACES = ["decoupled_rrr"] + sorted(
    f"decoupled_rrr.{p.name}" for p in PKG.iterdir() if (p / "__init__.py").is_file()
)
"""The package and its subpackages: their ``__all__`` is the public API."""


def public_api() -> dict[str, object]:
    """{qualified name: object} of every function and class the faces' ``__all__`` export (once each)."""
    out = {}
    for face in FACES:
        mod = importlib.import_module(face)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                out.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    return out


def _is_option(kind) -> bool:
    """A number, a string, a flag or an enum (or one of them or None): what an option is."""
    if isinstance(kind, types.UnionType) or typing.get_origin(kind) is typing.Union:
        return all(_is_option(k) for k in typing.get_args(kind) if k is not type(None))
    return kind in (bool, int, float, str) or (inspect.isclass(kind) and issubclass(kind, enum.Enum))


def _hint(func, p: inspect.Parameter):
    """The type of parameter ``p`` (its annotation evaluated in ``func``'s module),
    ``inspect.Parameter.empty`` without one; a name the module imports only for type checkers (a
    class, not an option) as ``object``."""
    if p.annotation is p.empty or not isinstance(p.annotation, str):
        return p.annotation
    try:
        return eval(p.annotation, func.__globals__)  # noqa: S307 (the package's own annotations)
    except NameError:
        return object


def _positional_options(func) -> list[str]:
    """The parameters of ``func`` that have a default, may be passed by position and are options."""
    return [
        p.name
        for p in inspect.signature(func).parameters.values()
        if p.kind is p.POSITIONAL_OR_KEYWORD
        and p.default is not p.empty
        and ((h := _hint(func, p)) is p.empty or _is_option(h))
    ]


def test_options_are_keyword_only():
    """docs/architecture.md: a library function takes its data positionally and its options by
    keyword (after ``*``). An unannotated parameter with a default counts as an option."""
    functions = {n: f for n, f in public_api().items() if inspect.isfunction(f)}
    assert len(functions) > 50  # not vacuous: the faces were read
    bad = {n: ps for n, f in functions.items() if (ps := _positional_options(f))}
    assert not bad, bad


def test_the_option_rule_catches_a_positional_option():
    def f(design: Design = PAPER_DESIGN, samples: int = 10, method: Method | None = None, pose=None): ...

    def g(design: Design = PAPER_DESIGN, pose: np.ndarray | None = None, *, samples: int = 10): ...

    assert _positional_options(f) == ["samples", "method", "pose"] and _positional_options(g) == []


def test_each_command_has_its_module_and_its_run_function():
    """docs/architecture.md: ``cli/GROUP.py`` has ``add_parser(sub)``; each command's function is
    ``run`` in a module of one command, ``run_NAME`` in a group; ``cli.COMMANDS`` lists them all."""
    from decoupled_rrr import cli

    sizes = {}
    for module, _ in cli.COMMANDS.values():
        sizes[module] = sizes.get(module, 0) + 1
    assert 1 in sizes.values() and max(sizes.values()) > 1  # not vacuous: single commands and groups
    for name, (module, help_text) in cli.COMMANDS.items():
        mod = importlib.import_module(module)
        assert callable(getattr(mod, "add_parser", None)), module
        (commands,) = (
            a for a in cli.build_parser([name])._actions if isinstance(a, argparse._SubParsersAction)
        )
        func = commands.choices[name].get_default("func")  # what its module's add_parser set
        want = "run" if sizes[module] == 1 else "run_" + name.replace("-", "_")
        assert (func.__module__, func.__name__) == (module, want), name
        assert help_text and (PKG / "cli" / (module.rsplit(".", 1)[1] + ".py")).is_file()
    assert sorted(p.stem for p in (PKG / "cli").glob("*.py")) == sorted(
        {m.rsplit(".", 1)[1] for m, _ in cli.COMMANDS.values()} | {"__init__", "common", "guard"}
    )


def test_no_module_over_500_lines():
    long = {str(p.relative_to(ROOT)): n for p in SOURCES if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long


DOCS = ["docs/paper-notes.md", "docs/conventions.md", "docs/architecture.md", "README.md"]
DOTTED = re.compile(r"`((?:decoupled_rrr\.)?[a-z_]+(?:\.[A-Za-z_][A-Za-z0-9_]*)+)(?:\(\))?`")
FILE_SUFFIXES = {"py", "md", "toml", "json", "csv", "html", "png", "svg", "gif", "xml", "parquet"}
TOP = {p.stem for p in PKG.iterdir() if p.suffix == ".py" or (p / "__init__.py").exists()} - {"__init__"}


def _resolves(name: str) -> bool:
    parts = name.removeprefix("decoupled_rrr.").split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module("decoupled_rrr." + ".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


@pytest.mark.parametrize("doc", DOCS)
def test_dotted_names_in_docs_resolve(doc):
    """Every `module.name` of the package that a doc cites exists."""
    text = (ROOT / doc).read_text()
    names = [
        m
        for m in DOTTED.findall(text)
        if m.removeprefix("decoupled_rrr.").split(".")[0] in TOP and m.rsplit(".", 1)[-1] not in FILE_SUFFIXES
    ]
    bad = [n for n in names if not _resolves(n)]
    assert not bad, f"{doc} names code that does not exist: {bad}"


def _table_rows() -> dict[str, str]:
    """{first cell: the rest of the row} of the folder table of docs/architecture.md."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    return {m[1]: m[2] for m in re.finditer(r"^\| `([^`]+)` \|(.*)$", text, re.M)}


def _unlisted(rows: dict[str, str], pkg: Path = PKG) -> list[str]:
    """The package's modules the table does not name: a top-level module without its row
    (``errors.py``), a subpackage without its row (``planning/``) or a module of it not written
    in backticks in that row (`` `robot_time` ``, `` `guard.py` ``, `` `toml_schema.Table` ``)."""
    out = []
    for p in sorted(pkg.iterdir()):
        if (p / "__init__.py").is_file():
            row = rows.get(f"{p.name}/")
            if row is None:
                out.append(f"{p.name}/")
                continue
            out += [
                f"{p.name}/{f.stem}"
                for f in sorted(p.glob("*.py"))
                if f.stem != "__init__" and not re.search(rf"`{f.stem}[`.]", row)
            ]
        elif p.suffix == ".py" and p.name != "__init__.py" and p.name not in rows:
            out.append(p.name)
    return out


def test_the_folder_table_names_every_module():
    """docs/architecture.md's table lists every module that exists (a newcomer finds each from it)."""
    rows = _table_rows()
    assert len(rows) > 20  # not vacuous: the table was read
    assert not _unlisted(rows), _unlisted(rows)


def test_the_table_rule_catches_an_unlisted_module(tmp_path):
    for name in ("pkg/__init__.py", "pkg/listed.py", "pkg/hidden.py", "alone.py", "sub/__init__.py"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("")
    assert _unlisted({"pkg/": "`listed.py` and hidden"}, tmp_path) == ["alone.py", "pkg/hidden", "sub/"]


def _diagram_layers(doc: str) -> list[tuple[str, int]]:
    """(name, layer) of each name of the layers table in the diagram of a docstring (its ``::``
    block), in the order written (``io/`` for ``io``)."""
    block = doc.split("::", 1)[1].split("\n\n", 2)[1]
    words = re.findall(r"[a-z_]+(?=/|\b)", block)
    return [(w, LAYERS[w]) for w in words if w in LAYERS]


def test_the_package_docstring_draws_the_layers_table():
    """``decoupled_rrr/__init__.py``'s diagram names every layer's modules in the table's order."""
    import decoupled_rrr

    drawn = _diagram_layers(decoupled_rrr.__doc__)
    assert [n for n, _ in drawn] and [k for _, k in drawn] == sorted(k for _, k in drawn), drawn
    missing = set(LAYERS) - {n for n, _ in drawn} - {"decoupled_rrr", "__main__"}
    assert not missing, f"the package docstring's diagram leaves out {sorted(missing)}"


def _repeated_fixtures(paths) -> dict[str, list[str]]:
    """{fixture name: the files} of every pytest fixture defined, with the same body, in more than
    one test file (it belongs in ``conftest.py``, once)."""
    seen: dict[tuple[str, str], list[str]] = {}
    for path in paths:
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef) and any(
                "fixture" in ast.unparse(d) for d in node.decorator_list
            ):
                body = node.body[1:] if ast.get_docstring(node) else node.body
                key = (node.name, ast.dump(ast.Module(body=body, type_ignores=[])))
                seen.setdefault(key, []).append(path.name)
    return {name: files for (name, _), files in seen.items() if len(files) > 1}


def test_no_fixture_is_written_twice():
    tests = sorted((ROOT / "tests").glob("*.py"))
    assert len(tests) > 30  # not vacuous: the suite was read
    repeated = _repeated_fixtures(tests)
    assert not repeated, repeated


def test_the_fixture_rule_catches_a_copy(tmp_path):
    fixture = '@pytest.fixture(scope="module")\ndef plan():\n    """{doc}"""\n    return plan_paper()\n'
    (tmp_path / "a.py").write_text(fixture.format(doc="One."))
    (tmp_path / "b.py").write_text(fixture.format(doc="Other words."))
    (tmp_path / "c.py").write_text(fixture.format(doc="Another.").replace("plan_paper()", "plan_robot()"))
    assert _repeated_fixtures(sorted(tmp_path.glob("*.py"))) == {"plan": ["a.py", "b.py"]}
