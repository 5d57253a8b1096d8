"""`jaxto sweep FILE_OR_NAME --param KEY --values START:STOP:COUNT [--devices N|all] [--json] [--plot OUT.png]`.

On a GPU (or with ``--lanes`` or ``--devices``) one jitted planner call solves every value (the jitted SQP,
QPs by the interior-point method), the batch sharded over the devices and, on each, vmapped ``--lanes``
tasks at a time (default: 256 on GPUs, 1 on CPUs).  On a CPU, by default, the osqp planner
solves the values one after another, each hot-started by the last: faster there than the batch
(docs/benchmarks.md).  ``seconds`` is the warm wall time of the batch (of the loop), ``compile_seconds``
the compilation before it (the planner's build and first solve), ``devices`` the devices it ran on.
"""
from __future__ import annotations

import json
import time

from jaxto.cli.exit_codes import EXIT_NOT_CONVERGED, EXIT_OK

HELP = "solve a batch of tasks over one parameter (jit + vmap)"


def add_arguments(p):
    p.add_argument("scenario", metavar="FILE_OR_NAME")
    p.add_argument("--param", required=True, metavar="KEY",
                   help="dotted key into the scenario, a number for an index (initial.velocity.1)")
    p.add_argument("--values", required=True, metavar="START:STOP:COUNT")
    p.add_argument("--devices", metavar="N|all", help="shard the batch over N devices or all (default 1); "
                   "several hosts: see README, Scale-out")
    p.add_argument("--lanes", type=int, metavar="L", help="the batch, L tasks vmapped in lockstep per device; 0: all "
                   "(default on GPU: 256; on CPU, no batch: the osqp planner task after task, faster there)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="OUT.png", help="α, contact duration and peak force against the value")


def run(args) -> int:
    import jax

    from jaxto.planning import sharding
    from jaxto.planning.jit_planner import JitPlanner
    from jaxto.planning.sweep import Sweep, check_request, parse_values, summary
    from jaxto.problem import scenario

    sharding.initialize()
    values = parse_values(args.values)
    sharding.count(args.devices)                                  # a bad --devices before building the planner
    structure, params = scenario.load(args.scenario)
    if args.param == "object.rolling_friction":                  # a sweep into friction needs its derivatives
        structure = scenario.with_friction(structure)
    check_request(structure, params, args.param, values, args.lanes)   # before the planner's build
    if args.lanes is None and args.devices is None and jax.devices()[0].platform == "cpu":
        from jaxto.planning.planner import Planner
        from jaxto.planning.sweep import one_by_one
        t0 = time.perf_counter()
        planner = Planner(structure, params)
        planner.solve(params)                                     # the first solve compiles its derivatives
        compile_seconds = time.perf_counter() - t0
        sol, seconds = one_by_one(planner, params, args.param, values)
        devices = sharding.names(sharding.mesh(None))
    else:
        sweep = Sweep(JitPlanner.for_structure(structure, params, {"qp": "ipm"}), params, args.param,
                      args.devices, args.lanes)
        compile_seconds = sweep.compile(len(values))
        sol, seconds = sweep(values)
        devices = sweep.devices
    result = summary(structure, values, sol, seconds, compile_seconds, devices)
    if jax.process_index() == 0:                                  # several hosts: the first one reports
        report(args, values, result)
    return EXIT_OK if all(s == "converged" for s in result["status"]) else EXIT_NOT_CONVERGED


def report(args, values, result):
    """The JSON object or the human table, and the figure."""
    if args.json:
        print(json.dumps(result), flush=True)
    else:
        print(f"{args.scenario}: {len(values)} tasks over {args.param} in {result['seconds']:.2f} s "
              f"(compiled in {result['compile_seconds']:.1f} s) on {', '.join(result['devices'])}")
        for i, v in enumerate(values):
            alphas = ", ".join(f"α{int(st):+d} = {a[i]:.4f}" for st, a in result["alpha"].items())
            print(f"  {v:10.5g}  {result['status'][i]:<15} J = {result['objective'][i]:+.6f}  {alphas}  "
                  f"contact {result['contact_duration'][i]:.3f} s  peak {result['peak_force'][i]:.2f} N")
    if args.plot:
        from jaxto.planning.sweep import plot
        plot(result, args.param, args.plot)
