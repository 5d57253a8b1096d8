"""Warm `halt` solve: jaxto's SQP (OSQP back-end) against CasADi + IPOPT on the same formulation, in one run.

    python scripts/bench_planner.py [SCENARIO] [--repeat N]

Prints the cold first call (compile included), both warm medians, the ratio, and checks that
both reach the same objective (to 1e-6 relative).  Needs the `bench` extra (casadi).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import casadi_peer  # noqa: E402

from jaxto import scenario  # noqa: E402
from jaxto.planner import Planner  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="halt")
    ap.add_argument("--repeat", type=int, default=10)
    a = ap.parse_args(argv)

    t0 = time.perf_counter()
    planner, params = Planner.from_scenario(a.scenario)
    first = planner.solve(params)
    cold = time.perf_counter() - t0
    ours = [planner.solve(params).solve_seconds for _ in range(a.repeat)]

    peer = casadi_peer.build(scenario.read(a.scenario), expand=True)
    ref = peer.solve()
    theirs = []
    for _ in range(a.repeat):
        t = time.perf_counter()
        ref = peer.solve()
        theirs.append(time.perf_counter() - t)

    rel = abs(first.objective - ref["objective"]) / max(1.0, abs(ref["objective"]))
    out = {"scenario": a.scenario, "jaxto_status": first.status, "jaxto_objective": first.objective,
           "jaxto_iterations": first.iterations, "ipopt_objective": ref["objective"],
           "ipopt_iterations": ref["iterations"], "objective_rel_diff": rel,
           "jaxto_cold_seconds": cold, "jaxto_warm_median_s": statistics.median(ours),
           "ipopt_warm_median_s": statistics.median(theirs),
           "speedup_vs_ipopt": statistics.median(theirs) / statistics.median(ours)}
    print(json.dumps(out, indent=1))
    return 0 if rel <= 1e-6 and first.status == "converged" else 1


if __name__ == "__main__":
    sys.exit(main())
