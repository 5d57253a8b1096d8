"""`jaxto sensitivity FILE_OR_NAME --param KEY [--json]`: derivatives of the plan w.r.t. one task parameter.

KEY is a dotted path into the scenario (``initial.velocity.1``, ``object.mass``,
``robot.workspace_hi.1``, ``force.desired``; a key naming several numbers moves them together).
The derivatives come from the implicit function theorem at the converged plan (one linear
solve); ``sensitivity_flag`` says when they are one-sided (a weakly active constraint) or zero
for want of a solution (see solvers/implicit.py).
"""
from __future__ import annotations

import json

from jaxto.cli.exit_codes import EXIT_NOT_CONVERGED, EXIT_OK

HELP = "derivatives of a plan's objective, alpha, contact duration and peak force w.r.t. a parameter"


def add_arguments(p):
    p.add_argument("scenario", metavar="FILE_OR_NAME")
    p.add_argument("--param", required=True, metavar="KEY", help="dotted key, e.g. initial.velocity.1")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def human(rec):
    lines = [f"{rec['param']} = {rec['value']}  ({rec['status']}, derivatives: {rec['sensitivity_flag']})",
             f"  {'figure':<22}{'value':>14}{'derivative':>16}",
             f"  {'objective':<22}{rec['objective']:>14.6g}{rec['d_objective']:>16.6g}"]
    lines += [f"  {'alpha ' + stage:<22}{rec['alpha'][stage]:>14.6g}{d:>16.6g}" for stage, d in rec["d_alpha"].items()]
    lines += [f"  {'contact duration [s]':<22}{rec['contact_duration']:>14.6g}{rec['d_contact_duration']:>16.6g}",
              f"  {'peak force [N]':<22}{rec['peak_force']:>14.6g}{rec['d_peak_force']:>16.6g}"]
    return "\n".join(lines)


def run(args) -> int:
    from jaxto.planning.jit_planner import JitPlanner
    from jaxto.planning.sensitivity import report
    from jaxto.problem import scenario

    structure, params = scenario.load(args.scenario)
    scenario.get_path(params, args.param)                 # a bad key fails before the build
    rec = report(JitPlanner.for_structure(structure, params), params, args.param)
    print(json.dumps({"file": args.scenario, **rec}) if args.json else human(rec), flush=True)
    return EXIT_OK if rec["status"] == "converged" else EXIT_NOT_CONVERGED
