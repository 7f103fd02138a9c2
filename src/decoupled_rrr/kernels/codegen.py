"""C from the one kernel source: :mod:`.source` traced by CasADi and emitted by its code generator.

:mod:`.source` is executed once more with ``xp`` bound to CasADi's SX scalar functions,
so that :func:`~.source.model` and :func:`~.source.torques_only` of symbolic constants (the flat
array of :func:`~.source.constants_from`, :data:`~.source.N_CONSTANTS` long) and a symbolic sample
(x, y, phi, xd, yd, phid, xdd, ydd, phidd) build expression graphs; ``casadi.CodeGenerator`` writes
them as straight-line C (no allocation, no branch but the comparisons of ``regular``, only libm).

CasADi's on-the-fly simplifications (``x - x -> 0``, ``0 * x -> 0``, ``x / x -> 1``) are switched
off while tracing: they are not IEEE (inf and NaN), and the C must compute what numpy computes,
operation for operation. ``numpy.maximum`` and ``minimum`` propagate NaN where C's ``fmax`` does
not, so the trace's ``xp`` spells them with comparisons.

The C is committed in :data:`GENERATED` (``kernels/c/``), like Cython's C in an sdist: the build
needs a C compiler, not CasADi. ``tests/test_ckernels.py`` regenerates it and compares byte for byte.
Regenerate after editing :mod:`.source`::

    python -m decoupled_rrr.kernels.codegen

Files written (all in ``kernels/c/``):

* ``drr_generated.c``, ``drr_generated.h``: CasADi's output, the functions ``drr_model``
  (``k[26], s[9] -> out[42]``, the :data:`~.source.Output` fields in order) and ``drr_torques_only``
  (``k[26], s[9] -> (tau1, tau2, tau3, regular)``) and ``drr_orientation_sine`` (``k[26], x[3] ->
  sine``, NaN where leg 1 or 3 does not reach) in CasADi's calling convention;
* ``drr_source.h``: the source's constants as C macros (sizes, ``BIG``, ``INPUT_LIMIT``, the index
  of every output field, ``DRR_OUT_TAU1`` ...), for the hand-written drivers (``drr_kernels.c``) and
  for any C program that calls the kernels (the controller library).
"""

from __future__ import annotations

import sys
import types
from pathlib import Path

from . import source

__all__ = ["GENERATED", "traced_functions", "generate", "main"]

GENERATED = Path(__file__).with_name("c")
"""The folder of the C kernels: generated files and the hand-written drivers beside them."""

PREFIX = "drr_"
"""Prefix of every C name (``drr_model``, ``DRR_N_OUT``)."""

CASADI_VERSION = "3.8.2"
"""The CasADi release the committed C comes from (pinned in ``pyproject.toml``'s ``optimal`` extra):
another release may write the same expressions differently, so the byte-for-byte test needs this one."""


def _casadi_xp(ca) -> types.ModuleType:
    """The ``xp`` of the trace: source's element-wise names on CasADi SX scalars."""

    def maximum(a, b):  # numpy.maximum: NaN if either is NaN
        return ca.if_else(ca.logic_or(a > b, a != a), a, b)

    def minimum(a, b):
        return ca.if_else(ca.logic_or(a < b, a != a), a, b)

    mod = types.ModuleType("decoupled_rrr.kernels._casadi_xp")
    mod.__dict__.update(
        sin=ca.sin,
        cos=ca.cos,
        sqrt=ca.sqrt,
        atan2=ca.atan2,
        maximum=maximum,
        minimum=minimum,
        nan=float("nan"),
    )
    return mod


