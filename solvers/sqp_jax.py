"""The SQP method as one pure JAX function: a `lax.while_loop` over iterations, QPs by the "jax" back-end.

The same method as `solvers.sqp` (see there), traced instead of driven from Python, so that
`jax.jit`, `jax.vmap` and user code can call a whole solve.  Each iteration:
  1. the exact-Hessian QP on the previous working set (`ExactStep`); when that set no longer
     holds, a QP solver guesses a new set and the exact step refines it: option ``qp`` "admm"
     (`solvers.qp_jax`, ADMM on the convexified QP H + δI, thousands of iterations) or "ipm"
     (`solvers.qp_ipm`, an interior-point method on H + δI with δ the least shift that makes H
     positive definite on the equalities' null space, ≈ 10–25 iterations);
  2. an l1-merit backtracking line search with a second-order correction; a step that is no
     descent direction falls back on the convexified QP's own (polished) step;
  3. an infeasible QP switches to the elastic QP (ADMM with the l1 penalty's prox);
  4. the scaled KKT test.
Converged members of a vmapped batch keep their state while the others iterate.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from solvers.coo import COO
from solvers.exact_step import ExactStep, factor_ladder
from solvers.kkt_block import BlockKKT
from solvers.kkt_dense import DenseKKT
from solvers.qp_ipm import IPMQP, equality_weights
from solvers.qp_jax import FAILED as FAILED_QP
from solvers.qp_jax import INFEASIBLE, SOLVED, JaxQP
from solvers.result import STATUSES

CONVERGED, NLP_INFEASIBLE, MAX_ITERATIONS, FAILED = (STATUSES.index(s) for s in STATUSES)
DEFAULTS = dict(max_iterations=200, feasibility_tol=1e-8, stationarity_tol=1e-6, complementarity_tol=1e-6,
                armijo=1e-4, max_backtracks=12, nu_max=1e8, stall_iterations=6,
                qp_eps=1e-5, qp_max_iter=1000, qp_scaling=10,
                qp_inverse=None,     # ADMM by an explicit M⁻¹ (see qp_jax); None: on a GPU, not on the CPU
                qp="admm", ipm_eps=1e-9, ipm_max_iter=40,
                kkt_unroll=1)        # block steps per scan iteration of the block-banded factor (BlockKKT)
QP_METHODS = ("admm", "ipm")


class State(NamedTuple):
    z: jax.Array
    le: jax.Array
    li: jax.Array
    lb: jax.Array
    nu: jax.Array
    it: jax.Array
    status: jax.Array            # index into STATUSES; −1 while running
    upper: jax.Array             # working set of the last exact step
    lower: jax.Array
    has_ws: jax.Array
    force_convex: jax.Array      # the last exact step was no descent direction
    damp: jax.Array              # Levenberg–Marquardt floor on the exact step's shift
    qx: jax.Array                # ADMM warm start
    qy: jax.Array
    delta_c: jax.Array           # last convexification shift
    delta_e: jax.Array           # last exact-step shift
    stall: jax.Array
    d: dict                      # derivatives at z
    viol: jax.Array
    stat: jax.Array
    comp: jax.Array


class Step(NamedTuple):
    dx: jax.Array
    y: jax.Array
    upper: jax.Array
    lower: jax.Array
    exact: jax.Array
    elastic: jax.Array
    ok: jax.Array
    qx: jax.Array
    qy: jax.Array
    delta_c: jax.Array
    delta_e: jax.Array


class JaxSQP:
    """Built once per problem structure (patterns, colourings, KKT layout); `solve` is pure."""

    def __init__(self, nlp, bounded, blocks=None, options=None):
        self.o = {**DEFAULTS, **(options or {})}
        if self.o["qp"] not in QP_METHODS:
            raise ValueError(f"options['qp']: unknown QP method {self.o['qp']!r} (available: {', '.join(QP_METHODS)})")
        self.nlp = nlp
        n, me, mi = nlp.n, nlp.m_eq, nlp.m_in
        self.bounded = np.asarray(bounded, dtype=int)
        nb = len(self.bounded)
        self.sizes = (n, me, mi, nb)
        self.m = me + mi + nb
        self.H = COO(nlp.h.rows, nlp.h.cols, (n, n), True)
        self.A = COO(np.concatenate([nlp.je.rows, me + nlp.ji.rows, me + mi + np.arange(nb)]),
                     np.concatenate([nlp.je.cols, nlp.ji.cols, self.bounded]), (self.m, n))
        self.kkt = (BlockKKT(self.H, self.A, *blocks, unroll=self.o["kkt_unroll"]) if blocks
                    else DenseKKT(self.H, self.A))
        # one product an ADMM iteration instead of the factor's 62 sequential block steps: on an H200
        # 1024 tasks 41.9 → 37.1 s and one solve 2.1 → 1.0 s; 3× slower on a CPU
        inverse = self.o["qp_inverse"]
        self.inverse = bool(jax.default_backend() != "cpu" if inverse is None else inverse)
        self.qp = JaxQP(self.H, self.A, self.kkt, eps_abs=self.o["qp_eps"], eps_rel=self.o["qp_eps"],
                        eps_pinf=1e-5, eps_dinf=1e-5, max_iter=self.o["qp_max_iter"], polish=False,
                        scaling=self.o["qp_scaling"], inverse=self.inverse)
        self.ipm = IPMQP(self.kkt, eps=self.o["ipm_eps"], max_iter=self.o["ipm_max_iter"])
        self._qp = self._qp_ipm if self.o["qp"] == "ipm" else self._qp_admm
        self.exact = ExactStep(self.kkt, np.arange(self.m) < me)
        self._hdiag = jnp.asarray(nlp.h.rows == nlp.h.cols, dtype=float)

    # --- measures -------------------------------------------------------------------------
    def _evaluate(self, z, le, li, lb, params, lo, hi):
        nlp = self.nlp
        d = nlp.derivatives(z, le, li, params)
        es, is_, s = nlp.eq_scale, nlp.in_scale, nlp.s
        mx = lambda v: jnp.max(v, initial=0.0)
        viol = jnp.maximum(jnp.maximum(mx(jnp.abs(d["ce"]) / es), mx(jnp.maximum(d["ci"], 0) / is_)),
                           jnp.maximum(mx(jnp.maximum(lo - z, 0) * s), mx(jnp.maximum(z - hi, 0) * s)))
        me, mi, nb = self.sizes[1:]
        y = jnp.concatenate([le, li, lb])
        a = jnp.concatenate([d["je"], d["ji"], jnp.ones(nb)])
        r = d["g"] + self.A.rmatvec(a, y)
        s_d = jnp.maximum(100.0, jnp.sum(jnp.abs(y)) / max(1, self.m)) / 100.0
        zb = z[self.bounded]
        gap = jnp.where(lb > 0, hi[self.bounded] - zb, zb - lo[self.bounded])
        comp = jnp.maximum(jnp.maximum(mx(jnp.abs(li * d["ci"])), mx(jnp.abs(lb) * jnp.minimum(jnp.abs(gap), 1e20))),
                           mx(-li))
        finite = jnp.all(jnp.array([jnp.all(jnp.isfinite(v)) for v in d.values()]))
        return d, viol, mx(jnp.abs(r)) / s_d, comp / s_d, finite

    def _qp_data(self, d, z, lo, hi):
        me, mi, nb = self.sizes[1:]
        b = self.bounded
        a = jnp.concatenate([d["je"], d["ji"], jnp.ones(nb)])
        l = jnp.concatenate([-d["ce"], jnp.full(mi, -jnp.inf), lo[b] - z[b]])
        u = jnp.concatenate([-d["ce"], -d["ci"], hi[b] - z[b]])
        return a, l, u

    def _merit(self, z, nu, params):
        f, ce, ci = self.nlp.values(z, params)
        return f + nu * (jnp.sum(jnp.abs(ce)) + jnp.sum(jnp.maximum(ci, 0))), ce, ci

    # --- the subproblem -----------------------------------------------------------------------
    def _subproblem(self, st, ops, a, l, u):
        """Attempt 0: the exact step on the previous working set.  Attempt 1: ADMM on H + δI, its
        active set refined by the exact step (unless the last exact step failed the line search:
        then ADMM's own step).  Attempt 2, when that QP is infeasible: the elastic QP."""
        d = st.d
        start = jnp.where(st.has_ws & ~st.force_convex, 0, 1).astype(jnp.int32)
        m = self.m

        def cond(c):
            return ~c[-1]

        def body(c):
            k, upper, lower, _, x, y, qst, qx, qy, delta_c, delta_e, _ = c
            run_qp = k >= 1
            sol, delta_c, infeasible = self._qp(k, ops, d, a, l, u, qx, qy, delta_c, st.nu)
            upper, lower = jax.tree_util.tree_map(lambda g_, w_: jnp.where(k == 1, g_, w_),
                                                  self.exact.guess(ops, l, u, sol.x, sol.y), (upper, lower))
            ex = self.exact(ops, d["g"], l, u, upper, lower, delta_e,
                            active=(k == 0) | ((k == 1) & ~infeasible & ~st.force_convex), floor=st.damp)
            x = jnp.where(ex.ok, ex.dx, jnp.where(run_qp, sol.x, x))
            y = jnp.where(ex.ok, ex.y, jnp.where(run_qp, sol.y, y))
            keep_warm = run_qp & (k == 1) & ~infeasible
            qx, qy = jnp.where(keep_warm, sol.x, qx), jnp.where(keep_warm, sol.y, qy)
            done = ex.ok | ((k == 1) & ~infeasible) | (k == 2)
            qst = jnp.where(ex.ok, -1, sol.status)
            return (jnp.where(done, k, k + 1), ex.upper, ex.lower, ex.ok, x, y, qst, qx, qy, delta_c,
                    jnp.where(ex.ok, ex.delta, delta_e), done)

        f = jnp.zeros((), bool)
        y0 = jnp.concatenate([st.le, st.li, st.lb])       # the QP's duals are the next multipliers
        init = (start, st.upper, st.lower, f, jnp.zeros(self.sizes[0]), jnp.zeros(m), jnp.zeros((), jnp.int32),
                st.qx, jnp.where(st.it > 0, y0, st.qy), st.delta_c, st.delta_e, f)
        k, upper, lower, exact, x, y, qst, qx, qy, delta_c, delta_e, _ = jax.lax.while_loop(cond, body, init)
        ok = jnp.all(jnp.isfinite(x)) & (exact | (qst != FAILED_QP))
        return Step(x, y, upper, lower, exact, k == 2, ok, qx, qy, delta_c, delta_e)

    def _qp_admm(self, k, ops, d, a, l, u, qx, qy, delta_c, nu):
        """(solution, δ, infeasible): attempt 1 ADMM on H + δI, attempt 2 the elastic QP (penalty ν)."""
        _, delta_c, _ = factor_ladder(self.kkt, ops, jnp.zeros(self.m), delta_c, active=k == 1)
        sol = self.qp.solve(d["h"] + delta_c * self._hdiag, d["g"], a, l, u, qx, qy,
                            penalty=jnp.where(k == 2, nu, jnp.inf), active=k >= 1)
        return sol, delta_c, (k == 1) & (sol.status == INFEASIBLE)

    def _qp_ipm(self, k, ops, d, a, l, u, qx, qy, delta_c, nu):
        """(solution, δ, infeasible): attempt 1 the interior-point QP, attempt 2 (when that did not
        converge) the elastic QP by ADMM on H + δI, δ making H positive definite."""
        _, delta_c, _ = factor_ladder(self.kkt, ops, equality_weights(l, u), delta_c, active=k == 1)
        sol = self.ipm.solve(ops, delta_c, d["g"], l, u, active=k == 1)
        _, delta_a, _ = factor_ladder(self.kkt, ops, jnp.zeros(self.m), delta_c, active=k == 2)
        el = self.qp.solve(d["h"] + delta_a * self._hdiag, d["g"], a, l, u, qx, qy, penalty=nu, active=k == 2)
        sol = jax.tree_util.tree_map(lambda p, e: jnp.where(k == 1, p, e), sol, el)
        return sol, delta_c, (k == 1) & (sol.status != SOLVED)

    # --- globalisation --------------------------------------------------------------------------
    def _line_search(self, st, stp: Step, ops, l, u, params, lo, hi):
        o, d, z = self.o, st.d, st.z
        me, mi = self.sizes[1:3]
        c1 = jnp.sum(jnp.abs(d["ce"])) + jnp.sum(jnp.maximum(d["ci"], 0))
        # ν from the step's multipliers: an exact step's are accurate and reset it; ADMM's (inexact) only raise it
        nu = jnp.minimum(o["nu_max"], jnp.maximum(jnp.where(stp.exact & ~stp.elastic, 0.0, st.nu),
                                                  1.5 * jnp.max(jnp.abs(stp.y[: me + mi]), initial=0.0) + 1e-3))
        phi0 = d["f"] + nu * c1
        dphi = jnp.dot(d["g"], stp.dx) - nu * c1
        dphi = jnp.where(stp.elastic, jnp.minimum(dphi, 0.0), dphi)
        armijo = lambda phi, t: phi <= phi0 + o["armijo"] * t * dphi
        trial = jnp.clip(z + stp.dx, lo, hi)
        phi_t, ce_t, ci_t = self._merit(trial, nu, params)
        full = armijo(phi_t, 1.0) | (jnp.abs(dphi) <= 1e-14 * (1 + jnp.abs(phi0)))
        # second-order correction: the exact step again, for the constraints' curvature at the trial
        lin = self.kkt.amv(ops, stp.dx)
        shift = jnp.concatenate([ce_t - d["ce"] - lin[:me], ci_t - d["ci"] - lin[me:me + mi], jnp.zeros(self.sizes[3])])
        use_soc = ~full & stp.exact & ~stp.elastic
        ex = self.exact(ops, d["g"], l - shift, u - shift, stp.upper, stp.lower, stp.delta_e, active=use_soc,
                        floor=st.damp)
        trial2 = jnp.clip(z + ex.dx, lo, hi)
        ok2 = use_soc & ex.ok & armijo(self._merit(trial2, nu, params)[0], 1.0)

        def cond(c):
            t, _, found, k = c
            return ~found & (k < o["max_backtracks"])

        def body(c):
            t, _, _, k = c
            t = t / 2
            tr = jnp.clip(z + t * stp.dx, lo, hi)
            return t, tr, armijo(self._merit(tr, nu, params)[0], t), k + 1

        start = (jnp.ones(()), jnp.where(ok2, trial2, trial), full | ok2, jnp.zeros((), jnp.int32))
        t, znew, found, _ = jax.lax.while_loop(cond, body, start)
        return znew, t, found, nu

    # --- the method ---------------------------------------------------------------------------
    def init(self, x0, lower, upper, params) -> State:
        s = self.nlp.s
        lo, hi = lower / s, upper / s
        n, me, mi, nb = self.sizes
        z = jnp.clip(x0 / s, lo, hi)
        le, li, lb = jnp.zeros(me), jnp.zeros(mi), jnp.zeros(nb)
        d, viol, stat, comp, finite = self._evaluate(z, le, li, lb, params, lo, hi)
        f = jnp.zeros((), bool)
        return State(z, le, li, lb, jnp.ones(()), jnp.zeros((), jnp.int32),
                     jnp.where(finite, -1, FAILED).astype(jnp.int32), jnp.zeros(self.m, bool),
                     jnp.zeros(self.m, bool), f, f, jnp.zeros(()), jnp.zeros(n), jnp.zeros(self.m), jnp.zeros(()), jnp.zeros(()),
                     jnp.zeros((), jnp.int32), d, viol, stat, comp)

    def terminate(self, st: State):
        o = self.o
        conv = (st.viol <= o["feasibility_tol"]) & (st.stat <= o["stationarity_tol"]) & (st.comp <= o["complementarity_tol"])
        status = jnp.where(st.status >= 0, st.status,
                           jnp.where(conv, CONVERGED, jnp.where(st.it >= o["max_iterations"], MAX_ITERATIONS, -1)))
        return st._replace(status=status.astype(jnp.int32))

    def step(self, st: State, lower, upper, params) -> State:
        o = self.o
        s = self.nlp.s
        lo, hi = lower / s, upper / s
        me, mi = self.sizes[1:3]
        a, l, u = self._qp_data(st.d, st.z, lo, hi)
        ops = self.kkt.ops(st.d["h"], a)
        stp = self._subproblem(st, ops, a, l, u)
        znew, t, found, nu = self._line_search(st, stp, ops, l, u, params, lo, hi)
        retry = ~found & stp.exact          # no descent along the exact step: the convex QP's step next
        t = jnp.where(found | retry, t, 0.5 ** o["max_backtracks"])
        znew = jnp.where(retry, st.z, jnp.where(found, znew, jnp.clip(st.z + t * stp.dx, lo, hi)))
        t = jnp.where(retry, 0.0, t)
        damp = jnp.where(stp.exact & (t >= 1.0), jnp.where(st.damp > 1e-4, st.damp / 100, 0.0),
                         jnp.where(stp.exact & (t < 0.1), jnp.clip(10 * st.damp, 1e-2, 1e4), st.damp))
        y = stp.y
        le = st.le + t * (y[:me] - st.le)
        li = jnp.maximum(st.li + t * (y[me:me + mi] - st.li), 0.0)
        lb = st.lb + t * (y[me + mi:] - st.lb)
        d, viol, stat, comp, finite = self._evaluate(znew, le, li, lb, params, lo, hi)
        # elastic steps that stop reducing the violation at the largest ν: an infeasible problem
        stalled = stp.elastic & (viol > o["feasibility_tol"]) & (viol > (1 - 1e-3) * st.viol)
        stall = jnp.where(stp.elastic & (viol > o["feasibility_tol"]), jnp.where(stalled, st.stall + 1, 0), 0)
        nu = jnp.where(stalled, jnp.minimum(o["nu_max"], nu * 10), nu)
        infeasible = (stall >= o["stall_iterations"]) & (nu >= o["nu_max"])
        bad = ~finite | ~stp.ok
        status = jnp.where(bad, FAILED, jnp.where(infeasible, NLP_INFEASIBLE, -1)).astype(jnp.int32)
        keep = lambda old, new: jnp.where(bad, old, new)
        return State(keep(st.z, znew), le, li, lb, nu, st.it + jnp.where(retry, 0, 1).astype(jnp.int32), status,
                     stp.upper, stp.lower, stp.exact & ~retry, retry, damp, stp.qx, stp.qy, stp.delta_c, stp.delta_e,
                     stall.astype(jnp.int32), jax.tree_util.tree_map(keep, st.d, d),
                     keep(st.viol, viol), keep(st.stat, stat), keep(st.comp, comp))

    def solve(self, x0, lower, upper, params) -> State:
        """The final state from x0 (pure: jit, vmap and grad-free tracing apply)."""
        st = self.terminate(self.init(x0, lower, upper, params))
        body = lambda st: self.terminate(self.step(st, lower, upper, params))
        return jax.lax.while_loop(lambda st: st.status < 0, body, st)
