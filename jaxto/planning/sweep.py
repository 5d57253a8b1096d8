"""Batch studies over values of one task parameter: one jitted planner call (vmapped, or mapped in lanes), or,
where that is slower (a CPU), the osqp planner one task after another."""
from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec

from jaxto import figures
from jaxto.planning import sharding, store
from jaxto.planning.builds import digest
from jaxto.planning.jit_planner import JitPlanner, Solution
from jaxto.planning.planner import Planner
from jaxto.problem import scenario
from solvers.result import STATUSES

# lanes per non-CPU device by default, by QP method (docs/benchmarks.md#batches-on-a-gpu: 1024 `halt`
# tasks on an H100 with interior-point QPs in 0.59 s all at once against 0.97 s in lanes of 256;
# with ADMM's thousands of lockstep iterations lanes of 256 were the fastest)
GPU_LANES = {"ipm": 0, "admm": 256}


def parse_values(spec: str) -> np.ndarray:
    """``START:STOP:COUNT`` → COUNT evenly spaced values (both ends included)."""
    parts = spec.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise scenario.ScenarioError(f"--values {spec}: expected START:STOP:COUNT, e.g. 0.45:0.85:32") from None
    if count < 1 or not (np.isfinite(start) and np.isfinite(stop)):
        raise scenario.ScenarioError(f"--values {spec}: COUNT must be at least 1 and START, STOP finite")
    return np.linspace(start, stop, count)


class Sweep:
    """The planner of a structure mapped over one dotted parameter key, compiled once (AOT).

    planner: a JitPlanner of the structure; params: the scenario's task (the values not swept);
    key: the dotted parameter path swept (``initial.velocity.1``), one float per task.

    devices: a ``--devices`` value ("all", or a count; None: one device); the batch is sharded
    over them (`jaxto.planning.sharding`), padded to a multiple of their number.

    lanes: how many tasks each device solves in lockstep (`jax.vmap`), the batch being mapped
    over in chunks of that many (`lax.map`); 0: all of them at once; None: 1 on CPU devices and
    GPU_LANES of the planner's QP method elsewhere.  A vmapped `while_loop` runs every member until the slowest converges and
    both sides of each branch, which a GPU absorbs in parallel but a CPU pays for."""

    def __init__(self, planner: JitPlanner, params, key: str, devices=None, lanes=None):
        check_request(planner.structure, params, key, lanes=lanes)
        self.planner, self.params, self.key = planner, params, key
        self.mesh = sharding.mesh(devices)
        self.devices = sharding.names(self.mesh)
        if lanes is None:
            lanes = (1 if self.mesh.devices.flat[0].platform == "cpu"
                     else GPU_LANES[planner.sqp.o["qp"]])
        self.lanes = lanes
        one = lambda v: planner.solve(scenario.set_path(params, key, v))   # noqa: E731
        batched = (jax.vmap(one) if not lanes else
                   lambda v: jax.lax.map(one, v, batch_size=lanes if lanes > 1 else None))
        self._fn = jax.jit(sharding.spmd(batched, self.mesh))
        self._compiled = {}

    def compile(self, n: int) -> float:
        """Compile for a batch of n (seconds; a second process loads it from `jaxto.planning.store`
        where the `jaxto` command keeps one)."""
        n = sharding.padded(n, self.mesh)
        if n not in self._compiled:
            t0 = time.perf_counter()
            arg = jax.ShapeDtypeStruct((n,), jnp.float64, sharding=NamedSharding(self.mesh, PartitionSpec(sharding.AXIS)))
            parts = ("sweep", *self.planner.key, digest(self.params), self.key, n, self.lanes, self.devices)
            out = jax.tree_util.tree_structure(Solution(*range(len(Solution._fields))))
            self._compiled[n] = store.Executable(parts, self._fn, (arg,), out)
            return time.perf_counter() - t0
        return 0.0

    def __call__(self, values):
        """(Solution batch as host arrays in the order of `values`, seconds of the warm batch)."""
        values = np.asarray(values, dtype=np.float64)
        self.compile(len(values))
        fn = self._compiled[sharding.padded(len(values), self.mesh)]
        t0 = time.perf_counter()
        sol = jax.block_until_ready(sharding.run(fn, self.mesh, values))    # fn waits for its result too
        return sol, time.perf_counter() - t0


