"""The exact-Hessian QP step on a working set, in JAX (the traced twin of `solvers.active_set`).

On the working set W (equalities plus the active inequalities), solve

    [H + δI   A_Wᵀ] [d]   [−g ]
    [A_W      −εI ] [y] = [ b_W]

through its Schur complement H + δI + A_WᵀA_W/ε, whose Cholesky factor exists exactly when the
KKT matrix has the inertia (n, |W|) (Haynsworth); δ climbs a ladder until it does (inertia
control).  Iterative refinement removes ε.  Rows outside W must hold and multipliers must have
the right sign; one row is added or dropped per round until both do, or the step is refused.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

EPS = 1e-8
DELTA_MIN, DELTA_FIRST, DELTA_MAX = 1e-8, 1e-4, 1e10


class Exact(NamedTuple):
    dx: jax.Array
    y: jax.Array
    upper: jax.Array
    lower: jax.Array
    ok: jax.Array
    delta: jax.Array


def factor_ladder(kkt, ops, w, delta0, floor=0.0, active=True):
    """(factor, δ, ok) of P + δI + Aᵀdiag(w)A for the smallest δ ≥ floor on the ladder that factors."""
    start = jnp.maximum(floor, delta0 / 3.0)
    shape = jax.eval_shape(lambda: kkt.factor(ops, w, start)[0])
    fac = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shape)

    def cond(c):
        delta, _, ok, first = c
        return active & ~ok & (delta <= DELTA_MAX)

    def body(c):
        delta, _, _, first = c
        delta = jnp.where(first, start, jnp.where(delta < DELTA_FIRST, DELTA_FIRST, delta * 8.0))
        fac, ok = kkt.factor(ops, w, jnp.maximum(delta, DELTA_MIN))
        return delta, fac, ok, jnp.zeros((), bool)

    delta, fac, ok, _ = jax.lax.while_loop(cond, body, (start, fac, jnp.zeros((), bool), jnp.ones((), bool)))
    return fac, jnp.maximum(delta, DELTA_MIN), ok


class ExactStep:
    def __init__(self, kkt, eq_rows, rounds=40, refine=3, consistency=1e-3):
        self.kkt = kkt
        self.eq_rows = jnp.asarray(eq_rows)
        self.rounds, self.refine, self.consistency = rounds, refine, consistency
        self.tol = 1e-3

    @staticmethod
    def _scale(l, u):
        fl, fu = jnp.isfinite(l), jnp.isfinite(u)
        return 1.0 + jnp.abs(jnp.where(fu, u, 0.0)) + jnp.abs(jnp.where(fl, l, 0.0)), fl, fu

    def guess(self, ops, l, u, x, y):
        """A working set (upper, lower masks) from an approximate primal-dual QP solution."""
        ax = self.kkt.amv(ops, x)
        scale, fl, fu = self._scale(l, u)
        upper = fu & (u - ax <= self.tol * scale) & (y > -1e-6)
        lower = fl & (ax - l <= self.tol * scale) & (y < 1e-6) & ~upper
        return upper, lower

    def _kkt_solve(self, ops, g, b, W, delta0, floor):
        k = self.kkt
        w = jnp.where(W, 1.0 / EPS, 0.0)
        fac, delta, ok = factor_ladder(k, ops, w, delta0, floor)

        def reg(r1, r2):
            dx = k.solve(fac, r1 + k.armv(ops, w * r2))
            return dx, jnp.where(W, (k.amv(ops, dx) - r2) / EPS, 0.0)

        def refine(_, c):
            x, y = c
            r1 = -g - k.pmv(ops, x) - delta * x - k.armv(ops, y)
            r2 = jnp.where(W, b - k.amv(ops, x), 0.0)
            ddx, ddy = reg(r1, r2)
            return x + ddx, y + ddy

        x, y = jax.lax.fori_loop(0, self.refine, refine, reg(-g, b))
        return x, y, delta, ok

    def __call__(self, ops, g, l, u, upper, lower, delta0, active=True, floor=0.0):
        """The step on the working set (upper, lower) of the QP whose P and A are in `ops`;
        δ ≥ floor damps it (Levenberg–Marquardt) where full steps were rejected."""
        scale, fl, fu = self._scale(l, u)
        eq = self.eq_rows | (fl & fu & (u - l <= 1e-12 * scale))
        upper = upper & ~eq & fu
        lower = lower & ~eq & fl & ~upper
        n, m = g.shape[0], l.shape[0]

        def body(c):
            upper, lower, _, _, delta, k, _ = c
            W = eq | upper | lower
            b = jnp.where(W, jnp.where(eq | upper, u, l), 0.0)
            x, y, delta, okf = self._kkt_solve(ops, g, b, W, delta, floor)
            r = self.kkt.amv(ops, x)
            consistent = jnp.max(jnp.where(W, jnp.abs(r - b) / scale, 0.0), initial=0.0) <= self.consistency
            finite = jnp.all(jnp.isfinite(x)) & jnp.all(jnp.isfinite(y))
            over = jnp.where(fu & ~eq & ~upper, (r - jnp.where(fu, u, 0.0)) / scale, 0.0)
            under = jnp.where(fl & ~eq & ~lower, (jnp.where(fl, l, 0.0) - r) / scale, 0.0)
            ko, ku = jnp.argmax(over), jnp.argmax(under)
            worst = jnp.maximum(over[ko], under[ku])
            add = worst > 1e-9
            wrong = jnp.where(upper, -y, 0.0) + jnp.where(lower, y, 0.0)
            kw = jnp.argmax(wrong)
            drop = ~add & (wrong[kw] > 1e-9 * jnp.maximum(1.0, jnp.max(jnp.abs(y), initial=0.0)))
            up_add = add & (over[ko] >= under[ku])
            upper2 = jnp.where(up_add, upper.at[ko].set(True), upper)
            lower2 = jnp.where(add & ~up_add, lower.at[ku].set(True), lower)
            upper2 = jnp.where(drop, upper2.at[kw].set(False), upper2)
            lower2 = jnp.where(drop, lower2.at[kw].set(False), lower2)
            broken = ~(okf & consistent & finite)
            code = jnp.where(broken, 2, jnp.where(add | drop, 0, 1)).astype(jnp.int32)
            keep = code == 1
            return (jnp.where(keep, upper, upper2), jnp.where(keep, lower, lower2), x, y, delta, k + 1, code)

        def cond(c):
            return (c[6] == 0) & (c[5] < self.rounds)

        init = (upper, lower, jnp.zeros(n), jnp.zeros(m), jnp.asarray(delta0, float), jnp.zeros((), jnp.int32),
                jnp.where(active, 0, 2).astype(jnp.int32))
        upper, lower, x, y, delta, _, code = jax.lax.while_loop(cond, body, init)
        return Exact(x, y, upper, lower, code == 1, delta)
