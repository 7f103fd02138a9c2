"""Sphinx configuration of the documentation site (``make docs`` builds it into ``docs/_build/html``).

Why Sphinx: the docstrings are numpydoc, and Sphinx with numpydoc is what NumPy, SciPy and
MuJoCo's documentation are built with; MyST-NB reads the Markdown pages (``docs/*.md``, the
README) and executes the notebook; sphinx-gallery runs ``examples/*.py`` and keeps their figures,
as Matplotlib's and scikit-learn's galleries do. Everything builds offline: no intersphinx, no
theme or font from the network.

The build is strict (``-W --keep-going -n``, ``tests/test_docs_site.py``): an unresolved
cross-reference, a module that no longer imports, a docstring numpydoc cannot parse, an example or
a notebook cell that raises, each fails it.
"""

from __future__ import annotations

import atexit
import enum
import importlib
import inspect
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
if str(ROOT / "src") not in sys.path:  # the tree being documented, before any installed copy
    sys.path.insert(0, str(ROOT / "src"))
# ... in the notebook's kernel too (a child process)
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "src"), os.environ.get("PYTHONPATH")]))

import decoupled_rrr  # noqa: E402

project = "decoupled-rrr"
author = "the decoupled-rrr authors"
copyright = "the decoupled-rrr authors"
release = version = decoupled_rrr.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "myst_nb",
    "sphinx_gallery.gen_gallery",
]

# -- sources --------------------------------------------------------------------------------------
# The pages that are not part of the site: scripts and their outputs, and the generated sources'
# leftovers of sphinx-gallery (its .py, .ipynb and .md5 copies are downloads, not pages).
exclude_patterns = ["_build", "**.ipynb_checkpoints", "gallery/*.ipynb", "gallery/*.py", "gallery/*.md5"]
templates_path = ["_templates"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
nitpicky = True  # every cross-reference must resolve
# ... but a private name (``_record``) is no page of the site: a role naming one points a reader
# of the source at it.
nitpick_ignore_regex = [(r"py:.*", r"(.*\.)?_[A-Za-z0-9][A-Za-z0-9_]*")]
suppress_warnings = ["config.cache"]  # sphinx-gallery's settings hold functions: not pickled, not an error

# -- API reference: every module, from its docstrings ----------------------------------------------
autosummary_generate = True
autosummary_ignore_module_all = False  # a module's members are its __all__
autodoc_typehints = "none"  # the numpydoc sections give types with shapes and units
# Every public name a module defines (its __all__ and the rest), documented where it is defined.
autodoc_default_options = {"members": True, "ignore-module-all": True, "member-order": "bysource"}


def _faces() -> list[str]:
    """The packages whose ``__init__`` is a face: a lazy ``__all__`` of names defined below it."""
    import pkgutil

    out = ["decoupled_rrr"]
    for info in pkgutil.walk_packages(decoupled_rrr.__path__, "decoupled_rrr."):
        mod = importlib.import_module(info.name)
        if info.ispkg and "__all__" in vars(mod):
            if any(defining_module(info.name, n) != info.name for n in mod.__all__):
                out.append(info.name)  # a package defining its own names is documented as a module
    return out


def defining_module(package: str, name: str) -> str:
    """Where ``package.name`` is defined: a class's or function's ``__module__``; for a constant,
    the module of the package that assigns it with a docstring (the face itself if none does,
    and the reference then fails to resolve)."""
    from sphinx.pycode import ModuleAnalyzer

    obj = getattr(importlib.import_module(package), name)
    if inspect.ismodule(obj):
        return package
    module = getattr(obj, "__module__", None)
    if (inspect.isclass(obj) or inspect.isroutine(obj)) and isinstance(module, str):
        return module
    for modname, mod in sorted(sys.modules.items()):
        if modname.startswith("decoupled_rrr") and vars(mod).get(name) is obj:
            try:
                if ("", name) in ModuleAnalyzer.for_module(modname).find_attr_docs():
                    return modname
            except Exception:  # noqa: BLE001 - a module without source
                continue
    return package


def face_groups(package: str) -> list[tuple[str, list[str]]]:
    """A face's ``__all__`` grouped by defining module, in ``__all__`` order (the API pages)."""
    groups: dict[str, list[str]] = {}
    for name in importlib.import_module(package).__all__:
        groups.setdefault(defining_module(package, name), []).append(name)
    return list(groups.items())


autosummary_context = {"faces": _faces(), "face_groups": face_groups}
numpydoc_show_class_members = False
numpydoc_xref_param_type = False

# -- the notebook and the Markdown pages ---------------------------------------------------------
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
nb_execution_mode = "force"  # every build runs the notebook: its outputs are this tree's
nb_execution_raise_on_error = True
nb_execution_timeout = 240
nb_execution_in_temp = True

# -- the example gallery -------------------------------------------------------------------------
_EXAMPLE_OUTPUT = tempfile.mkdtemp(prefix="decoupled-rrr-examples-")  # what the examples save, shown
atexit.register(shutil.rmtree, _EXAMPLE_OUTPUT, ignore_errors=True)  # from their open figures
# examples/tour.py is the source of examples/tour.ipynb (rendered as the notebook page) and
# examples/build_tour.py writes that notebook: neither is an example of its own.
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"\.py$",  # run every example
    "ignore_pattern": r"^(tour|build_tour)\.py$",
    "run_stale_examples": True,  # every build runs them: no result kept from an older tree
    "reset_argv": lambda gallery_conf, script_vars: [_EXAMPLE_OUTPUT],  # an example's OUT_DIR
    "download_all_examples": False,
    "show_memory": False,
    "write_computation_times": False,
    "abort_on_example_error": True,
    "matplotlib_animations": False,
}

