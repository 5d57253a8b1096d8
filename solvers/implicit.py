"""Derivatives of a converged SQP solution w.r.t. the problem parameters (implicit function theorem).

At a KKT point z*(p) of the scaled NLP with working set W (equalities, inequalities and bounds
active with a nonzero multiplier), differentiating ∇_z L = 0 and c_W = 0 along a parameter
direction dp gives the linear system

    [H     A_Wᵀ] [dz]     [∂_p ∇_z L · dp]
    [A_W   0   ] [dy] = − [∂_p c_W · dp  ]          (bound rows: dz_j = d bound_j / s_j)

solved on the SQP's own block-banded factor of H + δI + A_WᵀA_W/ε, with iterative refinement
to δ = ε = 0, wrapped in `lax.custom_linear_solve` so that forward and reverse mode both apply.
One factorisation serves every tangent direction.

Degenerate points are flagged (`FLAGS`), never hidden:
  weakly_active  a constraint is active with a ~zero multiplier and not implied by W; the
                 derivative is the one with it released (the one-sided derivative for the
                 directions that move the solution off it; along the others it would bind);
  singular_kkt   H is not positive definite on the null space of A_W (no strict local
                 minimum); the derivative is zero;
  not_converged  the SQP did not converge; the derivative is zero.
Constraints active with zero multiplier but implied by W (e.g. an inequality on a variable an
equality fixes) move with W in every direction and are not flagged; nor are both halves of a
two-sided bound written as two rows (-v ≤ a·x ≤ v with v = 0: an equality, held in W).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from solvers.exact_step import DELTA_MIN, EPS, factor_ladder

FLAGS = ("ok", "weakly_active", "singular_kkt", "not_converged")
OK, WEAK, SINGULAR, NOT_CONVERGED = range(4)
ACTIVE_TOL = 1e-6       # slack (scaled) under which a row counts as active
MULT_TOL = 1e-7         # multiplier (scaled, relative to the largest) under which it counts as zero
REFINE = 4


class KKTPoint(NamedTuple):
    """What the tangents need at a solution: the factor, the working set, the flag."""

    ops: tuple
    fac: object
    W: jax.Array            # rows of [eq; ineq; bounded vars] held active
    upper: jax.Array        # bound rows held at their upper bound (else lower)
    flag: jax.Array


class Implicit:
    """IFT tangents of a `JaxSQP` solution; `bounds(params) -> (lower, upper)` of the unscaled x."""

    def __init__(self, sqp, bounds, params, mirror=None):
        """params: a reference task (to find the two-sided bounds among the inequality rows);
        mirror: those rows' pairs (`solvers.nlp.Kernels.mirrors`) when known."""
        self.sqp, self.nlp, self.kkt, self.bounds = sqp, sqp.nlp, sqp.kkt, bounds
        n, me, mi, nb = sqp.sizes
        self._probe = jnp.asarray(1.0 + (np.arange(mi + nb) % 7) / 7.0)   # fixed weights for the span test
        if mirror is None:
            mirror = self.nlp.kernels.mirrors(params, self.nlp.s) if mi else np.zeros(0, int)
        self._mirror = jnp.asarray(mirror)

    def point(self, st, params, converged) -> KKTPoint:
        """Working set, factor and flag at the final SQP state `st` (pure JAX)."""
        nlp, kkt = self.nlp, self.kkt
        n, me, mi, nb = self.sqp.sizes
        b = self.sqp.bounded
        lo, hi = (v / nlp.s for v in self.bounds(params))
        zb = st.z[b]
        y = jnp.concatenate([st.le, st.li, st.lb])
        mtol = MULT_TOL * jnp.maximum(1.0, jnp.max(jnp.abs(y), initial=0.0))
        up_act = hi[b] - zb <= ACTIVE_TOL * (1 + jnp.abs(hi[b]))
        lo_act = zb - lo[b] <= ACTIVE_TOL * (1 + jnp.abs(lo[b]))
        act_in = st.d["ci"] >= -ACTIVE_TOL
        act_in = act_in & (self._mirror < 0) | act_in & act_in[self._mirror]       # a two-sided bound is
        paired = act_in & (self._mirror >= 0)                                       # an equality: held
        fixed = hi[b] - lo[b] <= ACTIVE_TOL * (1 + jnp.abs(hi[b]))
        active = jnp.concatenate([act_in, up_act | lo_act])
        strong = (jnp.abs(jnp.concatenate([st.li, st.lb])) > mtol) | jnp.concatenate([paired, fixed])
        W = jnp.concatenate([jnp.ones(me, bool), active & strong])
        upper = jnp.where(st.lb != 0, st.lb > 0, up_act)
        a = jnp.concatenate([st.d["je"], st.d["ji"], jnp.ones(nb)])
        ops = kkt.ops(st.d["h"], a)
        fac, delta, ok = factor_ladder(kkt, ops, jnp.where(W, 1.0 / EPS, 0.0), 0.0)
        pt = KKTPoint(ops, fac, W, upper, jnp.zeros((), jnp.int32))
        # weakly active rows not implied by W: their (weighted) sum has a null-space component
        weak = jnp.concatenate([jnp.zeros(me, bool), active & ~strong])
        probe = kkt.armv(ops, jnp.where(weak, jnp.concatenate([jnp.zeros(me), self._probe]), 0.0))
        u, _ = self._solve(pt, probe, jnp.zeros(self.sqp.m))
        loose = jnp.max(jnp.abs(u)) > 1e-6 * jnp.maximum(1.0, jnp.max(jnp.abs(probe)))
        flag = jnp.where(~converged, NOT_CONVERGED,
                         jnp.where(~ok | (delta > DELTA_MIN) | ~jnp.all(jnp.isfinite(u)), SINGULAR,
                                   jnp.where(loose, WEAK, OK)))
        return pt._replace(flag=flag.astype(jnp.int32))

    # --- the linear system ------------------------------------------------------------------
    def _matvec(self, pt, v):
        dz, dy = v
        k, W = self.kkt, pt.W
        return (k.pmv(pt.ops, dz) + k.armv(pt.ops, jnp.where(W, dy, 0.0)),
                jnp.where(W, k.amv(pt.ops, dz), dy))

    def _regularised(self, pt, r):
        r1, r2 = r
        k, W = self.kkt, pt.W
        r2w = jnp.where(W, r2, 0.0)
        dz = k.solve(pt.fac, r1 + k.armv(pt.ops, r2w / EPS))
        return dz, jnp.where(W, (k.amv(pt.ops, dz) - r2w) / EPS, r2)

    def _solve(self, pt, r1, r2):
        """[H A_Wᵀ; A_W 0] (dz, dy) = (r1, r2) (rows outside W: dy = r2), refined to δ = ε = 0."""
        mv = lambda v: self._matvec(pt, v)

        def solve(_, b):
            def body(_, v):
                res = jax.tree_util.tree_map(jnp.subtract, b, mv(v))
                return jax.tree_util.tree_map(jnp.add, v, self._regularised(pt, res))
            return jax.lax.fori_loop(0, REFINE, body, self._regularised(pt, b))

        return jax.lax.custom_linear_solve(mv, (r1, r2), solve, symmetric=True)

    # --- tangents -----------------------------------------------------------------------------
    def tangent(self, st, pt: KKTPoint, params, dparams):
        """dx (unscaled) along dparams; zero where the flag says the derivative does not exist."""
        nlp = self.nlp
        n, me, mi, nb = self.sqp.sizes
        z = st.z
        grad_l = lambda p: jax.grad(nlp._lagrangian)(z, st.le * nlp.eq_scale, st.li * nlp.in_scale, p,
                                                     nlp.obj_scale)
        cons = lambda p: jnp.concatenate([nlp.eq_scale * nlp._ces(z, p), nlp.in_scale * nlp._cis(z, p)])
        _, dg = jax.jvp(grad_l, (params,), (dparams,))
        _, dc = jax.jvp(cons, (params,), (dparams,))
        _, (dlo, dhi) = jax.jvp(self.bounds, (params,), (dparams,))
        b = self.sqp.bounded
        dbound = jnp.where(pt.upper, dhi[b], dlo[b]) / nlp.s[b]
        dz, _ = self._solve(pt, -dg, jnp.where(pt.W, jnp.concatenate([-dc, dbound]), 0.0))
        return jnp.where(pt.flag >= SINGULAR, 0.0, dz * nlp.s)