def one_by_one(planner: Planner, params, key: str, values):
    """(Solution of host arrays in the order of `values`, seconds): the osqp planner over the values one
    after another, each solve hot-started by the last (on a CPU faster than the batch: docs/benchmarks.md).
    ``sensitivity_flag`` is −1: this path computes no derivatives."""
    t0 = time.perf_counter()
    plans = [planner.solve(scenario.set_path(params, key, float(v))) for v in np.asarray(values, dtype=np.float64)]
    seconds = time.perf_counter() - t0
    col = lambda f: np.asarray([f(p) for p in plans])       # noqa: E731
    return Solution(x=col(lambda p: p.x), objective=col(lambda p: p.objective),
                    status=col(lambda p: STATUSES.index(p.status)), iterations=col(lambda p: p.iterations),
                    constraint_violation=col(lambda p: p.constraint_violation), kkt_residual=col(lambda p: p.kkt_residual),
                    alpha=col(lambda p: [p.alpha[st] for st in planner.structure.stages]), dt=col(lambda p: p.dt),
                    contact_duration=col(lambda p: p.contact_duration), peak_force=col(lambda p: p.peak_force),
                    impulse=col(lambda p: p.impulse), sensitivity_flag=np.full(len(plans), -1)), seconds


def check_request(structure, params, key, values=(), lanes=None):
    """Bad input, found before a planner is built (seconds of work): the key (naming a near one),
    ``lanes`` and every swept task's ranges; a ScenarioError names what is wrong."""
    scenario.get_path(params, key)
    if lanes is not None and lanes < 0:
        raise scenario.ScenarioError(f"--lanes: must be 0 (all) or more (got {lanes})")
    for v in values:
        scenario.check_params(scenario.set_path(params, key, float(v)), structure)


def summary(structure, values, sol, seconds, compile_seconds, devices) -> dict:
    """The JSON object of `jaxto sweep` (devices: those the batch was sharded over)."""
    alpha = np.asarray(sol.alpha)
    return {"values": [float(v) for v in values], "status": sol.status_names,
            "objective": np.asarray(sol.objective).tolist(),
            "alpha": {str(st): alpha[:, i].tolist() for i, st in enumerate(structure.stages)},
            "contact_duration": np.asarray(sol.contact_duration).tolist(),
            "peak_force": np.asarray(sol.peak_force).tolist(),
            "iterations": np.asarray(sol.iterations).tolist(),
            "seconds": seconds, "compile_seconds": compile_seconds,
            "devices": devices}


def plot(result: dict, key: str, path: str):
    """Draw α per stage [1/s], contact duration [s] and peak force [N] against the swept value, the
    converged tasks only, to the PNG `path`; result: `summary`'s dict; key: the swept parameter (the x label)."""
    v = np.asarray(result["values"])
    ok = np.asarray([s == "converged" for s in result["status"]])
    fig, ax = figures.subplots(1, 3, figsize=(12, 3.4))
    for st, a in result["alpha"].items():
        ax[0].plot(v[ok], np.asarray(a)[ok], "o-", ms=3, label=f"stage {int(st):+d}")
    ax[0].set_ylabel("α (1/s)")
    ax[0].legend()
    ax[1].plot(v[ok], np.asarray(result["contact_duration"])[ok], "o-", ms=3)
    ax[1].set_ylabel("contact duration (s)")
    ax[2].plot(v[ok], np.asarray(result["peak_force"])[ok], "o-", ms=3)
    ax[2].set_ylabel("peak force (N)")
    for a in ax:
        a.set_xlabel(key)
        a.grid(alpha=0.3)
    if not ok.all():
        fig.suptitle(f"{(~ok).sum()} of {len(ok)} tasks did not converge (not drawn)")
    figures.save(fig, path)
