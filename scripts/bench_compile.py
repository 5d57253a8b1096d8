"""Where the planner's compile time goes: tracing + lowering, then XLA's compile, per batch size.

    python scripts/bench_compile.py [--scenario halt] [--sizes 1 8] [--json]

For one jitted solve (size 1) and vmapped batches: seconds to trace and lower to StableHLO,
the module's size (operations, while loops), seconds for XLA to compile it on the default
device, and the first and a warm run.  The issue's goal is a cold compile ≤ 15 s on the CPU.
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

from jaxto.planning.jit_planner import JitPlanner
from jaxto.problem import scenario


def measure(planner, params, size):
    """Seconds and module size for one compile of the solve at this batch size (1: unbatched)."""
    if size == 1:
        fn, args = jax.jit(planner.solve), (params,)
    else:
        one = lambda v: planner.solve(scenario.set_path(params, "initial.velocity.1", v))  # noqa: E731
        fn, args = jax.jit(jax.vmap(one)), (np.linspace(0.45, 0.85, size),)
    t0 = time.perf_counter()
    lowered = fn.lower(*args)
    lower_s = time.perf_counter() - t0
    text = lowered.as_text()
    t0 = time.perf_counter()
    compiled = lowered.compile()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = jax.block_until_ready(compiled(*args))
    first_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(compiled(*args))
    row = {"size": size, "device": str(jax.devices()[0]), "lower_seconds": lower_s, "compile_seconds": compile_s,
           "first_run_seconds": first_s, "warm_seconds": time.perf_counter() - t0,
           "hlo_lines": text.count("\n"), "while_loops": text.count("stablehlo.while"),
           "converged": int(np.sum(np.asarray(out.status) == 0))}
    print(f"[bench_compile] {row}", file=sys.stderr, flush=True)
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="halt")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 8])
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    planner, params = JitPlanner.from_scenario(a.scenario)
    rows = [measure(planner, params, s) for s in a.sizes]
    if a.json:
        print(json.dumps(rows))
    else:
        for r in rows:
            print(f"size {r['size']:5d}: lower {r['lower_seconds']:.1f} s, XLA compile {r['compile_seconds']:.1f} s, "
                  f"first run {r['first_run_seconds']:.2f} s, warm {r['warm_seconds']:.3f} s, "
                  f"{r['hlo_lines']} HLO lines, {r['while_loops']} while loops, {r['converged']} converged")


if __name__ == "__main__":
    main()
