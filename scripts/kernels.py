"""Time the planner's linear-algebra kernels vmapped over L lanes (block-banded against dense), on `halt`'s first QP.

    python scripts/kernels.py [--lanes 1 256] [--reps 20]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent))

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from jaxto.planning.jit_planner import JitPlanner
from solvers.kkt_dense import DenseKKT


def timed(f, args, reps):
    f = jax.jit(f)
    jax.block_until_ready(f(*args))
    jax.block_until_ready(f(*args))
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--lanes", type=int, nargs="+", default=[1, 256])
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--what", nargs="+", default=["factor", "solve", "admm", "qp"])
    a = ap.parse_args(argv)
    jp, params = JitPlanner.from_scenario("halt")
    sqp, kkt = jp.sqp, jp.sqp.kkt
    lo, hi = jp.tr.bounds(params)
    st = sqp.init(jp.tr.initial_guess(params), lo, hi, params)
    s = jp.nlp.s
    av, l, u = sqp._qp_data(st.d, st.z, lo / s, hi / s)
    hq = st.d["h"] + 1e-4 * sqp._hdiag
    qp = sqp.qp
    dense = DenseKKT(qp.P, qp.A)
    rho_v = qp._rho_vec(jnp.asarray(0.1), l, u)
    print(f"device {jax.devices()[0]}, n {sqp.sizes[0]}, m {sqp.m}, K {kkt.K}, b {kkt.b}, G {kkt.G}")
    for L in a.lanes:
        key = jax.random.PRNGKey(L)
        rhs = jax.random.normal(key, (L, sqp.sizes[0]))
        hb = jnp.broadcast_to(hq, (L,) + hq.shape) * (1 + 1e-3 * jax.random.uniform(key, (L, 1)))
        ab = jnp.broadcast_to(av, (L,) + av.shape)
        factor = jax.vmap(lambda h, a_: kkt.factor(kkt.ops(h, a_), rho_v, 1e-6))
        fac = jax.jit(factor)(hb, ab)[0]
        ops_b = jax.jit(jax.vmap(kkt.ops))(hb, ab)
        r = {}
        if "factor" in a.what:
            r["factor"] = timed(factor, (hb, ab), a.reps)
            r["dense chol"] = timed(jax.vmap(lambda h, a_: dense.factor(dense.ops(h, a_), rho_v, 1e-6)), (hb, ab), a.reps)
        if "solve" in a.what:
            r["solve"] = timed(jax.vmap(kkt.solve), (fac, rhs), a.reps)
            r["amv+armv"] = timed(jax.vmap(lambda o, x: kkt.armv(o, kkt.amv(o, x))), (ops_b, rhs), a.reps)
            eye = jnp.eye(sqp.sizes[0])
            Minv = jax.jit(jax.vmap(lambda h, a_: dense.solve(dense.factor(dense.ops(h, a_), rho_v, 1e-6)[0], eye)))(hb, ab)
            r["dense inv matvec"] = timed(jax.vmap(lambda M, x: M @ x), (Minv, rhs), a.reps)
        if "admm" in a.what:
            z = jnp.zeros((L, sqp.m))
            c0 = (rhs, z, z, rhs, z)
            f = jax.vmap(lambda o, fc, c: qp._iterate(o, fc, st.d["g"], l, u, rho_v, c, 25, jnp.inf))
            r["admm x25"] = timed(f, (ops_b, fac, c0), a.reps)
        if "qp" in a.what:
            g = jnp.broadcast_to(st.d["g"], (L, sqp.sizes[0]))
            solve = jax.vmap(lambda h, gg, a_: qp.solve(h, gg, a_, l, u))
            out = jax.jit(solve)(hb, g, ab)
            r["qp solve"] = timed(solve, (hb, g, ab), max(3, a.reps // 5))
            print(f"lanes {L}: qp iterations {np.asarray(out.iterations)[:4]}, status {np.asarray(out.status)[:4]}")
        for k, v in r.items():
            print(f"lanes {L:>5}  {k:<20} {v * 1e3:10.3f} ms", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
