"""QP back-end "jax": OSQP's algorithm (Stellato et al. 2020) written in JAX, for jit and vmap.

min ½ xᵀPx + qᵀx  s.t.  l ≤ Ax ≤ u.  ADMM on the splitting z = Ax with the reduced KKT system
(P + σI + AᵀRA) x̃ = σx − q + Aᵀ(Rz − y) factored once per ρ (dense, or the block-banded
factorisation of a transcription); over-relaxation α; ρ per row (×10³ on equalities) adapted
from the ratio of the scaled residuals; termination on the primal/dual residuals; primal and
dual infeasibility certificates from successive iterates; and polishing: the equality QP on
the active set guessed from the duals, solved with a δ-regularised KKT plus iterative
refinement, kept when it is at least as accurate.  Statuses are data (int codes, `STATUS`).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .coo import COO
from .kkt_dense import DenseKKT

SOLVED, INACCURATE, INFEASIBLE, UNBOUNDED, FAILED = range(5)
STATUS = ("solved", "inaccurate", "infeasible", "unbounded", "failed")
DEFAULTS = dict(rho=0.1, sigma=1e-6, alpha=1.6, eps_abs=1e-6, eps_rel=1e-6, eps_pinf=1e-6, eps_dinf=1e-6,
                max_iter=4000, check=25, adapt_tol=5.0, polish=True, delta=1e-6, refine=3, rho_eq=1e3)
RHO_MIN, RHO_MAX, BIG = 1e-6, 1e6, 1e20


class QPOut(NamedTuple):
    x: jax.Array
    y: jax.Array
    status: jax.Array        # index into STATUS
    iterations: jax.Array
    polished: jax.Array
    prim_res: jax.Array
    dual_res: jax.Array


class _State(NamedTuple):
    x: jax.Array
    z: jax.Array
    y: jax.Array
    dx: jax.Array
    dy: jax.Array
    rho: jax.Array
    fac: tuple
    it: jax.Array
    status: jax.Array        # −1 while running


class JaxQP:
    """One QP family: fixed patterns of P (upper triangle) and A, and a KKT factorisation (`kkt`)."""

    def __init__(self, P: COO, A: COO, kkt=None, **settings):
        self.P, self.A = P, A
        self.kkt = kkt if kkt is not None else DenseKKT(P, A)
        self.o = {**DEFAULTS, **settings}

    # --- pieces ---------------------------------------------------------------------------
    def _rho_vec(self, rho, l, u):
        eq = jnp.abs(u - l) < 1e-4
        free = (l <= -BIG) & (u >= BIG)
        return jnp.where(free, RHO_MIN, jnp.where(eq, self.o["rho_eq"] * rho, rho))

    def _residuals(self, pd, q, ad, x, z, y):
        Ax, Px, Aty = self.A.matvec(ad, x), self.P.matvec(pd, x), self.A.rmatvec(ad, y)
        inf = lambda v: jnp.max(jnp.abs(v), initial=0.0)
        rp, rd = inf(Ax - z), inf(Px + q + Aty)
        sp = jnp.maximum(inf(Ax), inf(z))
        sd = jnp.maximum(jnp.maximum(inf(Px), inf(Aty)), inf(q))
        return rp, rd, sp, sd

    def _certificates(self, pd, q, ad, l, u, dx, dy):
        o, inf = self.o, lambda v: jnp.max(jnp.abs(v), initial=0.0)
        ndy, ndx = inf(dy), inf(dx)
        lf, uf = l > -BIG, u < BIG
        support = jnp.sum(jnp.where(uf, u, 0.0) * jnp.maximum(dy, 0) + jnp.where(lf, l, 0.0) * jnp.minimum(dy, 0))
        outward = jnp.max(jnp.where(uf, 0.0, jnp.maximum(dy, 0)) + jnp.where(lf, 0.0, jnp.maximum(-dy, 0)), initial=0.0)
        pinf = ((ndy > 0) & (inf(self.A.rmatvec(ad, dy)) <= o["eps_pinf"] * ndy)
                & (support < -o["eps_pinf"] * ndy) & (outward <= o["eps_pinf"] * ndy))
        Adx = self.A.matvec(ad, dx)
        e = o["eps_dinf"] * ndx
        ok_rows = jnp.all(jnp.where(uf, Adx <= e, True) & jnp.where(lf, Adx >= -e, True))
        dinf = ((ndx > 0) & (inf(self.P.matvec(pd, dx)) <= e) & (jnp.dot(q, dx) < -e) & ok_rows)
        return pinf, dinf

    def _iterate(self, pd, q, ad, l, u, rho_v, st: _State, n_iter):
        o = self.o
        sig, alpha = o["sigma"], o["alpha"]

        def one(_, c):
            x, z, y, _, _ = c
            xt = self.kkt.solve(st.fac, sig * x - q + self.A.rmatvec(ad, rho_v * z - y))
            zt = self.A.matvec(ad, xt)
            xn = alpha * xt + (1 - alpha) * x
            v = alpha * zt + (1 - alpha) * z
            zn = jnp.clip(v + y / rho_v, l, u)
            yn = y + rho_v * (v - zn)
            return xn, zn, yn, xn - x, yn - y

        return jax.lax.fori_loop(0, n_iter, one, (st.x, st.z, st.y, st.dx, st.dy))

    # --- the solver -------------------------------------------------------------------------
    def solve(self, p_data, q, a_data, l, u, x0=None, y0=None) -> QPOut:
        """Solve one QP (pure JAX: jit and vmap apply); x0, y0 warm-start."""
        o = self.o
        n, m = self.P.shape[0], self.A.shape[0]
        dt = q.dtype
        l = jnp.clip(l, -BIG, BIG)
        u = jnp.clip(u, -BIG, BIG)
        x = jnp.zeros(n, dt) if x0 is None else x0
        y = jnp.zeros(m, dt) if y0 is None else y0
        z = jnp.clip(self.A.matvec(a_data, x), l, u)
        rho0 = jnp.asarray(o["rho"], dt)
        fac0, ok0 = self.kkt.factor(p_data, a_data, self._rho_vec(rho0, l, u), o["sigma"])
        st = _State(x, z, y, jnp.zeros(n, dt), jnp.zeros(m, dt), rho0, fac0, jnp.zeros((), jnp.int32),
                    jnp.where(ok0, -1, FAILED).astype(jnp.int32))

        def cond(st):
            return st.status < 0

        def body(st):
            rho_v = self._rho_vec(st.rho, l, u)
            x, z, y, dx, dy = self._iterate(p_data, q, a_data, l, u, rho_v, st, o["check"])
            it = st.it + o["check"]
            rp, rd, sp, sd = self._residuals(p_data, q, a_data, x, z, y)
            done = (rp <= o["eps_abs"] + o["eps_rel"] * sp) & (rd <= o["eps_abs"] + o["eps_rel"] * sd)
            pinf, dinf = self._certificates(p_data, q, a_data, l, u, dx, dy)
            finite = jnp.all(jnp.isfinite(x)) & jnp.all(jnp.isfinite(y))
            status = jnp.where(~finite, FAILED, jnp.where(done, SOLVED, jnp.where(
                pinf, INFEASIBLE, jnp.where(dinf, UNBOUNDED, jnp.where(it >= o["max_iter"], INACCURATE, -1)))))
            ratio = jnp.sqrt((rp / jnp.maximum(sp, 1e-30)) / jnp.maximum(rd / jnp.maximum(sd, 1e-30), 1e-30))
            rho_new = jnp.clip(st.rho * ratio, RHO_MIN, RHO_MAX)
            change = (rho_new > o["adapt_tol"] * st.rho) | (rho_new < st.rho / o["adapt_tol"])
            rho = jnp.where(change & (status < 0), rho_new, st.rho)
            fac = jax.lax.cond(change & (status < 0),
                               lambda: self.kkt.factor(p_data, a_data, self._rho_vec(rho, l, u), o["sigma"])[0],
                               lambda: st.fac)
            return _State(x, z, y, dx, dy, rho, fac, it, status.astype(jnp.int32))

        st = jax.lax.while_loop(cond, body, st)
        rp, rd, _, _ = self._residuals(p_data, q, a_data, st.x, st.z, st.y)
        out = QPOut(st.x, st.y, st.status, st.it, jnp.zeros((), bool), rp, rd)
        if o["polish"]:
            out = self._polish(p_data, q, a_data, l, u, st, out)
        return out

    def _polish(self, pd, q, ad, l, u, st: _State, out: QPOut) -> QPOut:
        """The equality QP on the active set guessed from (z, y), regularised by δ and refined."""
        o = self.o
        lower = st.z - l < -st.y
        upper = u - st.z < st.y
        active = lower | upper
        b = jnp.where(upper, u, l)
        delta = o["delta"]
        w = jnp.where(active, 1.0 / delta, 0.0)
        fac, ok = self.kkt.factor(pd, ad, w, delta)

        def kkt_solve(r1, r2):                  # [P+δI, A_Wᵀ; A_W, −δI][dx; dy] = [r1; r2]
            dx = self.kkt.solve(fac, r1 + self.A.rmatvec(ad, w * r2))
            return dx, jnp.where(active, (self.A.matvec(ad, dx) - r2) / delta, 0.0)

        x, y = kkt_solve(-q, b)
        for _ in range(o["refine"]):
            r1 = -q - self.P.matvec(pd, x) - self.A.rmatvec(ad, y)
            r2 = jnp.where(active, b - self.A.matvec(ad, x), 0.0)
            ddx, ddy = kkt_solve(r1, r2)
            x, y = x + ddx, y + ddy
        z = jnp.clip(self.A.matvec(ad, x), l, u)
        rp, rd, _, _ = self._residuals(pd, q, ad, x, z, y)
        signs = jnp.all(jnp.where(upper & ~lower, y >= -1e-9, True) & jnp.where(lower & ~upper, y <= 1e-9, True))
        good = (ok & signs & (out.status == SOLVED) & jnp.isfinite(rp) & jnp.isfinite(rd)
                & (rp <= jnp.maximum(out.prim_res, o["eps_abs"])) & (rd <= jnp.maximum(out.dual_res, o["eps_abs"])))
        pick = lambda a, b_: jnp.where(good, a, b_)
        return QPOut(pick(x, out.x), pick(y, out.y), out.status, out.iterations, good,
                     pick(rp, out.prim_res), pick(rd, out.dual_res))
