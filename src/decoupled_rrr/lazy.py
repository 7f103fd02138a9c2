"""Lazy package faces (PEP 562): a package's public names imported on first use, not with the package.

``import decoupled_rrr`` (and ``decoupled_rrr.planning``, ...) then costs almost nothing; the
command line imports only what the command it runs needs. A package writes::

    __getattr__, __dir__, __all__ = lazy_exports(__name__, {".design": "Design load_design", ...})

and ``from decoupled_rrr import Design`` imports ``decoupled_rrr.design`` when it runs. A name
that is not exported but is a submodule (``decoupled_rrr.planning``) is imported as one.
"""

from __future__ import annotations

import importlib

__all__ = ["lazy_exports", "require"]


def lazy_exports(package: str, table: dict[str, str]):
    """``(__getattr__, __dir__, __all__)`` for ``package`` exporting, from each relative module of
    ``table`` (``".design"``; ``"."`` for submodules), the space-separated names of its value.
    ``__all__`` lists them in that order, less those that start with ``_``."""
    where = {name: module for module, names in table.items() for name in names.split()}
    names = list(where)
    namespace = importlib.import_module(package).__dict__

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            if name.startswith("__"):
                raise AttributeError(f"module {package!r} has no attribute {name!r}")
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as exc:
                if exc.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        if module == ".":  # a submodule listed in __all__
            value = importlib.import_module(f"{package}.{name}")
        else:
            value = getattr(importlib.import_module(module, package), name)
        namespace[name] = value  # found once: later reads are plain attribute reads
        return value

    def __dir__():
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__, [n for n in names if not n.startswith("_")]


def require(*modules: str) -> None:
    """Import each optional module now, so that a missing or broken extra ends a command before any
    work (an ``ImportError`` naming it; the command line says which extra installs it), not after
    hours of it. The modules stay imported for their later use.

    >>> require("json", "math")
    """
    for m in modules:
        importlib.import_module(m)


def __getattr__(name: str):
    if name == "__version__":  # decoupled_rrr.__version__: importlib.metadata costs ~40 ms, paid when asked
        import importlib.metadata

        return importlib.metadata.version("decoupled-rrr")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
