"""Inverse dynamic model (Eqs. 1-4) and the singularity-crossing condition (Eqs. 5-6).

* :mod:`.parameters`: Eqs. (1)-(2), point masses, reduced parameters, kinetic energy and its rate;
* :mod:`.inverse`: Eqs. (3)-(4), ``inverse_dynamics`` for all three actuators;
* :mod:`.crossing`: Eqs. (5)-(6), the crossing residual, the crossing acceleration and the finite
  limit of the torques at a singular instant;
* :mod:`.torque_only`: the torque-only compiled path, ``torques(design, x, xd, xdd, xddd=None, out=None)``
  and ``DynamicModel`` (one sample).


Kinetic energy (Eq. 2, with I_ji about the link's centre of mass and I_p about C)::

    2T = sum_i [ J_i qd_i^2 + 2 K_i qd_i (v_C . n_i) ] + m_rp |v_C|^2 + I_rp phid^2
         + 2 I_r3 qd_3 phid cos(q_3 - phi) + 2 I_r4 phid (v_C . e_perp)

with n_i = (-sin q_1i, cos q_1i), e_perp = (-sin phi, cos phi) and the reduced parameters of
:func:`reduced_parameters` (the paper's I_r1i = J_i, I_r2i = K_i). Gravity is along z0 and does
no work. Lagrange's equations with multipliers give (Eq. 3, 4)::

    tau = w_b - B^T lam,   A^T lam = w_p,
    w_b = d/dt dT/dqd - dT/dq,   w_p = d/dt dT/dt - dT/dx,

which in closed form are::

    w_b,i = J_i qdd_i + K_i (a_C . n_i)     [+ I_r3 (phidd cos d + phid^2 sin d) for i = 3]
    w_p,1 = m_rp xdd - sum_i K_i (qdd_i sin q_i + qd_i^2 cos q_i) - I_r4 (phidd sin phi + phid^2 cos phi)
    w_p,2 = m_rp ydd + sum_i K_i (qdd_i cos q_i - qd_i^2 sin q_i) + I_r4 (phidd cos phi - phid^2 sin phi)
    w_p,3 = I_rp phidd + I_r3 (qdd_3 cos d - qd_3^2 sin d) + I_r4 (a_C . e_perp)          (Eq. 6)

with d = q_13 - phi. At the orientation singularity A's entry a33 = R cross(e, u3) vanishes and
t_s = [0, 0, 1] (Eq. 5): lam_3 = w_p,3 / a33 stays finite only if w_p,3 = 0 there; its value is
then the limit (d w_p,3/dt) / (d a33/dt), which needs the platform jerk. At the five-bar's Type 2
singularity (det5 = cross(u1, u2) = 0) t_s = (n, -u3.n / a33) with n the unit normal to u1;
:mod:`.crossing` treats both kinds and the higher-order cases with truncated series in time.

Arrays carry a leading sample axis, ``(N, 3)``; one sample is the same call on ``(3,)``.
"""

from __future__ import annotations

from ..lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__,
    {
        ".parameters": "ReducedParameters reduced_parameters point_masses kinetic_energy kinetic_energy_rate",
        ".inverse": "InverseDynamics inverse_dynamics",
        ".torque_only": "torques DynamicModel",
        ".crossing": (
            "crossing_residual crossing_acceleration singular_lam3 Type2Kind kernel_vector type2_kind"
            " type2_residual type2_acceleration type2_derivatives singular_limit"
        ),
        "..singularities": "SINGULAR_SINE",
    },
)
