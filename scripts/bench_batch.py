"""Batched planning (one jitted, vmapped call) against the osqp planner in a process pool, in one run on one machine.

    python scripts/bench_batch.py [--n 1024] [--qp ipm] [--lanes L] [--set KEY=VALUE ...] [--pool P] [--mixed]
                                  [--scaling 1024 4096 16384] [--grad] [--cpu K] [--members I ...] [--rounds R]
                                  [--json FILE]

Tasks: n `halt` tasks over ẏ₀ ∈ [--lo, --hi] (0.45–0.85 m/s) and, with --mixed, n tasks drawn across the
envelope of docs (`scripts/envelope.py`: mass, speed, workspace, desired force, acceleration limit).
The batch: `jax.jit(jax.vmap(JitPlanner.solve))` over the stacked tasks (what `Sweep` runs with
``lanes=0``; --lanes L: L at a time, as `Sweep`), QPs by --qp ("ipm" or "admm"), planner options by --set
(e.g. qp_inverse=1); cold compile (AOT) and the median of R warm calls.
The peer: the osqp planner one task after another in a pool of P processes (default: one a core), each
single-threaded on the CPU and warm (built and one solve done before the clock starts), over the same tasks.
Checks every member: converged in both, relative objective difference, α difference.
--scaling: the halt batch at each size (cold compile, warm time, time per task).
--grad: `vmap(grad)` of the objective in ẏ₀ over the n halt tasks (implicit differentiation), against the solve.
--cpu K: the CPU checks over K halt tasks in this process: `jaxto sweep`'s CPU default (the osqp planner task
after task, hot-started) and the batch (`Sweep`, 1 lane) against a plain loop of the osqp planner, and one
jitted solve against the osqp planner's warm solve (medians over K tasks).
--members I...: the batch over those members of the mixed set alone (e.g. infeasible ones beside feasible
ones): each member's status and iterations, and the warm time.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parent.parent))

import jax
import jax.numpy as jnp

jax.config.update("jax_enable_x64", True)

from envelope import draw, raw_task

from jaxto.planning.jit_planner import JitPlanner
from jaxto.planning.planner import Planner
from jaxto.planning.sweep import Sweep, one_by_one
from jaxto.problem import scenario

KEY = "initial.velocity.1"
SINGLE_THREAD = {"JAX_PLATFORMS": "cpu", "OMP_NUM_THREADS": "1",
                 "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"}


class Progress(dict):
    """The results, each also written to stderr as it is measured (a run cut short still tells)."""

    def __setitem__(self, key, value):
        super().__setitem__(key, value)
        print(f"[bench_batch] {key} = {value}", file=sys.stderr, flush=True)


def halt_tasks(params, n, lo, hi):
    return [scenario.set_path(params, KEY, float(v)) for v in np.linspace(lo, hi, n)]


def mixed_tasks(structure, n, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        s, p = scenario.parse(raw_task("halt", draw("halt", rng, band=0.0)))
        if s != structure:
            raise RuntimeError("a mixed task changed the structure")
        out.append(p)
    return out


def stack(tasks):
    return jax.tree.map(lambda *v: jnp.stack([jnp.asarray(x) for x in v]), *tasks)


def timed(fn, arg, rounds):
    ts = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn(arg))
        ts.append(time.perf_counter() - t0)
    return out, float(np.median(ts))


# --- the osqp planner in a process pool -------------------------------------------------------------
_WORKER = {}


def _init(name, barrier):
    structure, params = scenario.load(name)
    _WORKER["planner"], _WORKER["stages"] = Planner(structure, params), structure.stages
    _WORKER["planner"].solve(params)
    barrier.wait()


def _solve(task):
    plan = _WORKER["planner"].solve(jax.tree.map(jnp.asarray, task))
    return plan.status, plan.objective, [plan.alpha[s] for s in _WORKER["stages"]]


class OsqpPool:
    """`processes` warm workers of the osqp planner, each single-threaded on the CPU (a context manager)."""

    def __init__(self, name, processes):
        ctx = mp.get_context("spawn")
        barrier = ctx.Barrier(processes + 1)
        saved = {k: os.environ.get(k) for k in SINGLE_THREAD}
        os.environ.update(SINGLE_THREAD)                 # the children's environment, fixed at their start
        try:
            self.pool = ctx.Pool(processes, initializer=_init, initargs=(name, barrier))
        finally:
            for k, v in saved.items():
                os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
        barrier.wait()
        self.processes = processes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.pool.terminate()

    def __call__(self, tasks):
        """(seconds, [(status, objective, α per stage)]) over tasks."""
        host = [jax.tree.map(np.asarray, t) for t in tasks]
        t0 = time.perf_counter()
        res = self.pool.map(_solve, host, chunksize=max(1, len(host) // (4 * self.processes)))
        return time.perf_counter() - t0, res


def compare(sol, ref) -> dict:
    status = sol.status_names
    ok = [i for i, r in enumerate(ref) if r[0] == "converged" and status[i] == "converged"]
    obj = np.asarray(sol.objective)
    alpha = np.asarray(sol.alpha)
    rel = [abs(obj[i] - ref[i][1]) / abs(ref[i][1]) for i in ok]
    da = [float(np.max(np.abs(alpha[i] - np.asarray(ref[i][2])))) for i in ok]
    return {"batch_converged": status.count("converged"), "pool_converged": sum(r[0] == "converged" for r in ref),
            "both_converged": len(ok), "max_rel_objective": max(rel, default=None), "max_abs_alpha": max(da, default=None),
            "max_violation": float(np.max(np.asarray(sol.constraint_violation)[ok], initial=0.0))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--lo", type=float, default=0.45)
    ap.add_argument("--hi", type=float, default=0.85)
    ap.add_argument("--qp", default="ipm", choices=("ipm", "admm"))
    ap.add_argument("--lanes", type=int, default=0, help="tasks vmapped at a time (`lax.map` over chunks); 0: all")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="planner options (solvers.sqp_jax.DEFAULTS)")
    ap.add_argument("--pool", type=int, default=None, metavar="P", help="osqp pool processes (default: one a core; 0: none)")
    ap.add_argument("--mixed", action="store_true")
    ap.add_argument("--scaling", type=int, nargs="*", default=[])
    ap.add_argument("--grad", action="store_true")
    ap.add_argument("--cpu", type=int, default=0, metavar="K")
    ap.add_argument("--members", type=int, nargs="*", default=[], metavar="I")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", default=None, metavar="FILE")
    a = ap.parse_args(argv)
    structure, params = scenario.load("halt")
    dev = jax.devices()[0]
    out = Progress(device=str(dev), device_kind=dev.device_kind, cpu_cores=os.cpu_count(), n=a.n, qp=a.qp)
    processes = os.cpu_count() if a.pool is None else a.pool
    t0 = time.perf_counter()
    options = {k: float(v) if "." in v or "e" in v else int(v) for k, v in (o.split("=") for o in a.set)}
    jp = JitPlanner(structure, params, {**options, "qp": a.qp})
    out["build_s"] = time.perf_counter() - t0
    batch = jax.jit(lambda p: jax.lax.map(jp.solve, p, batch_size=a.lanes)) if a.lanes else jax.jit(jax.vmap(jp.solve))
    sets = {"halt": halt_tasks(params, a.n, a.lo, a.hi)}
    if a.mixed:
        sets["mixed"] = mixed_tasks(structure, a.n)
    if a.n:
        pool = OsqpPool("halt", processes) if processes else None
        for name, tasks in sets.items():
            arg = stack(tasks)
            t0 = time.perf_counter()
            fn = batch.lower(arg).compile()
            out[f"{name}_compile_s"] = time.perf_counter() - t0
            sol, out[f"{name}_batch_s"] = timed(fn, arg, a.rounds)
            out[f"{name}_iterations_max"] = int(np.max(np.asarray(sol.iterations)))
            if pool:
                out[f"{name}_pool_s"], ref = pool(tasks)
                out[f"{name}_pool_processes"] = processes
                out[f"{name}_batch_vs_pool"] = out[f"{name}_pool_s"] / out[f"{name}_batch_s"]
                out[f"{name}_check"] = compare(sol, ref)
            else:
                out[f"{name}_batch_converged"] = sol.status_names.count("converged")
        if pool:
            pool.__exit__()
    for n in a.scaling:
        arg = stack(halt_tasks(params, n, a.lo, a.hi))
        try:
            t0 = time.perf_counter()
            fn = batch.lower(arg).compile()
            c = time.perf_counter() - t0
            sol, t = timed(fn, arg, a.rounds)
            out[f"scaling_{n}"] = {"compile_s": c, "batch_s": t, "per_task_ms": 1e3 * t / n,
                                   "converged": sol.status_names.count("converged")}
        except Exception as e:                   # out of memory at the largest sizes: say so, go on
            out[f"scaling_{n}"] = {"error": f"{type(e).__name__}: {str(e)[:300]}"}
        del arg
    if a.grad and a.n:
        v = jnp.linspace(a.lo, a.hi, a.n)
        g = jax.jit(jax.vmap(jax.grad(lambda x: jp.solve(scenario.set_path(params, KEY, x)).objective)))
        t0 = time.perf_counter()
        gfn = g.lower(v).compile()
        out["grad_compile_s"] = time.perf_counter() - t0
        gv, out["grad_batch_s"] = timed(gfn, v, a.rounds)
        out["grad_finite"] = int(np.sum(np.isfinite(np.asarray(gv))))
        if "halt_batch_s" in out:
            out["grad_vs_solve"] = out["grad_batch_s"] / out["halt_batch_s"]
    if a.cpu:
        cpu_checks(out, structure, params, a)
    if a.members:
        tasks = mixed_tasks(structure, max(a.members) + 1)
        arg = stack([tasks[i] for i in a.members])
        sol, out["members_batch_s"] = timed(batch.lower(arg).compile(), arg, a.rounds)
        out["members"] = [(i, s, int(k)) for i, s, k in zip(a.members, sol.status_names, np.asarray(sol.iterations))]
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


def cpu_checks(out, structure, params, a):
    """`jaxto sweep`'s CPU default (the osqp planner task after task, hot-started) and the batch (`Sweep`,
    QPs by --qp, 1 lane) over K tasks against a loop of the osqp planner; one jitted solve against the
    osqp planner's warm solve.  Interleaved rounds, medians."""
    values = np.linspace(a.lo, a.hi, a.cpu)
    tasks = halt_tasks(params, a.cpu, a.lo, a.hi)
    sweep = Sweep(JitPlanner.for_structure(structure, params, {"qp": a.qp}), params, KEY)
    out["cpu_batch_compile_s"] = sweep.compile(len(values))
    sweep(values)
    planner, looped = Planner(structure, params), Planner(structure, params)
    planner.solve(params)
    looped.solve(params)
    single = jax.jit(sweep.planner.solve).lower(params).compile()
    jax.block_until_ready(single(params))
    t = {k: [] for k in ("batch", "default", "loop", "single", "warm")}
    for _ in range(a.rounds):              # interleaved, so that the machine's drift reaches all alike
        sol, s = sweep(values)
        t["batch"].append(s)
        t["default"].append(one_by_one(looped, params, KEY, values)[1])
        t0 = time.perf_counter()
        ref = [planner.solve(q) for q in tasks]
        t["loop"].append(time.perf_counter() - t0)
        for q in tasks:
            t0 = time.perf_counter()
            jax.block_until_ready(single(q))
            t["single"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            planner.solve(q)
            t["warm"].append(time.perf_counter() - t0)
    med = {k: float(np.median(v)) for k, v in t.items()}
    out["cpu_osqp_loop_s"], out["cpu_sweep_default_s"], out["cpu_batch_s"] = med["loop"], med["default"], med["batch"]
    out["cpu_sweep_default_vs_osqp_loop"] = med["loop"] / med["default"]
    out["cpu_batch_vs_osqp_loop"] = med["loop"] / med["batch"]
    out["cpu_single_ms"], out["cpu_osqp_warm_ms"] = 1e3 * med["single"], 1e3 * med["warm"]
    out["cpu_single_vs_osqp"] = med["warm"] / med["single"]
    out["cpu_batch_check"] = compare(sol, [(r.status, r.objective, [r.alpha[s] for s in structure.stages]) for r in ref])


if __name__ == "__main__":
    sys.exit(main())
