"""Read a plan file of the C library (``docs/control.md``) with the library's own reader, refusing a bad one
in one line: :func:`~decoupled_rrr.simulation.plan_file.read_plan_file`.

The library's ``crossing_load`` (``controller/controller.h``) says only where it stopped (a line number);
this module reads that line again and says what is wrong there: a format version the library does not
read, a row of the wrong size (an LQR row carries 46 numbers, 139 with its Kalman filter, the other
kinds' 19), a file that ends
before its rows do.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from ..errors import InputError
from .c_controller import FORMAT_VERSION, KALMAN_ROW, LQR_ROW, ROW, ControllerParams, library

__all__ = ["read_plan_file"]

_KINDS = ("feedforward", "joint_pd", "computed_torque", "lqr", "lqr_kalman")
_LINE = 4096  # crossing_load's line buffer (controller.c)
_WIDTH = {"lqr": LQR_ROW, "lqr_kalman": KALMAN_ROW}


def read_plan_file(path, *, lib: ctypes.CDLL | None = None) -> tuple[ControllerParams, np.ndarray]:
    """The parameters and the table (K, 19), or (K, 46) for the LQR, of the plan file at ``path``, read
    by ``crossing_load`` of ``lib`` (default: :func:`~decoupled_rrr.simulation.c_controller.library`).

    Raises
    ------
    InputError
        One line naming the file, the line and what is wrong there.
    """
    lib = lib or library()
    if lib is None:
        raise RuntimeError("the C controller library is not available (see the warning)")
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such plan file")
    text = path.read_text().splitlines()
    capacity = len(text) * KALMAN_ROW // ROW + 1  # rows of ROW doubles: every line fits as the widest row
    buf = np.zeros(capacity * ROW)
    params, rows, line = ControllerParams(), ctypes.c_size_t(), ctypes.c_int()
    code = lib.crossing_load(
        str(path).encode(),
        ctypes.byref(params),
        buf.ctypes.data,
        capacity,
        ctypes.byref(rows),
        ctypes.byref(line),
    )
    if code != 0:
        raise InputError(f"{path}: {_why(text, line.value, code)}")
    width = _WIDTH.get(_KINDS[params.kind], ROW)
    return params, buf[: rows.value * width].reshape(rows.value, width).copy()


def _why(text: list[str], line: int, code: int) -> str:
    """What is wrong at ``line`` (1-based) of the file's ``text``, where ``crossing_load`` stopped."""
    if 0 < line <= len(text) and len(text[line - 1]) >= _LINE:
        return f"line {line} has {len(text[line - 1])} characters, more than the reader's {_LINE - 1}"
    content = [(i + 1, t.split()) for i, t in enumerate(text) if t.strip() and not t.lstrip().startswith("#")]
    if not content or content[0][1][:1] != ["crossing-plan"] or content[0][0] == line:
        head = " ".join(content[0][1]) if content else "nothing"
        return (
            f"line {content[0][0] if content else 1}: {head!r} is not a plan file's first line "
            f"(crossing-plan 2 or {FORMAT_VERSION}: this library reads those formats)"
        )
    keys = {words[0]: (n, words) for n, words in content}
    kind = keys.get("kind", (0, ["kind", "?"]))[1][1:2] or ["?"]
    if kind[0] in _WIDTH and content[0][1][1:] == ["2"]:
        return f"line {content[0][0]}: format 2 has no {kind[0]} kind (line {keys['kind'][0]}; format 3 has)"
    width = _WIDTH.get(kind[0], ROW)
    if "rows" in keys:
        start = keys["rows"][0]
        body = [(n, words) for n, words in content if n > start]
        try:
            claimed = int(float(keys["rows"][1][1]))
        except (IndexError, ValueError):
            claimed = -1
        if code == -22:
            return f"line {start}: {claimed} rows are more than the reader's buffer holds"
        if 0 <= claimed != len(body):
            return f"line {start}: the file says {claimed} rows, it has {len(body)}"
        for i, (n, words) in enumerate(body):
            if n == line:
                return f"line {n}: row {i} has {len(words)} numbers, a row of kind {kind[0]} has {width}"
    if kind[0] not in _KINDS:
        return f"line {keys['kind'][0]}: kind {kind[0]!r} is not one of {list(_KINDS)}"
    return f"line {line}: {text[line - 1].strip()[:60]!r} is not what the format has there (docs/control.md)"
