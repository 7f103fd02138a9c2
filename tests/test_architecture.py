"""The layout rule of docs/architecture.md: imports go down (or sideways), never up; docs point at code that exists."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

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
    """Not vacuous: a planning module importing the report (inside a function too) is flagged, sideways is not."""
    f = tmp_path / "fake.py"
    f.write_text(
        "from ..dynamics import inverse_dynamics\nfrom .laws import Motion\n"
        "def g():\n    from ..report import reproduce\n    from .. import simulation\n"
    )
    up = _upward(f, "decoupled_rrr.planning.fake")
    assert len(up) == 2 and "decoupled_rrr.report" in up[0] and "decoupled_rrr.simulation" in up[1], up
    assert _layer("decoupled_rrr.formats.plans") == 8 and _layer("decoupled_rrr.io.atomic") == 0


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
