"""Style and static types, from the suite: ``ruff check``, ``ruff format --check`` and mypy on ``src/``
with the settings of pyproject.toml (docs/architecture.md, "Static types"), and the public API fully
annotated. Each tool runs as a subprocess from the venv that runs the tests (the test extras pin them).
"""

from __future__ import annotations

import inspect
import subprocess
import sys
from pathlib import Path

import pytest
from test_architecture import public_api

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def _run(tool: str, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    exe = BIN / tool
    assert exe.is_file(), f"{exe} is missing: install the test extras (pip install -e '.[test]')"
    return subprocess.run([str(exe), *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def test_ruff_check_finds_nothing():
    r = _run("ruff", "check", "--no-fix", "--output-format", "concise", ".")
    assert r.returncode == 0, r.stdout[-20000:] + r.stderr


def test_ruff_format_changes_nothing():
    r = _run("ruff", "format", "--check", ".")
    assert r.returncode == 0, r.stdout[-20000:] + r.stderr


@pytest.mark.slow  # about 20 s of CPU from a cold cache (50 s on the shared 2-core machine)
def test_mypy_finds_nothing():
    r = _run("mypy")  # files, strictness and the untyped libraries: [tool.mypy] of pyproject.toml
    assert r.returncode == 0, r.stdout[-20000:] + r.stderr
    assert "Success" in r.stdout and "source files" in r.stdout  # not vacuous: it checked the package


def _methods(cls) -> list[tuple[str, object]]:
    """The public methods and properties a class of the package defines (and its own ``__init__``)."""
    out = []
    for name, obj in vars(cls).items():
        if name.startswith("_") and name not in ("__init__", "__call__"):
            continue
        func = obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj)
        if inspect.isfunction(func) and func.__module__ == cls.__module__:
            if name == "__init__" and "__create_fn__" in func.__qualname__:  # a dataclass's own
                continue
            out.append((name, func))
    return out


def _missing_annotations(func) -> list[str]:
    sig = inspect.signature(func)
    params = list(sig.parameters.values())
    if params and params[0].name in ("self", "cls"):
        params = params[1:]
    missing = [p.name for p in params if p.annotation is p.empty]
    if sig.return_annotation is sig.empty and func.__name__ != "__init__":
        missing.append("return")
    return missing


def test_the_public_api_is_fully_annotated():
    """Every function and class method a face's ``__all__`` exports has its parameters and its
    return annotated (mypy then checks the calls into the package as well as its bodies)."""
    api = public_api()
    bad = {}
    for name, obj in api.items():
        if inspect.isfunction(obj):
            if missing := _missing_annotations(obj):
                bad[name] = missing
        else:
            for method, func in _methods(obj):
                if missing := _missing_annotations(func):
                    bad[f"{name}.{method}"] = missing
    assert sum(inspect.isclass(o) for o in api.values()) > 20  # not vacuous: classes and functions
    assert not bad, bad


def test_the_annotation_check_catches_a_gap():
    def f(design, *, samples: int = 3) -> None: ...

    class C:
        def method(self, x: float):
            return x

        @property
        def value(self) -> float:
            return 1.0

    assert _missing_annotations(f) == ["design"]
    assert [(n, _missing_annotations(m)) for n, m in _methods(C)] == [("method", ["return"]), ("value", [])]
