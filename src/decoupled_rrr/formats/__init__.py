"""The project's file and folder formats (layer 7), on the primitives of :mod:`decoupled_rrr.io`:
trajectory and torques CSVs (:mod:`.trajectory_csv`), ``simulation.csv`` (:mod:`.simulation_csv`),
plan and simulation folders (:mod:`decoupled_rrr.formats.plans`).

Every reader raises :class:`~decoupled_rrr.errors.InputError` naming the field and the file; every
writer is atomic, so an interrupted run never leaves a half-written output.
"""
