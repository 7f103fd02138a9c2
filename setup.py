"""The C kernels (``decoupled_rrr.kernels._ckernels``) and the crossing controller's C library
(``decoupled_rrr.simulation._crossing``), built when the package is installed.

Everything else is in ``pyproject.toml``. The C comes from ``kernels/source.py`` and is committed
(``python -m decoupled_rrr.kernels.codegen`` regenerates it), so the build needs a C compiler and
nothing else. The extension is optional: without a compiler the package installs and runs on
numpy, and says so once (``decoupled_rrr.kernels.backends``).

Flags: ``-O3``; ``-ffp-contract=off`` (no fused multiply-add: each product rounded as numpy rounds
it, on every CPU); ``-fno-math-errno`` (sqrt inlined: errno is never read, the values are the same).
The kernels' C (``kernels/c/drr_*``) is C99 with libm only, for any C program to build on.
Not ``-ffast-math``: the kernels test for inf and NaN and must keep IEEE semantics.

``_crossing`` is ``controller/controller.c`` (which includes ``model.c`` and the kernels' C) as a shared
object for ctypes (``simulation/c_controller.py``); ``controller/pymodule.c`` adds an empty module's
``PyInit__crossing`` so that importing it (``pkgutil`` walks the package) works too. ``-Bsymbolic`` (its
calls to its own kernels stay its own), as ``controller/Makefile``, which also checks that the library is
C99 (``-std=c99 -pedantic``; here the compiler's standard, for Python.h, and ``-ffp-contract=off`` keeps
its GNU mode from fusing). Optional too: without a compiler the simulator runs the Python controller.
"""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

C = "src/decoupled_rrr/kernels/c/"
CONTROLLER = "controller/"
CONTROLLER_API = [  # controller.h's functions: MSVC exports only these (/EXPORT); gcc and clang export all
    "crossing_init",
    "crossing_step",
    "crossing_angle_from_counts",
    "crossing_model",
    "crossing_sizeof",
    "crossing_load",
]
UNIX_FLAGS = [
    "-O3",
    "-ffp-contract=off",
    "-fno-math-errno",
]  # the compiler's C standard: Python.h may need C11


class BuildExt(build_ext):
    """The flags by compiler: gcc and clang take :data:`UNIX_FLAGS`; MSVC keeps IEEE by default."""

    def build_extensions(self):
        unix = self.compiler.compiler_type in ("unix", "mingw32", "cygwin")
        flags = UNIX_FLAGS if unix else ["/O2", "/fp:precise"]
        for ext in self.extensions:
            ext.extra_compile_args = list(flags)
            if ext.name.endswith("._crossing") and unix:
                ext.extra_link_args = ["-Wl,-Bsymbolic"]
        super().build_extensions()


setup(
    ext_modules=[
        Extension(
            "decoupled_rrr.kernels._ckernels",
            sources=[C + "_ckernels.c", C + "drr_kernels.c"],  # drr_kernels.c includes drr_generated.c
            include_dirs=[C],
            depends=[C + "drr_kernels.h", C + "drr_generated.c", C + "drr_generated.h", C + "drr_source.h"],
            optional=True,
        ),
        Extension(
            "decoupled_rrr.simulation._crossing",
            # controller.c includes model.c and the kernels' drr_kernels.c
            sources=[CONTROLLER + "controller.c", CONTROLLER + "pymodule.c"],
            include_dirs=[CONTROLLER, C],
            depends=[
                CONTROLLER + "controller.h",
                CONTROLLER + "model.c",
                C + "drr_kernels.c",
                C + "drr_generated.c",
                C + "drr_source.h",
            ],
            libraries=["m"],
            export_symbols=CONTROLLER_API,
            optional=True,
        ),
    ],
    cmdclass={"build_ext": BuildExt},
)
