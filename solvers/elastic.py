"""The elastic QP: the SQP subproblem with every constraint relaxed by slacks penalised with weight ν.

min ½dᵀPd + gᵀd + ν(Σv + Σw + Σs)  s.t.  ce + Je d = v − w,  ci + Ji d ≤ s,  bounds on d,  v, w, s ≥ 0.
Always feasible; its step is a descent direction of the l1 merit with the same ν.
OSQP stops it at MAX_ITER ADMM iterations: at the large ν of an infeasible task it never meets
1e-6 anyway (4,000 iterations and "inaccurate" every time on a `halt` task with a 1 N force limit),
and 1,000 reach the same "infeasible" verdict about 3× sooner.
"""
from __future__ import annotations

import numpy as np

from solvers.qp_osqp import OSQPBackend, QPSolution

MAX_ITER = 1000


class ElasticQP:
    def __init__(self, p_rows, p_cols, je, ji, bounded, n):
        me, mi, nb = je.shape[0], ji.shape[0], len(bounded)
        self.sizes = (n, me, mi, nb)
        ns = 2 * me + mi
        r_in, r_b, r_s = me, me + mi, me + mi + nb
        rows = [je.rows, np.arange(me), np.arange(me),
                r_in + ji.rows, r_in + np.arange(mi),
                r_b + np.arange(nb), r_s + np.arange(ns)]
        cols = [je.cols, n + np.arange(me), n + me + np.arange(me),
                ji.cols, n + 2 * me + np.arange(mi),
                np.asarray(bounded), n + np.arange(ns)]
        self._slack_signs = np.concatenate([-np.ones(me), np.ones(me), -np.ones(mi)])
        self._rows, self._cols = np.concatenate(rows), np.concatenate(cols)
        self.ns = ns
        self._backend = OSQPBackend(p_rows, p_cols, self._rows, self._cols, n + ns, me + mi + nb + ns,
                                    max_iter=MAX_ITER)

    def reset(self):
        self._backend.reset()

    def solve(self, p_data, d, l, u, nu) -> QPSolution:
        n, me, mi, nb = self.sizes
        a = np.concatenate([d["je"], self._slack_signs[:me], self._slack_signs[me:2 * me],
                            d["ji"], self._slack_signs[2 * me:], np.ones(nb), np.ones(self.ns)])
        q = np.concatenate([d["g"], np.full(self.ns, nu)])
        sol = self._backend.solve(q, np.concatenate([l, np.zeros(self.ns)]),
                                  np.concatenate([u, np.full(self.ns, np.inf)]), p_data, a)
        return QPSolution(sol.x[:n], sol.y[: me + mi + nb], sol.status, sol.polished, sol.iterations)
