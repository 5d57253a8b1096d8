"""A batch of `halt` tasks over ẏ_0 (one jitted call) against the same tasks solved one by one, in one run.

    python scripts/bench_batch.py [--n 32] [--one-by-one K] [--lo 0.45] [--hi 0.85] [--lanes L] [--ipopt] [--json]
                                  [--rounds R]               # R interleaved rounds of batch and one-by-one timings
                                  [--set KEY=VALUE ...]      # planner options, e.g. qp_inverse=0 qp_max_iter=500

The batch is `jaxto.Sweep`: vmapped L tasks at a time (--lanes; default 1 on CPU, 256 on GPU).
Times: the cold compile of the batch (AOT) and of one jitted solve; the warm batch; K warm
jitted solves one by one (the jax back-end; both as `jax.jit(solve)` and vmapped over one task,
and the faster is the baseline of `throughput_vs_jax`), K warm solves by the osqp back-end (Python loop,
its JAX derivatives on the CPU device also on a GPU machine: on the H100 machine 46 ms a task
against 82 ms with them on the GPU), and, with --ipopt, K CasADi + IPOPT solves (expand=True; graph building not counted).  The
one-by-one figures are extrapolated to n tasks.  Checks that every batch member converged and
matches the one-by-one osqp solve of the same task (relative objective difference).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parent.parent))

import jax
import jax.numpy as jnp

jax.config.update("jax_enable_x64", True)

from jaxto.planning.jit_planner import JitPlanner
from jaxto.planning.planner import Planner
from jaxto.planning.sweep import Sweep
from jaxto.problem import scenario

KEY = "initial.velocity.1"


class Progress(dict):
    """The results, each also written to stderr as it is measured (a run cut short still tells)."""

    def __setitem__(self, key, value):
        super().__setitem__(key, value)
        print(f"[bench_batch] {key} = {value}", file=sys.stderr, flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="halt")
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--one-by-one", type=int, default=None, metavar="K")
    ap.add_argument("--lo", type=float, default=0.45)
    ap.add_argument("--hi", type=float, default=0.85)
    ap.add_argument("--ipopt", action="store_true")
    ap.add_argument("--rounds", type=int, default=1, help="batch and one-by-one timings, interleaved (medians)")
    ap.add_argument("--lanes", type=int, default=None, help="Sweep lanes (default: 1 on CPU, 256 on GPU; 0: all)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="planner options (solvers.sqp_jax.DEFAULTS)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    k = min(a.n, a.one_by_one or a.n)
    values = np.linspace(a.lo, a.hi, a.n)
    pick = np.linspace(0, a.n - 1, k).round().astype(int)
    structure, params = scenario.load(a.scenario)
    out = Progress(device=str(jax.devices()[0]), device_kind=jax.devices()[0].device_kind, n=a.n,
                   one_by_one_sample=k, options=a.set)

    options = {key: float(v) if "." in v or "e" in v else int(v) for key, v in (o.split("=") for o in a.set)}
    jp = JitPlanner(structure, params, options)
    sweep = Sweep(jp, params, KEY, lanes=a.lanes)
    out["lanes"] = sweep.lanes
    out["compile_batch_s"] = sweep.compile(a.n)
    sweep(values)                                            # first execution (allocations)
    single = jax.jit(jp.solve)
    t0 = time.perf_counter()
    single = single.lower(params).compile()
    out["compile_single_s"] = time.perf_counter() - t0
    # the same solve vmapped over one task: on a GPU XLA compiles a batch of one differently (on the
    # H200 one QP took 0.95 s this way against 0.54 s a member at 16 lanes), so the faster of the two
    # is the one-by-one baseline
    one = jax.jit(jax.vmap(jp.solve)).lower(jax.tree.map(lambda x: x[None], params)).compile()
    tasks = [scenario.set_path(params, KEY, float(values[i])) for i in pick]
    stacked = [jax.tree.map(lambda x: jnp.asarray(x)[None], q) for q in tasks]
    jax.block_until_ready((single(tasks[0]), one(stacked[0])))

    def one_by_one(fn, qs):
        t0 = time.perf_counter()
        for q in qs:
            jax.block_until_ready(fn(q))
        return (time.perf_counter() - t0) * a.n / k

    times = {"batch": [], "single": [], "vmap1": []}
    for _ in range(a.rounds):                # interleaved, so that the machine's drift reaches all alike
        sol, t = sweep(values)
        times["batch"].append(t)
        times["single"].append(one_by_one(single, tasks))
        times["vmap1"].append(one_by_one(one, stacked))
    med = {key: float(np.median(v)) for key, v in times.items()}
    out["batch_s"], out["jax_one_by_one_s"], out["jax_one_by_one_vmap1_s"] = med["batch"], med["single"], med["vmap1"]
    out["batch_converged"] = sum(s == "converged" for s in sol.status_names)

    cpu = jax.devices("cpu")[0]        # the osqp back-end's derivatives on the CPU, where its users run them
    with jax.default_device(cpu):
        planner = Planner(structure, jax.device_put(params, cpu))
        planner.solve(jax.device_put(tasks[0], cpu))
        t0 = time.perf_counter()
        ref = [planner.solve(jax.device_put(q, cpu)) for q in tasks]
        out["osqp_one_by_one_s"] = (time.perf_counter() - t0) * a.n / k
    obj = np.asarray(sol.objective)
    rel = [abs(obj[i] - r.objective) / abs(r.objective) for i, r in zip(pick, ref) if r.status == "converged"]
    out["max_rel_objective_vs_osqp"] = float(max(rel)) if rel else None
    out["osqp_converged_in_sample"] = sum(r.status == "converged" for r in ref)

    if a.ipopt:
        import casadi_peer
        raw = scenario.read(a.scenario)
        total = 0.0
        for i in pick:
            raw["initial"]["velocity"][1] = float(values[i])
            peer = casadi_peer.build(raw, expand=True)
            t0 = time.perf_counter()
            peer.solve()
            total += time.perf_counter() - t0
        out["ipopt_one_by_one_s"] = total * a.n / k
    out["jax_one_by_one_best_s"] = min(out["jax_one_by_one_s"], out["jax_one_by_one_vmap1_s"])
    baselines = {"jax": out["jax_one_by_one_best_s"], "osqp": out["osqp_one_by_one_s"],
                 "ipopt": out.get("ipopt_one_by_one_s")}
    for name, base in baselines.items():
        if base is not None:
            out[f"throughput_vs_{name}"] = base / out["batch_s"]
    if a.json:
        print(json.dumps(out))
    else:
        for key, v in out.items():
            print(f"{key:>28}: {v:.4g}" if isinstance(v, float) else f"{key:>28}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