def traced_functions():
    """``(model, torques_only, orientation_sine)`` as ``casadi.Function`` objects of (k, s) (the last of
    (k, x), a pose): :mod:`.source` run once more on SX scalars, CasADi's simplifications off (module
    docstring)."""
    import casadi as ca

    # SX has no ``&``, which the source's ``regular = (...) & (...)`` uses: the logical and, for the trace
    setattr(ca.SX, "__and__", lambda a, b: ca.logic_and(a, b))  # noqa: B010  (mypy: SX is typed without it)
    was = ca.GlobalOptions.getSimplificationOnTheFly()
    ca.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        path = Path(source.__file__)
        mod = types.ModuleType("decoupled_rrr.kernels._casadi_source")
        mod.__file__ = str(path)
        exec(compile(path.read_text(encoding="utf-8"), str(path), "exec"), mod.__dict__)
        mod.__dict__["xp"] = _casadi_xp(ca)
        k_sym = ca.SX.sym("k", source.N_CONSTANTS)
        s_sym = ca.SX.sym("s", 9)
        k = mod.constants_from([k_sym[i] for i in range(source.N_CONSTANTS)])
        s = [s_sym[i] for i in range(9)]
        pose = ca.SX.sym("x", 3)
        sine = mod.orientation_sine(k, pose[0], pose[1], pose[2])
        out = mod.model(k, *s)
        tau = mod.torques_only(k, *s)
        model = ca.Function(PREFIX + "model", [k_sym, s_sym], [ca.vertcat(*out)], ["k", "s"], ["out"])
        orientation = ca.Function(PREFIX + "orientation_sine", [k_sym, pose], [sine], ["k", "x"], ["sine"])
        torques = ca.Function(
            PREFIX + "torques_only", [k_sym, s_sym], [ca.vertcat(*tau[:3], 1.0 * tau[3])], ["k", "s"], ["out"]
        )
    finally:
        ca.GlobalOptions.setSimplificationOnTheFly(was)
        delattr(ca.SX, "__and__")
    return model, torques, orientation


def _source_header() -> str:
    """``drr_source.h``: the source's sizes, limits and output indices as C macros."""
    P = PREFIX.upper()
    lines = [
        "/* Generated by python -m decoupled_rrr.kernels.codegen from kernels/source.py: do not edit. */",
        f"#ifndef {P}SOURCE_H",
        f"#define {P}SOURCE_H",
        "",
        f"#define {P}N_CONSTANTS {source.N_CONSTANTS} /* length of k: constants_from(a) */",
        f"#define {P}N_SAMPLE 9 /* length of s: x, y, phi, xd, yd, phid, xdd, ydd, phidd */",
        f"#define {P}N_OUT {source.N_OUT} /* length of drr_model's out: the fields of Output */",
        f"#define {P}N_TORQUES_ONLY 4 /* drr_torques_only's out: tau1, tau2, tau3, regular */",
        f"#define {P}BIG {source.BIG!r} /* |v| <= BIG is false for inf and NaN */",
        f"#define {P}INPUT_LIMIT {source.INPUT_LIMIT!r} /* largest |input| of a regular sample */",
        f"#define {P}NEAR_SINGULAR_SINE {source.NEAR_SINGULAR_SINE!r}",
        "",
        "/* index of each field of Output in drr_model's out */",
    ]
    lines += [f"#define {P}OUT_{name.upper()} {i}" for i, name in enumerate(source.Output._fields)]
    lines += ["", "/* index of each field of Constants in k (a triple takes three) */"]
    i = 0
    for name, value in zip(source.Constants._fields, source.constants_from(list(range(26))), strict=True):
        lines.append(f"#define {P}K_{name.upper()} {i}")
        i += len(value) if isinstance(value, tuple) else 1
    assert i == source.N_CONSTANTS
    lines += ["", f"#endif /* {P}SOURCE_H */", ""]
    return "\n".join(lines)


def generate() -> dict[str, str]:
    """The generated files' text by name (``drr_generated.c``, ``drr_generated.h``, ``drr_source.h``)."""
    import tempfile

    import casadi as ca

    functions = traced_functions()
    name = PREFIX + "generated"
    cg = ca.CodeGenerator(name + ".c", {"with_header": True, "verbose": False})
    for f in functions:
        cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        files = {p.name: p.read_text(encoding="utf-8") for p in Path(tmp).iterdir()}
    files[PREFIX + "source.h"] = _source_header()
    return files


def main(argv: list[str] | None = None) -> int:
    """Write the generated files into :data:`GENERATED` (or the folder given as the one argument)."""
    args = sys.argv[1:] if argv is None else argv
    folder = Path(args[0]) if args else GENERATED
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in sorted(generate().items()):
        (folder / name).write_text(text, encoding="utf-8")
        print(folder / name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
