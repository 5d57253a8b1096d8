"""QP back-end "ipm": a primal–dual interior-point method (Mehrotra predictor–corrector) in JAX, for jit and vmap.

min ½ xᵀ(P + δI)x + qᵀx  s.t.  l ≤ Ax ≤ u; rows with l = u are equalities.  Each finite side of an
inequality row gets a slack s ≥ 0 and a dual z ≥ 0.  The Newton system, reduced to x, is

    M = P + δI + Aᵀ diag(w) A,   w = 1/ε on equality rows,  w = z_u/s_u + z_l/s_l on inequality rows,

the form `kkt.factor` factorises (block-banded over the knots for a transcription): one factorisation an
iteration serves the predictor, the corrector and one step of iterative refinement that removes the
regularisation ε of the equality rows.  One step length for primal and dual (fraction to the boundary
0.99).  The iterations stop when the scaled residuals and the complementarity gap are below ``eps``, or at
``max_iter`` (a fixed budget: ≈ 10–25 iterations on a transcription's QPs, nearly the same for every
member of a vmapped batch).  No infeasibility certificate: a QP that does not converge in the budget
reports "inaccurate" and the caller decides (the SQP then solves its elastic QP).  δ is the caller's:
M is positive definite for every w ≥ 0 once P + δI + A_Eᵀ A_E/ε is (`equality_weights`).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from solvers.qp_jax import FAILED, INACCURATE, SOLVED, QPOut

EPS = 1e-8                 # regularisation of the equality rows
TAU = 0.99                 # fraction to the boundary
BIG = 1e19                 # |bound| at or beyond which a side is absent


def equalities(l, u):
    """(m,) bool: the rows with l = u (to rounding)."""
    scale = 1.0 + jnp.abs(jnp.where(jnp.isfinite(u), u, 0.0)) + jnp.abs(jnp.where(jnp.isfinite(l), l, 0.0))
    return (jnp.abs(l) < BIG) & (jnp.abs(u) < BIG) & (u - l <= 1e-12 * scale)


def equality_weights(l, u):
    """(m,): w of M with every inequality inactive (1/ε on the equality rows, 0 elsewhere)."""
    return jnp.where(equalities(l, u), 1.0 / EPS, 0.0)


class _Iterate(NamedTuple):
    x: jax.Array
    y: jax.Array             # equality rows' multipliers
    zu: jax.Array
    zl: jax.Array
    su: jax.Array
    sl: jax.Array
    it: jax.Array
    status: jax.Array        # −1 while running


class IPMQP:
    """The interior-point QP on one KKT layout (`DenseKKT` or `BlockKKT`); `solve` is pure."""

    def __init__(self, kkt, eps=1e-9, max_iter=40):
        self.kkt, self.eps, self.max_iter = kkt, eps, max_iter

    def solve(self, ops, delta, q, l, u, active=True) -> QPOut:
        """The QP of `ops` (P, A), shift δ, gradient q (n,), bounds l, u (m,); ``active=False`` skips it."""
        k = self.kkt
        eq = equalities(l, u)
        fu = ~eq & (u < BIG)
        fl = ~eq & (l > -BIG)
        b = jnp.where(eq, u, 0.0)
        uu, ll = jnp.where(fu, u, 0.0), jnp.where(fl, l, 0.0)
        nc = jnp.maximum(jnp.sum(fu) + jnp.sum(fl), 1)
        qn = 1.0 + jnp.max(jnp.abs(q), initial=0.0)
        bn = 1.0 + jnp.max(jnp.abs(jnp.concatenate([b, uu, ll])), initial=0.0)
        n, m = q.shape[0], l.shape[0]

        def residuals(it: _Iterate):
            r = k.amv(ops, it.x)
            v = jnp.where(eq, it.y, it.zu - it.zl)
            rd = k.pmv(ops, it.x) + delta * it.x + q + k.armv(ops, v)
            return r, (rd, jnp.where(eq, r - b, 0.0), jnp.where(fu, r + it.su - uu, 0.0),
                       jnp.where(fl, -r + it.sl + ll, 0.0))

        def direction(fac, it, wu, wl, w, res, rcu, rcl):
            """The Newton step for the residuals res = (r_d, r_E, r_u, r_l) and complementarity (r_cu, r_cl)."""
            rd, re, ru, rl = res
            c = jnp.where(eq, re / EPS, jnp.where(fu, wu * ru - rcu / it.su, 0.0) - jnp.where(fl, wl * rl - rcl / it.sl, 0.0))
            dx = k.solve(fac, -rd - k.armv(ops, c))
            adx = k.amv(ops, dx)
            dy = jnp.where(eq, (adx + re) / EPS, 0.0)
            dzu = jnp.where(fu, wu * (adx + ru) - rcu / it.su, 0.0)
            dzl = jnp.where(fl, wl * (rl - adx) - rcl / it.sl, 0.0)
            dsu = jnp.where(fu, -ru - adx, 0.0)
            dsl = jnp.where(fl, adx - rl, 0.0)
            return dx, dy, dzu, dzl, dsu, dsl

        def refined(fac, it, wu, wl, w, res, rcu, rcl):
            """The direction, then one refinement step against the system without ε."""
            dx, dy, dzu, dzl, dsu, dsl = d = direction(fac, it, wu, wl, w, res, rcu, rcl)
            ed = k.pmv(ops, dx) + delta * dx + k.armv(ops, jnp.where(eq, dy, dzu - dzl)) + res[0]
            ee = jnp.where(eq, k.amv(ops, dx) + res[1], 0.0)
            zero = jnp.zeros(m, q.dtype)
            corr = direction(fac, it, wu, wl, w, (ed, ee, zero, zero), zero, zero)
            return tuple(a + c for a, c in zip(d, corr))

        def step_to_boundary(v, dv, mask):
            ratio = jnp.where(mask & (dv < 0), -v / jnp.where(dv < 0, dv, -1.0), jnp.inf)
            return jnp.min(ratio, initial=jnp.inf)

        def longest(it, d):
            _, _, dzu, dzl, dsu, dsl = d
            return jnp.minimum(jnp.minimum(step_to_boundary(it.su, dsu, fu), step_to_boundary(it.sl, dsl, fl)),
                               jnp.minimum(step_to_boundary(it.zu, dzu, fu), step_to_boundary(it.zl, dzl, fl)))

        def converged(it, res):
            rd, re, ru, rl = res
            inf = lambda v: jnp.max(jnp.abs(v), initial=0.0)
            mu = (jnp.sum(jnp.where(fu, it.su * it.zu, 0.0)) + jnp.sum(jnp.where(fl, it.sl * it.zl, 0.0))) / nc
            prim = jnp.maximum(jnp.maximum(inf(re), inf(ru)), inf(rl))
            return (inf(rd) <= self.eps * qn) & (prim <= self.eps * bn) & (mu <= self.eps * qn), mu

        def body(it: _Iterate):
            _, res = residuals(it)
            _, mu = converged(it, res)
            wu = jnp.where(fu, it.zu / it.su, 0.0)
            wl = jnp.where(fl, it.zl / it.sl, 0.0)
            w = jnp.where(eq, 1.0 / EPS, wu + wl)
            fac, ok = k.factor(ops, w, delta)
            cu, cl = jnp.where(fu, it.su * it.zu, 0.0), jnp.where(fl, it.sl * it.zl, 0.0)
            aff = direction(fac, it, wu, wl, w, res, cu, cl)
            a_aff = jnp.minimum(1.0, longest(it, aff))
            _, _, dzu, dzl, dsu, dsl = aff
            mu_aff = (jnp.sum(jnp.where(fu, (it.su + a_aff * dsu) * (it.zu + a_aff * dzu), 0.0))
                      + jnp.sum(jnp.where(fl, (it.sl + a_aff * dsl) * (it.zl + a_aff * dzl), 0.0))) / nc
            sigma = jnp.clip(mu_aff / jnp.maximum(mu, 1e-300), 0.0, 1.0) ** 3
            rcu = jnp.where(fu, cu + dsu * dzu - sigma * mu, 0.0)
            rcl = jnp.where(fl, cl + dsl * dzl - sigma * mu, 0.0)
            d = refined(fac, it, wu, wl, w, res, rcu, rcl)
            alpha = jnp.minimum(1.0, TAU * longest(it, d))
            dx, dy, dzu, dzl, dsu, dsl = d
            nxt = _Iterate(it.x + alpha * dx, it.y + alpha * dy, it.zu + alpha * dzu, it.zl + alpha * dzl,
                           it.su + alpha * dsu, it.sl + alpha * dsl, it.it + 1, it.status)
            done, _ = converged(nxt, residuals(nxt)[1])
            finite = ok & jnp.all(jnp.isfinite(nxt.x)) & jnp.all(jnp.isfinite(nxt.y))
            status = jnp.where(~finite, FAILED, jnp.where(done, SOLVED, jnp.where(nxt.it >= self.max_iter, INACCURATE, -1)))
            nxt = jax.tree_util.tree_map(lambda a, b_: jnp.where(finite, a, b_), nxt, it)
            return nxt._replace(it=it.it + 1, status=status.astype(jnp.int32))

        x = jnp.zeros(n, q.dtype)
        r = k.amv(ops, x)
        one = jnp.ones(m, q.dtype)
        su = jnp.where(fu, jnp.maximum(uu - r, 1.0), 1.0)
        sl = jnp.where(fl, jnp.maximum(r - ll, 1.0), 1.0)
        it = _Iterate(x, jnp.zeros(m, q.dtype), jnp.where(fu, one, 0.0), jnp.where(fl, one, 0.0), su, sl,
                      jnp.zeros((), jnp.int32), jnp.where(active, -1, INACCURATE).astype(jnp.int32))
        it = jax.lax.while_loop(lambda it: it.status < 0, body, it)
        r, (rd, re, ru, rl) = residuals(it)
        inf = lambda v: jnp.max(jnp.abs(v), initial=0.0)
        return QPOut(it.x, jnp.where(eq, it.y, it.zu - it.zl), it.status, it.it, jnp.zeros((), bool),
                     jnp.maximum(jnp.maximum(inf(re), inf(ru)), inf(rl)), inf(rd))
