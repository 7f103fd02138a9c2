"""Export a plan as the crossing controller's plan file (``docs/control.md``, "The C library").

    python controller/export_plan.py --plan DIR --output FILE [--spec study.toml] [--controller NAME]
    python controller/export_plan.py --case2 --output FILE       (the paper's Case 2, for ``make run-bench``)
    python controller/export_plan.py --case2 --kind lqr --output FILE   (its LQR, ``make run-bench-lqr``)

DIR is a plan folder (``decoupled-rrr plan``); the controller is the computed-torque controller with
its default gains and the conditions the defaults of :class:`Conditions` unless a robustness study's
spec gives them (its ``[conditions]`` table and the controller named NAME); ``--kind`` picks another
kind with its defaults (``lqr``: each row then carries the LQR's gain and damped inverse). The same as
``decoupled-rrr export-controller`` (which this script adds ``--case2`` to, for ``make -C controller
run-bench``); the work is :func:`decoupled_rrr.simulation.c_controller.export_plan`.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    from decoupled_rrr.design import PAPER_DESIGN
    from decoupled_rrr.errors import InputError
    from decoupled_rrr.simulation.c_controller import export_plan
    from decoupled_rrr.simulation.conditions import Conditions, ControllerKind, ControllerSpec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--plan", help="a plan folder written by `decoupled-rrr plan`")
    src.add_argument("--case2", action="store_true", help="the paper's Case 2 (plan_paper, crossing method)")
    ap.add_argument("--output", required=True, help="the plan file to write")
    ap.add_argument("--spec", help="a robustness study's TOML: its conditions and controllers")
    ap.add_argument("--controller", default="computed_torque", help="the spec's controller to export")
    ap.add_argument(
        "--kind", default="computed_torque", choices=[k.value for k in ControllerKind], help="without --spec"
    )
    a = ap.parse_args(argv)
    try:
        if a.case2:
            from decoupled_rrr.planning import Method, plan_paper

            design, plan = PAPER_DESIGN, plan_paper(PAPER_DESIGN, method=Method.CROSSING)
        else:
            from decoupled_rrr.formats.plans import read_plan

            plan = read_plan(a.plan)
            design = plan.design
        spec, conditions = ControllerSpec(kind=ControllerKind(a.kind)), Conditions()
        if a.spec:
            from decoupled_rrr.robustness.spec import load_spec

            study = load_spec(a.spec)
            conditions = study.conditions
            named = {c.name: c for c in study.controllers}
            if a.controller not in named:
                raise InputError(f"{a.spec}: no controller named {a.controller!r} (it has {sorted(named)})")
            spec = named[a.controller]
        rows = export_plan(a.output, design, plan.trajectory, plan.dynamics.tau, spec, conditions)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {a.output}: {rows} rows, the {spec.name} controller at {conditions.rate_hz:g} Hz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
