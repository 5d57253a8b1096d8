"""QP back-end "osqp": the OSQP library with a sparsity pattern fixed at setup.

min ½ xᵀPx + qᵀx  s.t.  l ≤ Ax ≤ u.  The first solve sets OSQP up; later solves only
``update`` the values and warm-start from the previous primal/dual solution.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import osqp
import scipy.sparse as sp

RHO = 0.1              # OSQP's default initial ρ
ACCURATE = dict(eps_abs=1e-6, eps_rel=1e-6, polishing=True)   # a solve whose x and y are used as they are
STATUS = {"solved": "solved", "solved inaccurate": "inaccurate",
          "primal infeasible": "infeasible", "primal infeasible inaccurate": "infeasible",
          "dual infeasible": "unbounded", "dual infeasible inaccurate": "unbounded",
          "maximum iterations reached": "inaccurate", "run time limit reached": "inaccurate"}
DEFAULTS = dict(verbose=False, polishing=True, eps_abs=1e-6, eps_rel=1e-6, max_iter=4000,
                polish_refine_iter=10, adaptive_rho=True, check_termination=10,
                warm_starting=True, scaling=10)


@dataclasses.dataclass
class QPSolution:
    x: np.ndarray
    y: np.ndarray
    status: str          # "solved", "inaccurate", "infeasible", "unbounded", "failed"
    polished: bool
    iterations: int


class CSCLayout:
    """Maps values given in a COO order onto a CSC matrix with that fixed pattern."""

    def __init__(self, rows, cols, shape):
        rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
        self.perm = np.lexsort((rows, cols))
        self.shape = shape
        indptr = np.zeros(shape[1] + 1, dtype=np.int64)
        np.add.at(indptr, cols + 1, 1)
        self.indptr = np.cumsum(indptr)
        self.indices = rows[self.perm]
        self._view = None

    @property
    def nnz(self) -> int:
        return len(self.perm)

    def matrix(self, data):
        return sp.csc_matrix((np.asarray(data, dtype=float)[self.perm], self.indices, self.indptr),
                             shape=self.shape)

    def view(self, data):
        """This pattern's matrix with these values as one scipy object, reused by every call (so its
        values are the last call's): for the hot loops, where constructing one costs more than using it."""
        if self._view is None:
            self._view = self.matrix(data)
        else:
            self._view.data = self.data(data)
        return self._view

    def data(self, data):
        return np.asarray(data, dtype=float)[self.perm]


class OSQPBackend:
    """One QP family (fixed P and A patterns), solved repeatedly with warm starts."""

    def __init__(self, p_rows, p_cols, a_rows, a_cols, n, m, **settings):
        self.P = CSCLayout(p_rows, p_cols, (n, n))
        self.A = CSCLayout(a_rows, a_cols, (m, n))
        self.settings = {**DEFAULTS, **settings}
        self._solver = None
        self._fresh = False

    def reset(self):
        """Make the next solve start as a fresh setup would (x = y = 0, the initial ρ), keeping the setup."""
        self._fresh = True

    def solve(self, q, l, u, p_data=None, a_data=None, x0=None, y0=None, accurate=False) -> QPSolution:
        """Solve with new vectors; new matrix values when given (None keeps the last ones).
        accurate: to ACCURATE's tolerances, polished, whatever the backend's own settings."""
        inf = osqp.constant("OSQP_INFTY")
        l = np.maximum(np.asarray(l, dtype=float), -inf)
        u = np.minimum(np.asarray(u, dtype=float), inf)
        q = np.asarray(q, dtype=float)
        n, m = self.P.shape[0], self.A.shape[0]
        failed = QPSolution(np.zeros(n), np.zeros(m), "failed", False, 0)
        data = [q] + [np.asarray(v, dtype=float) for v in (p_data, a_data) if v is not None]
        if not all(np.all(np.isfinite(v)) for v in data) or np.any(l > u):
            return failed            # OSQP would print its own error to stdout (breaking JSON output)
        try:
            if self._solver is None:
                solver = osqp.OSQP()
                solver.setup(self.P.matrix(p_data), q, self.A.matrix(a_data), l, u, **self.settings)
                self._solver, self._fresh = solver, False
            else:
                new = {} if p_data is None else {"Px": self.P.data(p_data), "Ax": self.A.data(a_data)}
                self._solver.update(q=q, l=l, u=u, **new)
                if self._fresh:
                    self._fresh = False
                    self._solver.update_settings(rho=self.settings.get("rho", RHO))
                    if x0 is None:
                        x0, y0 = np.zeros(n), np.zeros(m)
        except Exception:        # OSQP refuses a non-convex P or a failed factorisation
            self._solver = None
            return failed
        if x0 is not None:
            self._solver.warm_start(x=np.asarray(x0, float), y=np.asarray(y0, float))
        tighten = accurate and any(self.settings.get(k) != v for k, v in ACCURATE.items())
        if tighten:
            self._solver.update_settings(**ACCURATE)
        r = self._solver.solve(raise_error=False)
        if tighten:
            self._solver.update_settings(**{k: self.settings[k] for k in ACCURATE})
        status = STATUS.get(r.info.status, "failed")
        if r.x is None or not np.all(np.isfinite(r.x)):
            return failed
        y = r.y if np.all(np.isfinite(r.y)) else np.zeros(m)
        return QPSolution(np.array(r.x), np.array(y), status, r.info.status_polish == 1, r.info.iter)
