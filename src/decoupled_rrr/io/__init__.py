"""The I/O primitives (layer 0): atomic writes (:mod:`.atomic`), the one TOML reader
(:mod:`.toml_schema`), the one JSON writer (:mod:`.json_io`) and :mod:`.units`, the unit and name of
every column and key the toolkit writes (SI, radians).

Every reader raises :class:`~decoupled_rrr.errors.InputError` naming the field and the file; every
writer is atomic (a temporary file renamed into place), so an interrupted run never leaves a
half-written output. The project's own file and folder formats are built on these in
:mod:`decoupled_rrr.formats`.
"""
