"""Any planar parallel robot from a description file: the file, its general model, fast paths.

Where things are:

* :mod:`.robot_file`: the robot file (``docs/robots.md``) read and written; :mod:`.description`: the frozen
  :class:`~.description.RobotDescription` it is read into, with its checks;
* :mod:`.tree`: the spanning tree's planar kinematics (body poses, closures Phi(q), task f(q) and
  their derivatives), batch over samples;
* :mod:`.assembly`: the inverse and direct geometry (closed-form RR and PR dyads, Newton where
  there is none), working and assembly modes;
* :mod:`decoupled_rrr.robots.model`: the general model of any such robot (geometry, kinematics, singularities,
  inverse dynamics, the crossing residual); :mod:`.limits`: the finite limit at a Type 2 crossing
  instant (truncated Taylor series in time); :mod:`.linalg`: batched LU over samples;
* :mod:`.paper`: the paper's robot as a description (``robot_from_design``) and its hand-derived
  kernels plugged in as the fast path;
* :mod:`.robot`: :class:`~.robot.Robot` (``load_robot(path)``): the same methods for every robot.
"""

from __future__ import annotations

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        ".description": "RobotDescription RobotFileError",
        ".robot_file": "read_description parse_description description_to_toml",
        ".paper": "robot_from_design",
        ".robot": "Robot load_robot",
    },
)
