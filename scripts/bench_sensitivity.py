"""Cost of a gradient against a warm solve: jax.grad of α_−1 w.r.t. the whole parameter pytree (reverse
mode through the implicit derivative) vs the same jitted solve without it, both warm-started from the plan.

    python scripts/bench_sensitivity.py [SCENARIO] [--repeat N]

Prints one JSON object: median seconds of the bare SQP, of `planner.solve` (the SQP plus the KKT
point and flag the derivative needs), of the gradient, and the ratios to both.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import jax

from jaxto.planning.jit_planner import JitPlanner


def median_seconds(fn, repeat):
    jax.block_until_ready(fn())                     # compile
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="halt")
    ap.add_argument("--repeat", type=int, default=10)
    a = ap.parse_args(argv)
    planner, params = JitPlanner.from_scenario(a.scenario)
    x = jax.jit(planner.solve)(params).x
    solve = jax.jit(lambda p: planner.solve(p, x).alpha[0])
    grad = jax.jit(jax.grad(lambda p: planner.solve(p, x).alpha[0]))
    sqp = jax.jit(lambda p: planner.sqp.solve(x, *planner.tr.bounds(p), p).z)
    t_sqp = median_seconds(lambda: sqp(params), a.repeat)
    t_solve = median_seconds(lambda: solve(params), a.repeat)
    t_grad = median_seconds(lambda: grad(params), a.repeat)
    print(json.dumps({"scenario": a.scenario, "bare_sqp_s": t_sqp, "warm_solve_s": t_solve, "gradient_s": t_grad,
                      "ratio": t_grad / t_solve, "ratio_to_bare_sqp": t_grad / t_sqp}))


if __name__ == "__main__":
    main()
