"""Throughput against the number of devices: a sweep and a robustness batch sharded over 1, 2, 4, … all.

    python scripts/bench_scaling.py [--tasks N] [--rollouts R] [--steps T] [--counts 1 2 4] [--only sweep|robustness]

Sweep: `halt` over N initial speeds (0.45–0.85 m/s) by `jaxto.Sweep(devices=d)`, warm time
of the second call (the first compiles), tasks/s. Robustness batch: R MJX rollouts of the `halt`
plan over true speeds ±5 % in one chunk (`jaxto.studies.rollouts.Rollouts(devices=d)`), warm, rollouts/s
and physics steps/s. Each count is checked against one device (max |Δ objective|, |Δ peak force|).
Defaults: N = 1024, R = 4096 on a GPU; N = 16, R = 16 on CPU (force devices there with
XLA_FLAGS=--xla_force_host_platform_device_count=K). Several hosts: launch it as README, Scale-out.
Prints one JSON object.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent.parent))

import jax

jax.config.update("jax_enable_x64", True)

from jaxto.planning import sharding
from jaxto.planning.jit_planner import JitPlanner
from jaxto.planning.planner import Planner
from jaxto.planning.sweep import Sweep
from jaxto.problem import scenario
from jaxto.studies import criteria, rollouts, scenes

KEY = "initial.velocity.1"


def default_counts(available):
    """1, 2, 4, … below the device count, then all of them."""
    counts = [1 << k for k in range(available.bit_length()) if 1 << k < available]
    return counts + [available]


def warm(fn):
    """(result, seconds) of the second call of fn (the first compiles)."""
    fn()
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def bench_sweep(counts, n):
    structure, params = scenario.load("halt")
    planner = JitPlanner(structure, params)
    values = np.linspace(0.45, 0.85, n)
    rows, ref = [], None
    for d in counts:
        sweep = Sweep(planner, params, KEY, devices=d)
        compile_s = sweep.compile(n)
        (sol, _), seconds = warm(lambda: sweep(values))
        obj = np.asarray(sol.objective)
        ref = obj if ref is None else ref
        rows.append({"devices": d, "tasks": n, "compile_s": compile_s, "seconds": seconds,
                     "tasks_per_second": n / seconds,
                     "converged": sum(s == "converged" for s in sol.status_names),
                     "max_abs_objective_diff_vs_1": float(np.max(np.abs(obj - ref)))})
    return rows


def bench_robustness(counts, r, steps):
    planner, params = Planner.from_scenario("halt")
    plan = planner.solve(params)
    sc = scenes.scene(params)
    steps = steps or scenes.steps_for([plan], sc, hold=0.5)
    refs = [scenes.reference(plan, sc, steps)]
    scales = 1.0 + np.linspace(-0.05, 0.05, r)
    rows, ref = [], None
    for d in counts:
        runner = rollouts.Rollouts(sc, "mjx", chunk=r, devices=d, bar=False)
        states = scenes.initial_states(sc, [(params, s) for s in scales])
        t0 = time.perf_counter()
        m, seconds = warm(lambda: runner.evaluate(refs, np.zeros(r, int), *states, scenes.workspace(params)))
        first_s = time.perf_counter() - t0 - seconds
        ref = m["peak_force"] if ref is None else ref
        rows.append({"devices": d, "rollouts": r, "steps": steps, "first_call_s": first_s, "seconds": seconds,
                     "rollouts_per_second": r / seconds, "steps_per_second": r * steps / seconds,
                     "success_rate": float(np.mean(criteria.outcome(m, criteria.FORCE_FACTOR * plan.peak_force)["success"])),
                     "max_abs_peak_force_diff_vs_1": float(np.max(np.abs(m["peak_force"] - ref)))})
    return rows


def with_speedup(rows, key):
    for row in rows:
        row["speedup_vs_1"] = row[key] / rows[0][key]
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int)
    ap.add_argument("--rollouts", type=int)
    ap.add_argument("--steps", type=int, help="physics steps per rollout (default: the plan and 0.5 s)")
    ap.add_argument("--counts", type=int, nargs="+", help="device counts (default 1, 2, 4, … all)")
    ap.add_argument("--only", choices=("sweep", "robustness"))
    a = ap.parse_args(argv)
    sharding.initialize()
    gpu = jax.default_backend() != "cpu"
    counts = a.counts or default_counts(len(jax.devices()))
    for d in counts:
        sharding.count(str(d))                                   # names a bad count before any work
    out = {"platform": jax.default_backend(), "device_kind": jax.devices()[0].device_kind,
           "available": len(jax.devices()), "processes": jax.process_count(), "jax": jax.__version__}
    if a.only != "robustness":
        out["sweep"] = with_speedup(bench_sweep(counts, a.tasks or (1024 if gpu else 16)), "tasks_per_second")
    if a.only != "sweep":
        out["robustness"] = with_speedup(bench_robustness(counts, a.rollouts or (4096 if gpu else 16), a.steps),
                                         "rollouts_per_second")
    if jax.process_index() == 0:
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    try:
        main()
    except scenario.ScenarioError as e:
        sys.exit(f"bench_scaling: error: {e}")
