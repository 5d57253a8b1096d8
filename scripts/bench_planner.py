"""Warm `halt` solve: jaxto's SQP (OSQP back-end) against CasADi + IPOPT on the same formulation, in one run.

    python scripts/bench_planner.py [SCENARIO] [--repeat N]

Prints the cold first call (compile included), the warm medians and ratios, and checks that both
reach the same objective (to 1e-6 relative).  jaxto three ways, each from the default guess:
from scratch (``hot_start`` off: nothing carried over from earlier solves), hot-started by the
last solve of the same task, and hot-started by a neighbour's solve (solves alternate with the
task at 5 % more speed: a sweep's or a re-planning loop's case).  IPOPT starts from its default
guess each time.  The solves are interleaved (ours, then IPOPT's, N times), so that a drift in
the machine's speed reaches both alike.  Needs the `bench` extra (casadi).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import casadi_peer
import numpy as np

from jaxto.planning.planner import Planner
from jaxto.problem import scenario


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="halt")
    ap.add_argument("--repeat", type=int, default=10)
    a = ap.parse_args(argv)

    t0 = time.perf_counter()
    planner, params = Planner.from_scenario(a.scenario)
    first = planner.solve(params)
    cold = time.perf_counter() - t0
    scratch, _ = Planner.from_scenario(a.scenario, {"hot_start": False})
    scratch.solve(params)
    v = np.asarray(params["initial"]["velocity"], float)
    neighbour = scenario.set_path(params, "initial.velocity", 1.05 * v)
    peer = casadi_peer.build(scenario.read(a.scenario), expand=True)
    ref = peer.solve()
    ours = {"scratch": [], "hot_same_task": [], "hot_neighbour": []}
    theirs, objectives = [], []
    for _ in range(a.repeat):        # interleaved, so that both see the same machine (its speed drifts)
        ours["scratch"].append(scratch.solve(params).solve_seconds)
        ours["hot_same_task"].append(planner.solve(params).solve_seconds)   # its last solve: params
        planner.solve(neighbour)
        plan = planner.solve(params)
        ours["hot_neighbour"].append(plan.solve_seconds)
        objectives.append(plan.objective)
        t = time.perf_counter()
        ref = peer.solve()
        theirs.append(time.perf_counter() - t)

    scale = max(1.0, abs(ref["objective"]))
    rel = max(abs(j - ref["objective"]) for j in [first.objective, *objectives]) / scale
    ipopt = statistics.median(theirs)
    out = {"scenario": a.scenario, "jaxto_status": first.status, "jaxto_objective": first.objective,
           "jaxto_iterations": first.iterations, "ipopt_objective": ref["objective"],
           "ipopt_iterations": ref["iterations"], "objective_rel_diff": rel,
           "jaxto_cold_seconds": cold, "ipopt_warm_median_s": ipopt,
           "jaxto_warm_median_s": {k: statistics.median(t) for k, t in ours.items()},
           "speedup_vs_ipopt": {k: ipopt / statistics.median(t) for k, t in ours.items()}}
    print(json.dumps(out, indent=1))
    return 0 if rel <= 1e-6 and first.status == "converged" else 1


if __name__ == "__main__":
    sys.exit(main())
