"""Figures (matplotlib): the robot drawn, the paper's plots, the animation, the simulated runs.

``drawing`` (the robot and its labels), ``rotation_region`` (the full-rotation region), ``plots``
(Figs. 2-3, the optimised plan, the robot at a pose), ``style`` (the shared colours and rc style,
the torque axis, the gid lookups), ``tracking`` (MuJoCo runs against their plans), ``animation``
(GIF/MP4 for slides), ``workspace`` (C's regions with and without crossing the five-bar's
singularity), ``static_torque`` (where a 2-DOF robot from its file holds itself under gravity,
with its Type 2 curve), ``labels`` (text boxes from the renderer, a label placer that avoids overprinting)
and ``svg`` (a matplotlib SVG made fit for an HTML page, with hover values).

Each figure function returns a matplotlib ``Figure`` whose lines and texts carry gids, so tests
check the data drawn. matplotlib is the ``plot`` extra; nothing below this package imports it.
"""
