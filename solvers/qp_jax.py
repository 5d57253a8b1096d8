"""QP back-end "jax": OSQP's algorithm (Stellato et al. 2020) written in JAX, for jit and vmap.

min ½ xᵀPx + qᵀx  s.t.  l ≤ Ax ≤ u.  ADMM on the splitting z = Ax with the reduced KKT system
(P + σI + AᵀRA) x̃ = σx − q + Aᵀ(Rz − y) factored once per ρ (dense, or the block-banded
factorisation of a transcription); over-relaxation α; ρ per row (×10³ on equalities) adapted
from the ratio of the scaled residuals; termination on the primal/dual residuals; primal and
dual infeasibility certificates from successive iterates; and polishing: the equality QP on
the active set guessed from the duals, solved with a δ-regularised KKT plus iterative
refinement, kept when it is at least as accurate.  Statuses are data (int codes, `STATUS`).
With a finite `penalty` ν the constraints become the elastic penalty ν·dist₁(Ax, [l, u]):
only the z-update changes (the prox of that penalty instead of the projection), so the SQP's
elastic subproblem needs no slack variables.  With ``inverse`` the ADMM iterations multiply by M⁻¹,
formed from the factor once per ρ (for GPUs); a refactorisation is a branch that a vmapped batch
takes only when some member's ρ changed (`solvers.lanes`).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from solvers.coo import COO
from solvers.kkt_dense import DenseKKT
from solvers.lanes import when

SOLVED, INACCURATE, INFEASIBLE, UNBOUNDED, FAILED = range(5)
STATUS = ("solved", "inaccurate", "infeasible", "unbounded", "failed")
DEFAULTS = dict(rho=0.1, sigma=1e-6, alpha=1.6, eps_abs=1e-6, eps_rel=1e-6, eps_pinf=1e-6, eps_dinf=1e-6,
                max_iter=4000, check=25, adapt_tol=5.0, polish=True, delta=1e-6, refine=3, rho_eq=1e3,
                scaling=10, inverse=False)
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
    fac: tuple              # (factor, stale)
    it: jax.Array
    status: jax.Array        # −1 while running


def _measures(Ax, Px, Aty, z, q):
    """(‖Ax − z‖∞, ‖Px + q + Aᵀy‖∞) and the norms OSQP scales them by."""
    inf = lambda v: jnp.max(jnp.abs(v), initial=0.0)
    return (inf(Ax - z), inf(Px + q + Aty), jnp.maximum(inf(Ax), inf(z)),
            jnp.maximum(jnp.maximum(inf(Px), inf(Aty)), inf(q)))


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

    def _equilibrate(self, ops, q):
        """Ruiz equilibration (as OSQP): d, e, c with the columns of [cDPD; EAD] and rows of EAD near unit norm."""
        k = self.kkt
        n, m = self.P.shape[0], self.A.shape[0]
        inv_sqrt = lambda v: jnp.where(v < 1e-4, 1.0, 1.0 / jnp.sqrt(jnp.clip(v, 1e-4, 1e4)))

        def body(_, c):
            d, e = c
            cols, rows = k.absmax(k.scale(ops, d, e, 1.0))
            return d * inv_sqrt(cols), e * inv_sqrt(rows)

        d, e = jax.lax.fori_loop(0, self.o["scaling"], body, (jnp.ones(n, q.dtype), jnp.ones(m, q.dtype)))
        cols, _ = k.absmax(k.scale(ops, d, e, 1.0))
        cost = jnp.maximum(jnp.mean(cols), jnp.max(jnp.abs(d * q), initial=0.0))
        return d, e, 1.0 / jnp.clip(cost, 1e-4, 1e4)

    def _residuals(self, ops, q, x, z, y, unscale, scaled=False):
        """Primal/dual residuals and their scales in the problem's own units (and, with
        ``scaled``, also in the equilibrated units, from the same three products)."""
        k = self.kkt
        d, e, c = unscale
        Ax, Px, Aty = k.amv(ops, x), k.pmv(ops, x), k.armv(ops, y)
        own = _measures(Ax / e, Px / (c * d), Aty / (c * d), z / e, q / (c * d))
        return (own, _measures(Ax, Px, Aty, z, q)) if scaled else own

    def _certificates(self, ops, q, l, u, dx, dy, unscale):
        o, k, inf = self.o, self.kkt, lambda v: jnp.max(jnp.abs(v), initial=0.0)
        d, e, c = unscale
        ndy, ndx = inf(e * dy / c), inf(d * dx)
        lf, uf = l > -BIG, u < BIG
        support = jnp.sum(jnp.where(uf, u, 0.0) * jnp.maximum(dy, 0) + jnp.where(lf, l, 0.0) * jnp.minimum(dy, 0))
        outward = jnp.max(jnp.where(uf, 0.0, jnp.maximum(dy, 0)) + jnp.where(lf, 0.0, jnp.maximum(-dy, 0)), initial=0.0)
        l, u = l / e, u / e                                  # back to the problem's units
        dy = e * dy / c
        pinf = ((ndy > 0) & (inf(k.armv(ops, dy * c / e) / (c * d)) <= o["eps_pinf"] * ndy)
                & (support < -o["eps_pinf"] * ndy) & (outward <= o["eps_pinf"] * ndy))
        Adx = k.amv(ops, dx) / e
        tol = o["eps_dinf"] * ndx
        ok_rows = jnp.all(jnp.where(uf, Adx <= tol, True) & jnp.where(lf, Adx >= -tol, True))
        dinf = ((ndx > 0) & (inf(k.pmv(ops, dx) / (c * d)) <= tol) & (jnp.dot(q, dx) / c < -tol) & ok_rows)
        return pinf, dinf

    def _iterate(self, ops, fac, q, l, u, rho_v, c, n_iter, penalty):
        o, k = self.o, self.kkt
        sig, alpha = o["sigma"], o["alpha"]

        def one(_, c):
            x, z, y, _, _ = c
            rhs = sig * x - q + k.armv(ops, rho_v * z - y)
            xt = fac @ rhs if o["inverse"] else k.solve(fac, rhs)
            zt = k.amv(ops, xt)
            xn = alpha * xt + (1 - alpha) * x
            v = alpha * zt + (1 - alpha) * z
            w = v + y / rho_v
            zn = jnp.where(w > u, jnp.maximum(u, w - penalty / rho_v),
                           jnp.where(w < l, jnp.minimum(l, w + penalty / rho_v), w))
            yn = y + rho_v * (v - zn)
            return xn, zn, yn, xn - x, yn - y

        return jax.lax.fori_loop(0, n_iter, one, c)

    def _admm_factor(self, ops, rho_v, dtype):
        """(factor, ok) of the ADMM system for ρ per row; with ``inverse``, the factor is M⁻¹ itself
        (one matrix-vector product an iteration instead of the factor's sequential solve)."""
        k = self.kkt
        fac, ok = k.factor(ops, rho_v, self.o["sigma"])
        if self.o["inverse"]:
            eye = jnp.eye(self.P.shape[0], dtype=dtype)
            fac = jax.vmap(lambda e: k.solve(fac, e), in_axes=1, out_axes=1)(eye)
        return fac, ok

    # --- the solver -------------------------------------------------------------------------
    def solve(self, p_data, q, a_data, l, u, x0=None, y0=None, penalty=jnp.inf, active=True) -> QPOut:
        """Solve one QP (pure JAX: jit and vmap apply); x0, y0 warm-start; a finite penalty: elastic.

        ``active=False`` skips the iterations (status "inaccurate"), so that a vmapped caller
        only pays for the members that need a QP."""
        o, k = self.o, self.kkt
        n, m = self.P.shape[0], self.A.shape[0]
        dt = q.dtype
        l = jnp.clip(l, -BIG, BIG)
        u = jnp.clip(u, -BIG, BIG)
        ops = k.ops(p_data, a_data)
        if o["scaling"]:
            un = self._equilibrate(ops, q)
        else:
            un = (jnp.ones(n, dt), jnp.ones(m, dt), jnp.ones((), dt))
        d_, e_, c_ = un
        ops = k.scale(ops, d_, e_, c_)
        q = c_ * d_ * q
        l = jnp.where(l <= -BIG, -BIG, jnp.clip(e_ * l, -BIG, BIG))
        u = jnp.where(u >= BIG, BIG, jnp.clip(e_ * u, -BIG, BIG))
        penalty = c_ * penalty / e_
        x = jnp.zeros(n, dt) if x0 is None else x0 / d_
        y = jnp.zeros(m, dt) if y0 is None else c_ * y0 / e_
        z = jnp.clip(k.amv(ops, x), l, u)
        rho0 = jnp.asarray(o["rho"], dt)
        fac0 = jax.eval_shape(lambda: self._admm_factor(ops, self._rho_vec(rho0, l, u), dt)[0])
        fac0 = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), fac0)
        st = _State(x, z, y, jnp.zeros(n, dt), jnp.zeros(m, dt), rho0, fac0, jnp.zeros((), jnp.int32),
                    jnp.where(active, -1, INACCURATE).astype(jnp.int32))
        st = st._replace(fac=(st.fac, jnp.ones((), bool)))       # (factor, stale?)

        def body(st):
            fac, stale = st.fac
            rho_v = self._rho_vec(st.rho, l, u)
            fac, ok = when(stale, lambda: self._admm_factor(ops, rho_v, dt), (fac, jnp.ones((), bool)))
            x, z, y, dx, dy = self._iterate(ops, fac, q, l, u, rho_v, (st.x, st.z, st.y, st.dx, st.dy),
                                            o["check"], penalty)
            it = st.it + o["check"]
            (rp, rd, sp, sd), (srp, srd, ssp, ssd) = self._residuals(ops, q, x, z, y, un, scaled=True)
            done = (rp <= o["eps_abs"] + o["eps_rel"] * sp) & (rd <= o["eps_abs"] + o["eps_rel"] * sd)
            pinf, dinf = self._certificates(ops, q, l, u, dx, dy, un)
            pinf = pinf & jnp.all(jnp.isinf(penalty))
            finite = ok & jnp.all(jnp.isfinite(x)) & jnp.all(jnp.isfinite(y))
            status = jnp.where(~finite, FAILED, jnp.where(done, SOLVED, jnp.where(
                pinf, INFEASIBLE, jnp.where(dinf, UNBOUNDED, jnp.where(it >= o["max_iter"], INACCURATE, -1)))))
            ratio = jnp.sqrt((srp / jnp.maximum(ssp, 1e-30)) / jnp.maximum(srd / jnp.maximum(ssd, 1e-30), 1e-30))
            rho_new = jnp.clip(st.rho * ratio, RHO_MIN, RHO_MAX)
            change = ((rho_new > o["adapt_tol"] * st.rho) | (rho_new < st.rho / o["adapt_tol"])) & (status < 0)
            return _State(x, z, y, dx, dy, jnp.where(change, rho_new, st.rho), (fac, change), it,
                          status.astype(jnp.int32))

        st = jax.lax.while_loop(lambda st: st.status < 0, body, st)
        rp, rd, _, _ = self._residuals(ops, q, st.x, st.z, st.y, un)
        out = QPOut(st.x, st.y, st.status, st.it, jnp.zeros((), bool), rp, rd)
        if o["polish"]:
            out = self._polish(ops, q, l, u, st, out, jnp.all(jnp.isinf(penalty)), un)
        return out._replace(x=d_ * out.x, y=e_ * out.y / c_)

    def _polish(self, ops, q, l, u, st: _State, out: QPOut, allowed, un) -> QPOut:
        """The equality QP on the active set guessed from (z, y), regularised by δ and refined."""
        o, k = self.o, self.kkt
        lower = st.z - l < -st.y
        upper = u - st.z < st.y
        active = lower | upper
        b = jnp.where(upper, u, l)
        delta = o["delta"]
        w = jnp.where(active, 1.0 / delta, 0.0)
        fac, ok = k.factor(ops, w, delta)

        def kkt_solve(r1, r2):                  # [P+δI, A_Wᵀ; A_W, −δI][dx; dy] = [r1; r2]
            dx = k.solve(fac, r1 + k.armv(ops, w * r2))
            return dx, jnp.where(active, (k.amv(ops, dx) - r2) / delta, 0.0)

        def refine(_, c):
            x, y = c
            r1 = -q - k.pmv(ops, x) - k.armv(ops, y)
            r2 = jnp.where(active, b - k.amv(ops, x), 0.0)
            ddx, ddy = kkt_solve(r1, r2)
            return x + ddx, y + ddy

        x, y = jax.lax.fori_loop(0, o["refine"], refine, kkt_solve(-q, b))
        z = jnp.clip(k.amv(ops, x), l, u)
        rp, rd, _, _ = self._residuals(ops, q, x, z, y, un)
        signs = jnp.all(jnp.where(upper & ~lower, y >= -1e-9, True) & jnp.where(lower & ~upper, y <= 1e-9, True))
        good = (allowed & ok & signs & (out.status == SOLVED) & jnp.isfinite(rp) & jnp.isfinite(rd)
                & (rp <= jnp.maximum(out.prim_res, o["eps_abs"])) & (rd <= jnp.maximum(out.dual_res, o["eps_abs"])))
        pick = lambda a, b_: jnp.where(good, a, b_)
        return QPOut(pick(x, out.x), pick(y, out.y), out.status, out.iterations, good,
                     pick(rp, out.prim_res), pick(rd, out.dual_res))
