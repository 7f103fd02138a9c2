"""Figures (matplotlib): the robot drawn, the paper's plots, the animation, the sweep's plots.

Each figure function returns a matplotlib ``Figure`` whose lines carry gids, so tests check the
data drawn. matplotlib is the ``plot`` extra; nothing below this package imports it.
"""
