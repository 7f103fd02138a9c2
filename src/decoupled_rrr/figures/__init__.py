"""Figures (matplotlib): the robot drawn, the paper's plots, the animation, the simulated runs.

``drawing`` (the robot, its labels, the full-rotation region), ``plots`` (Figs. 2-3, the optimised
plan, the robot at a pose), ``tracking`` (MuJoCo runs against their plans), ``animation`` (GIF/MP4
for slides), ``labels`` (text boxes from the renderer, a label placer that avoids overprinting) and
``svg`` (a matplotlib SVG made fit for an HTML page, with hover values).

Each figure function returns a matplotlib ``Figure`` whose lines and texts carry gids, so tests
check the data drawn. matplotlib is the ``plot`` extra; nothing below this package imports it.
"""
