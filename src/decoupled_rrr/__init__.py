"""decoupled-rrr: model, plan and simulate planar parallel robots through their Type 2 singularities:
the 3-RRR decoupled robot of the paper and any robot from a description file (:mod:`.robots`).

Layers, each importing only from its own layer or those before it (``docs/architecture.md`` has
the table, ``tests/test_architecture.py`` checks it)::

    errors, checks, kernels, paper, display, lazy, the I/O primitives (io/) -> design, trajectory
        -> geometry -> kinematics
        -> singularities -> dynamics -> robots (any robot from its file) -> planning
        -> the project's folders (formats/) -> figures -> simulation (MuJoCo), sweep (Dask)
        -> robustness -> report -> cli

The names below are imported on first use (:mod:`decoupled_rrr.lazy`): ``import decoupled_rrr``
is cheap, ``from decoupled_rrr import inverse_dynamics`` imports the dynamics.
"""

from __future__ import annotations

from .lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        ".design": "Design PAPER_DESIGN PAPER_START_POSE load_design save_design",
        ".geometry": "inverse_geometry direct_geometry",
        ".kinematics": "joint_motion kinematic_matrices platform_twist",
        ".singularities": "singularity_indicators orientation_singularities full_rotation "
        "full_rotation_region",
        ".dynamics": "inverse_dynamics torques reduced_parameters DynamicModel",
        ".robots": "Robot load_robot",
        ".errors": "InputError DesignError UnreachableError SingularityError",
        ".lazy": "__version__",
    },
)
