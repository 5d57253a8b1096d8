"""`jaxto plan FILE_OR_NAME... [--json] [--repeat N] [--max-iterations N] [--plot OUT.png] [--save OUT.{json,csv,npz}]`."""
from __future__ import annotations

import json
import statistics

from jaxto.cli.exit_codes import EXIT_NOT_CONVERGED, EXIT_OK
from jaxto.problem.scenario import ScenarioError

HELP = "solve scenarios (files or the built-ins halt, halt_push)"


def add_arguments(p):
    p.add_argument("scenarios", nargs="+", metavar="FILE_OR_NAME")
    p.add_argument("--json", action="store_true", help="one JSON object per scenario (JSON Lines)")
    p.add_argument("--repeat", type=int, default=0, metavar="N",
                   help="solve N more times; report the median of those warm solves")
    p.add_argument("--max-iterations", type=int, metavar="N", help="stop the SQP after N iterations")
    p.add_argument("--plot", metavar="OUT.png", help="draw the plan (one scenario)")
    p.add_argument("--save", metavar="OUT.{json,csv,npz}", help="write the plan (one scenario)")


def human(name, plan):
    s = plan.summary()
    lines = [f"{name}: {s['status']} in {s['iterations']} iterations, {s['solve_seconds'] * 1e3:.1f} ms, "
             f"objective {s['objective']:.6f}"]
    for stage, a in s["alpha"].items():
        k = s["stiffness"][stage]
        lines.append(f"  stage {int(stage):+d}: alpha = {a:.4f} 1/s  ->  K = {k:.2f} N/m, "
                     f"B = {2 * (plan.mass * k) ** 0.5:.2f} N s/m, settling ~ {3 / a:.2f} s")
    lines.append(f"  contact from t = {s['contact_start']:.3f} s for {s['contact_duration']:.3f} s; "
                 f"peak force {s['peak_force']:.2f} N, impulse {s['impulse']:.4f} N s")
    return "\n".join(lines)


def run(args) -> int:
    from jaxto.planning.planner import Planner

    if args.repeat < 0:
        raise ScenarioError("--repeat: must be 0 or more")
    if args.max_iterations is not None and args.max_iterations < 1:
        raise ScenarioError("--max-iterations: must be 1 or more")
    if (args.plot or args.save) and len(args.scenarios) != 1:
        raise ScenarioError("--plot/--save: give exactly one scenario")
    if args.save and not args.save.endswith((".json", ".csv", ".npz")):
        raise ScenarioError(f"--save {args.save}: the extension must be .json, .csv or .npz")
    options = {} if args.max_iterations is None else {"max_iterations": args.max_iterations}
    loaded = [(src, *Planner.from_scenario(src, options)) for src in args.scenarios]   # validate all first
    code = EXIT_OK
    for src, planner, params in loaded:
        plan = planner.solve(params)
        if args.repeat:
            plan.solve_seconds = statistics.median(planner.solve(params).solve_seconds
                                                   for _ in range(args.repeat))
        if plan.status != "converged":
            code = EXIT_NOT_CONVERGED
        if args.json:
            print(json.dumps({"file": src, **plan.summary()}), flush=True)
        else:
            print(human(src, plan), flush=True)
        if args.save:
            plan.save(args.save)
        if args.plot:
            from jaxto.planning.plotting import plot_plan
            plot_plan(plan, args.plot, title=src)
    return code
