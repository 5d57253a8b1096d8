"""Where a vmapped batch's lockstep goes: every `lax.while_loop` of the planner counted, per call site.

    python scripts/lockstep.py [--n 32] [--lo 0.45] [--hi 0.85]

Runs the n `halt` tasks as one vmapped call and one by one (jitted), each `while_loop` body
reporting through `jax.debug.callback`: for the batch, how often each loop's body ran (every run
costs the whole batch) and how many of those lane-runs the lane's own condition asked for; one by
one, the bodies the tasks need.  Lockstep waste of a site = batch runs × n / the one-by-one total.
Slow (a callback per body): a diagnostic, not a benchmark.
"""
from __future__ import annotations

import argparse
import collections
import inspect
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent))

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

from jaxto.planning.jit_planner import JitPlanner
from jaxto.problem import scenario

KEY = "initial.velocity.1"
RUNS, LANES = collections.Counter(), collections.Counter()
_while = jax.lax.while_loop


def _counted(cond, body, init):
    caller = inspect.stack()[1]
    site = f"{Path(caller.filename).name}:{caller.lineno} {caller.function}"

    def body2(c):
        jax.debug.callback(lambda _: RUNS.update([site]), 0)
        jax.debug.callback(lambda live: LANES.update([site] if live else []), cond(c))
        return body(c)

    return _while(cond, body2, init)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--lo", type=float, default=0.45)
    ap.add_argument("--hi", type=float, default=0.85)
    a = ap.parse_args(argv)
    structure, params = scenario.load("halt")
    jp = JitPlanner(structure, params)
    jax.lax.while_loop = _counted
    values = np.linspace(a.lo, a.hi, a.n)
    one = lambda v: jp.solve(scenario.set_path(params, KEY, v))  # noqa: E731
    batch = jax.jit(jax.vmap(one))
    single = jax.jit(one)
    sol = jax.block_until_ready(batch(values))
    b_runs, b_lanes = RUNS.copy(), LANES.copy()
    its, per = [], []
    for v in values:
        RUNS.clear()
        its.append(int(jax.block_until_ready(single(v)).iterations))
        per.append(RUNS.copy())
    print(f"batch statuses {np.bincount(np.asarray(sol.status))}, SQP iterations one by one {its}")
    print(f"{'site':<48}{'batch runs':>11}{'lane-runs':>11}{'1-by-1 sum':>11}{'1-by-1 max':>11}{'waste':>7}")
    for site in sorted(b_runs, key=lambda s: -b_runs[s]):
        s = sum(c[site] for c in per)
        waste = b_runs[site] * a.n / s if s else float("inf")
        print(f"{site:<48}{b_runs[site]:>11}{b_lanes[site]:>11}{s:>11}{max(c[site] for c in per):>11}{waste:>7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
