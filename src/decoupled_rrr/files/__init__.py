"""File formats and safe output: atomic writes, the TOML schema reader, JSON, trajectory CSVs, plan folders,
and :mod:`.units`, the unit and name of every column and key they write (SI, radians).

Every reader raises :class:`~decoupled_rrr.errors.InputError` naming the field and the file; every
writer is atomic (a temporary file renamed into place), so an interrupted run never leaves a
half-written output.
"""
