"""decoupled-rrr: model, plan and simulate the 3-RRR decoupled planar robot through its singularities.

Layers, each importing only those above it::

    design -> geometry -> kinematics -> singularities -> dynamics -> planning
           -> simulation (MuJoCo) -> plotting / report / cli;   sweep (Dask) beside planning
"""

import importlib.metadata

from .design import PAPER_DESIGN, PAPER_START_POSE, Design, load_design, save_design
from .dynamics import DynamicModel, inverse_dynamics, reduced_parameters, torques
from .errors import DesignError, InputError, SingularityError, UnreachableError
from .geometry import direct_geometry, inverse_geometry
from .kinematics import joint_motion, kinematic_matrices, platform_twist
from .singularities import full_rotation, full_rotation_region, orientation_singularities, singularity_indicators

__version__ = importlib.metadata.version("decoupled-rrr")

__all__ = [
    "Design", "PAPER_DESIGN", "PAPER_START_POSE", "load_design", "save_design",
    "inverse_geometry", "direct_geometry", "joint_motion", "kinematic_matrices", "platform_twist",
    "singularity_indicators", "orientation_singularities", "full_rotation", "full_rotation_region",
    "inverse_dynamics", "torques", "reduced_parameters", "DynamicModel",
    "InputError", "DesignError", "UnreachableError", "SingularityError",
]
