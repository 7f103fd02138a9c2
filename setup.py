"""The C kernels (``decoupled_rrr.kernels._ckernels``), built when the package is installed.

Everything else is in ``pyproject.toml``. The C comes from ``kernels/source.py`` and is committed
(``python -m decoupled_rrr.kernels.codegen`` regenerates it), so the build needs a C compiler and
nothing else. The extension is optional: without a compiler the package installs and runs on
numpy, and says so once (``decoupled_rrr.kernels.backends``).

Flags: ``-O3``; ``-ffp-contract=off`` (no fused multiply-add: each product rounded as numpy rounds
it, on every CPU); ``-fno-math-errno`` (sqrt inlined: errno is never read, the values are the same).
Not ``-ffast-math``: the kernels test for inf and NaN and must keep IEEE semantics.
"""

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

C = "src/decoupled_rrr/kernels/c/"
UNIX_FLAGS = ["-O3", "-ffp-contract=off", "-fno-math-errno", "-std=c99"]


class BuildExt(build_ext):
    """The flags by compiler: gcc and clang take :data:`UNIX_FLAGS`; MSVC keeps IEEE by default."""

    def build_extensions(self):
        flags = (
            UNIX_FLAGS
            if self.compiler.compiler_type in ("unix", "mingw32", "cygwin")
            else ["/O2", "/fp:precise"]
        )
        for ext in self.extensions:
            ext.extra_compile_args = flags
        super().build_extensions()


setup(
    ext_modules=[
        Extension(
            "decoupled_rrr.kernels._ckernels",
            sources=[C + "_ckernels.c", C + "drr_kernels.c"],  # drr_kernels.c includes drr_generated.c
            include_dirs=[C],
            depends=[C + "drr_kernels.h", C + "drr_generated.c", C + "drr_generated.h", C + "drr_source.h"],
            optional=True,
        )
    ],
    cmdclass={"build_ext": BuildExt},
)