# -- HTML -------------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "decoupled-rrr"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    "header_links_before_dropdown": 4,
    "show_toc_level": 2,
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False


def _stage_notebook() -> None:
    """Copy ``examples/tour.ipynb`` into the source tree (Sphinx reads only files below ``docs/``);
    the copy is rewritten only when it differs, so an unchanged notebook is not re-read."""
    src, dst = ROOT / "examples" / "tour.ipynb", DOCS / "notebooks" / "tour.ipynb"
    dst.parent.mkdir(exist_ok=True)
    if not dst.exists() or dst.read_bytes() != src.read_bytes():
        shutil.copyfile(src, dst)


_stage_notebook()


def _resolve_by_import(app, env, node, contnode):
    """Resolve a Python cross-reference the way Python resolves the name.

    ``decoupled_rrr.Plan``, or ``Plan`` seen from a module that imports it or from a module of a
    package whose face exports it (nearest package first), is the object documented where it is
    defined: a class or function by its ``__module__`` and ``__qualname__``, a constant by the
    documented module that holds the same object, an enum member by its enum. A name outside the
    package that imports (``math``, ``matplotlib.figure.Figure``) is shown unlinked, since the site
    is built offline. A name that does not import stays unresolved: a warning, an error in the
    strict build."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip(".~")
    context, cls = node.get("py:module"), node.get("py:class")
    candidates = [f"{context}.{cls}.{target}"] if context and cls else []
    parts = context.split(".") if context else []  # the module, then each package above it
    candidates += [".".join(parts[:i] + [target]) for i in range(len(parts), 0, -1)] + [target]
    domain = env.get_domain("py")
    for dotted in candidates:
        found, obj = _import_dotted(dotted)
        if not found:
            continue
        name = _documented_name(domain, dotted, obj)
        if name is None:
            if dotted.split(".")[0] != "decoupled_rrr":
                return contnode  # another library's name that exists: unlinked, offline
            continue
        for reftype in (node["reftype"], "obj"):
            ref = domain.resolve_xref(env, node["refdoc"], app.builder, reftype, name, node, contnode)
            if ref is not None:
                return ref
    return None


def _documented_name(domain, dotted: str, obj) -> str | None:
    """The name under which ``obj`` (found at ``dotted``) is documented on the site, or None."""
    objects = domain.objects
    if dotted in objects:
        return dotted
    if inspect.ismodule(obj):
        return obj.__name__ if obj.__name__ in objects else None
    if isinstance(obj, enum.Enum):  # a member: its enum's docstring describes the members
        return _documented_name(domain, dotted.rsplit(".", 1)[0], type(obj))
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if isinstance(module, str) and isinstance(qualname, str) and (inspect.isclass(obj) or callable(obj)):
        name = f"{module}.{qualname}"
        return name if name in objects else None
    last = dotted.rsplit(".", 1)[-1]  # a constant: the documented module that holds this object
    for name in objects:
        if name.endswith("." + last):
            holder, _ = name.rsplit(".", 1)
            found, value = _import_dotted(name)
            if found and value is obj and inspect.ismodule(_import_dotted(holder)[1]):
                return name
    return None


def _import_dotted(dotted: str):
    """``(True, object)`` at a dotted path (``pkg.mod.Class.attr``), or ``(False, None)``."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        except Exception:  # noqa: BLE001 - a module that fails to import is reported by autodoc
            return False, None
        for attr in parts[i:]:
            try:
                obj = getattr(obj, attr)
            except Exception:  # noqa: BLE001
                return False, None
        return True, obj
    return False, None


_LITERAL = re.compile(r"(``.+?``)")
_BAR = re.compile(r"(?<!\\)\|")


def _escape_bars(app, what, name, obj, options, lines):
    """``|tau|`` in a docstring is an absolute value, never an rst substitution (no docstring
    defines one): escape the bars outside literals, literal blocks and doctests."""
    literal_indent = None
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if literal_indent is not None:
            if stripped and indent <= literal_indent:
                literal_indent = None
            else:
                continue
        if stripped.startswith((">>>", "...", "+-", "| ")) or stripped in ("", "|"):
            continue
        lines[i] = "".join(
            part if part.startswith("``") else _BAR.sub(r"\\|", part) for part in _LITERAL.split(line)
        )
        if stripped.endswith("::") or stripped.startswith(".. math::"):
            literal_indent = indent


def setup(app):
    from pygments.lexers.special import TextLexer

    app.add_lexer("layers", TextLexer)  # docs/architecture.md's layer table, read by a test
    app.connect("missing-reference", _resolve_by_import)
    app.connect("autodoc-process-docstring", _escape_bars)
