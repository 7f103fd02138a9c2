"""Per-sample model kernels: one source (:mod:`.source`), its backends (:mod:`.backends`, :mod:`.codegen`).

The kernels are the innermost loops of the model (leg IGM and rates, Eqs. 3-4 at one sample, the
alignment sines of the singularities and the leg-reach margins). :mod:`.source` is written with
named tuples and the paper's symbols; numpy runs it vectorised, plain floats run it for a single
sample, and :mod:`.codegen` writes it as C (``kernels/c/``), built with the package: the default.
"""
