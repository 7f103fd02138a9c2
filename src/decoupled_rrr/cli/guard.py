"""How a command runs for a user: missing extras named first, every error one line, warnings one line each.

:func:`run_command` is the one place where the command line meets an exception:

* a missing optional dependency (:data:`NEEDS`) is found before the command does any work and
  named with the extra that installs it (``pip install 'decoupled-rrr[sim]'``);
* bad input or output (:class:`~decoupled_rrr.errors.InputError`, ``OSError`` on a path, a file
  that is not UTF-8, a value too large to compute with, memory exhausted) is one line,
  ``decoupled-rrr CMD: error: ...``, and exit code 2;
* any other exception is a bug: one line naming it, exit code 1;
* ``KeyboardInterrupt`` exits with 130; SIGTERM (``kill``, ``timeout``) ends the command the same way
  and exits with 143 (128 + 15): while a command runs, SIGTERM raises :class:`Terminated`, a
  ``KeyboardInterrupt``, so that every cleanup that serves Ctrl-C serves it too (the local workers
  terminated, the atomic writers' partial files removed); a second SIGTERM ends the process at once;
* Python warnings are collected and printed after the command, one line each,
  ``decoupled-rrr CMD: warning: ...`` (the same message once); after an error only the error line
  is printed. numpy's floating-point ``RuntimeWarning``\\s are internal and shown only with ``--debug``.

With ``--debug`` tracebacks and warnings are shown as Python prints them.
"""

from __future__ import annotations

import contextlib
import importlib.util
import re
import signal
import sys
import threading
import traceback
import warnings

from ..errors import InputError

__all__ = [
    "NEEDS",
    "missing_extra",
    "error_line",
    "run_command",
    "Terminated",
    "INTERRUPTED_EXIT",
    "TERMINATED_EXIT",
]

INTERRUPTED_EXIT = 128 + signal.SIGINT
"""Exit code of a command ended by Ctrl-C (130), as a shell reports a process killed by SIGINT."""

TERMINATED_EXIT = 128 + signal.SIGTERM
"""Exit code of a command ended by SIGTERM (143), as a shell reports a process killed by it."""


class Terminated(KeyboardInterrupt):
    """SIGTERM received while a command runs: an interrupt, so that every ``except KeyboardInterrupt``
    and ``finally`` on the way out does for it what it does for Ctrl-C."""


_received = {"sigterm": False}


def _raise_terminated(signum, frame):
    _received["sigterm"] = True
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process at once
    raise Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM raises :class:`Terminated` in the main thread meanwhile (signals reach only it)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received["sigterm"] = False
    old = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


_SIM, _PLOT, _SWEEP = "sim", "plot", "sweep"
NEEDS = {
    "export-mjcf": (("mujoco", _SIM),),
    "simulate": (("mujoco", _SIM), ("tqdm", _SIM)),
    "show": (("matplotlib", _PLOT),),
    "reproduce": (("matplotlib", _PLOT), ("PIL", _PLOT), ("jinja2", _PLOT)),
    "sweep": (
        ("dask", _SWEEP),
        ("pyarrow", _SWEEP),
        ("pandas", _SWEEP),
        ("tqdm", _SWEEP),
        ("matplotlib", _PLOT),
    ),
    "robustness": (
        ("mujoco", _SIM),
        ("dask", _SWEEP),
        ("pyarrow", _SWEEP),
        ("pandas", _SWEEP),
        ("tqdm", _SWEEP),
        ("matplotlib", _PLOT),
    ),
}
"""The optional modules each command needs, with the extra of ``pyproject.toml`` that installs each."""

_EXTRA_OF = {m: e for needs in NEEDS.values() for m, e in needs} | {
    "distributed": _SWEEP,
    "casadi": "optimal",
}


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a parent package missing, or a module set to None
        return False


def missing_extra(command: str) -> str | None:
    """The error line's text if ``command`` needs an optional module that is not installed, else None."""
    missing = [(m, e) for m, e in NEEDS.get(command, ()) if not _installed(m)]
    if not missing:
        return None
    extras = sorted({e for _, e in missing})
    return (
        f"this command needs {', '.join(m for m, _ in missing)}, not installed: "
        f"pip install 'decoupled-rrr[{','.join(extras)}]'"
    )


