"""Working and assembly modes: the values whose signs name a branch of the geometry.

A mode of a robot file is a sign pattern (``docs/robots.md``): +1 or -1 for sin of the relative
angle at each named revolute joint, or, in an assembly mode, for ``det_Phi_p``, det Phi_p (the
passive joints' closure Jacobian, in the file's order) over the product of its columns' norms,
which changes sign only on a Type 2 singularity.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .description import DET_PHI_P, Mode
from .tree import Tree, frames

__all__ = ["mode_signs", "mode_values"]


def mode_signs(*modes: Mode | None) -> dict:
    """The union of modes' signs, {joint name or ``det_Phi_p``: sign}."""
    out = {}
    for m in modes:
        if m is not None:
            out.update(dict(m.signs))
    return out


def mode_values(tree: Tree, q, names, closure_jacobian: Callable) -> np.ndarray:
    """(N, len(names)) at q (N, n): per name, sin of the relative angle at that revolute joint, or for
    ``det_Phi_p`` det Phi_p over the product of its columns' norms (signed; 0 on a Type 2
    singularity), Phi_q (N, m, n) from ``closure_jacobian(q)``."""
    q = np.asarray(q, dtype=float)
    f = frames(tree, q.T)
    cols = []
    for name in names:
        if name == DET_PHI_P:
            Pp = closure_jacobian(q)[:, : tree.m][:, :, tree.passive]
            norms = np.sqrt((Pp * Pp).sum(-2)).prod(-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                cols.append(np.where(norms > 0, np.linalg.det(Pp) / norms, 0.0))
        else:
            cols.append(np.broadcast_to(np.sin(tree.relative_angle(f, name)), (len(q),)))
    return np.stack(cols, axis=-1) if cols else np.zeros((len(q), 0))
