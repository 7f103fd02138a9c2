# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A tour of `decoupled_rrr`: the paper's robot, a robot of your own, a plan, a simulation
#
# The 3-RRR decoupled robot of Briot, Arakelian, Chablat and Wenger (RoMAnSy 2012) turns its platform
# C B₃ a full turn about C, through two *orientation singularities*, where A₃, C and B₃ are aligned
# and leg 3 cannot turn the platform. This notebook is built from `examples/tour.py` (a jupytext
# percent script; `python examples/build_tour.py` rebuilds `tour.ipynb`) and the test suite runs it.
# Figures are drawn without pyplot and shown as images.

# %%
import io

import numpy as np
from IPython.display import Image, display

from decoupled_rrr import PAPER_DESIGN, PAPER_START_POSE, full_rotation, orientation_singularities
from decoupled_rrr.figures import plots
from decoupled_rrr.planning import Method, plan_paper, plan_turn


def show(fig):
    """Show a matplotlib Figure inline (PNG at twice screen resolution)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=144)
    display(Image(data=buf.getvalue(), width=int(fig.get_size_inches()[0] * 72)))


# %% [markdown]
# ## 1. The paper's robot
#
# C stays at (−0.1, 0.45) m while φ goes from 90° to 450°. The singular angles are the model's:

# %%
C = PAPER_START_POSE[:2]
s = orientation_singularities(PAPER_DESIGN, C)
print("singular platform angles phi (deg):", np.round(np.degrees(s.phi), 2))
print(
    "actuator 3 there, q13 (deg):       ",
    np.round(np.degrees(s.q13), 2),
    "=",
    np.round(np.mod(np.degrees(s.q13), 360), 1),
    "mod 360 (the paper's printed 269, 328)",
)
show(
    plots.robot_figure(
        PAPER_DESIGN, [*C, s.phi[0]], title="the paper's robot at its first singularity", singular=True
    )
)

# %% [markdown]
# ## 2. A plan through the singularities
#
# Case 2 (Eq. 9) meets the crossing condition at both singular instants: its torques stay finite.
# The optimised plan also chooses the crossing instants and speeds.

# %%
case2 = plan_paper(method=Method.CROSSING)
optimal = plan_paper(method=Method.OPTIMAL)
print(case2)  # a plan's repr: method, duration, samples, crossings, peak |tau| (a table in a notebook)
print(optimal)
print(plan_paper(method=Method.POLYNOMIAL))  # Case 1: unbounded, |tau_i| ~ c/|t - t_s| at each crossing
show(plots.torque_figure(case2, title="Case 2: torques through both singularities"))

# %% [markdown]
# ## 3. A design of your own
#
# Move actuator 3's base up and shorten the platform; check that the platform can still turn fully
# at C, then plan a turn for it.

# %%
mine = PAPER_DESIGN.replace(yO3=0.62, R=0.09)
fr = full_rotation(mine, C)
print("full turn possible:", fr.possible, "| margin (m):", round(fr.margin, 4))
print("its singular angles (deg):", np.round(np.degrees(orientation_singularities(mine, C).phi), 2))
plan = plan_turn(mine, C, method=Method.CROSSING, samples=601)
print(
    "crossings at t =",
    np.round(plan.singular_times, 3),
    "s; peak |tau_i| =",
    np.round(plan.peak_tau, 2),
    "N m",
)
show(plots.phi_figure(plan, title="my design: platform angle"))

# %% [markdown]
# ## 4. A simulation in MuJoCo
#
# The planned torques alone (feedforward) drive a MuJoCo model of the robot: does it cross as planned?

# %%
try:
    from decoupled_rrr import simulation

    simulation.import_mujoco()
except ImportError as exc:
    print("MuJoCo is not installed:", exc)
    result = None
else:
    from decoupled_rrr.figures import tracking

    result = simulation.simulate(case2)  # a Plan carries its design, trajectory, torques and joint reference
    print("crossings made:", result.tracked, "|", result.outcome)
    show(tracking.simulation_phi_figure([("Case 2, feedforward", case2, result)]))