_NUMPY_SCALAR = re.compile(r"\bnp\.(?:float|int|uint|bool|complex)\w*\(([^()]*)\)")


def _one_line(text: object) -> str:
    """A message as one line, numpy scalars written as plain numbers (``np.float64(1.0)`` -> ``1.0``)."""
    return " ".join(_NUMPY_SCALAR.sub(r"\1", str(text)).split())


def error_line(exc: BaseException) -> tuple[int, str]:
    """The exit code and the one-line message of an exception that ends a command."""
    if isinstance(exc, InputError):
        return 2, _one_line(exc)
    if isinstance(exc, UnicodeError):
        return 2, _one_line(f"a file is not UTF-8 text: {exc}")
    if isinstance(exc, ImportError):
        name = getattr(exc, "name", None) or ""
        extra = _EXTRA_OF.get(name.split(".")[0])
        hint = f": pip install 'decoupled-rrr[{extra}]'" if extra else ""
        return 2, _one_line(f"a dependency is missing or broken ({exc}){hint}")
    if isinstance(exc, OSError):
        where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        what = exc.strerror or type(exc).__name__
        return 2, _one_line(f"{where}: {what}" if where else f"{what}: {exc}")
    if isinstance(exc, ValueError) and "null byte" in str(exc):  # os functions on a path with NUL in it
        return 2, "a path contains a NUL character"
    if isinstance(exc, OverflowError):
        return 2, _one_line(
            f"a value is too large to compute with ({exc}); use input values of ordinary magnitudes"
        )
    if isinstance(exc, MemoryError):
        return 2, (
            "out of memory: the input asks for more than this machine has; use fewer samples, a coarser "
            "resolution or a larger time step"
        )
    return 1, _one_line(
        f"internal error {type(exc).__name__}: {exc} (a bug: please report it with the output of --debug)"
    )


def _is_numpy_float_warning(w) -> bool:
    return issubclass(w.category, RuntimeWarning) and "encountered in" in str(w.message)


def _interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The interrupt (Ctrl-C or SIGTERM) that ``exc`` was raised while handling, if any."""
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def _interrupted(prefix: str, exc: KeyboardInterrupt) -> int:
    """The line and the exit code of a command ended by Ctrl-C (130) or SIGTERM (143)."""
    if isinstance(exc, Terminated):
        print(f"{prefix}: terminated (SIGTERM)", file=sys.stderr)
        return TERMINATED_EXIT
    print(f"{prefix}: interrupted", file=sys.stderr)
    return INTERRUPTED_EXIT


def run_command(command: str, func, args, *, debug: bool = False) -> int:
    """Run ``func(args)`` as the command ``command`` (see the module docstring); returns the exit code."""
    prefix = f"decoupled-rrr {command}"
    missing = missing_extra(command)
    if missing:
        print(f"{prefix}: error: {missing}", file=sys.stderr)
        return 2
    if debug:
        try:
            with _sigterm_as_interrupt():
                return int(func(args) or 0)
        except Terminated:  # the traceback as Python prints it, the exit code of a SIGTERM
            traceback.print_exc()
            return TERMINATED_EXIT
    with warnings.catch_warnings(record=True) as caught:  # the filters in force decide what is recorded
        try:
            with _sigterm_as_interrupt():
                code = int(func(args) or 0)
        except KeyboardInterrupt as exc:
            return _interrupted(prefix, exc)
        except Exception as exc:  # noqa: BLE001 - the one place that turns exceptions into lines
            # the error an interrupt became: numpy turns an interrupted import into an ImportError, and
            # C code that calls back into Python (matplotlib's) may replace it by its own error
            cause = Terminated() if _received["sigterm"] else _interrupt_in(exc)
            if cause is not None:
                return _interrupted(prefix, cause)
            code, line = error_line(exc)
            print(f"{prefix}: error: {line}", file=sys.stderr)
            return code
    seen = set()
    for w in caught:
        text = _one_line(w.message)
        if text in seen or _is_numpy_float_warning(w):
            continue
        seen.add(text)
        print(f"{prefix}: warning: {text}", file=sys.stderr)
    return code
