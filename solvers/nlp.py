"""A scaled NLP with sparse derivatives from JAX at a sparsity pattern fixed once.

min f(x)  s.t.  eq(x) = 0,  ineq(x) ≤ 0,  lower ≤ x ≤ upper,  with x = s ⊙ z.

The solver works in z.  Jacobians and the Lagrangian Hessian are computed by JAX (dense inside
XLA, then gathered at the pattern), so one jitted call returns every value an SQP iteration
needs as flat arrays in a fixed (COO) order.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from solvers.coloring import HessianColoring, JacobianColoring


def _empty(x, params):
    return jnp.zeros((0,), dtype=x.dtype)


@dataclasses.dataclass(frozen=True)
class Pattern:
    """COO positions (rows, cols) of the structural nonzeros."""

    rows: np.ndarray
    cols: np.ndarray
    shape: tuple[int, int]

    @property
    def nnz(self) -> int:
        return len(self.rows)


def _detect(dense_fn, n_samples, rng):
    mask = None
    for _ in range(n_samples):
        m = np.asarray(dense_fn(rng)) != 0
        mask = m if mask is None else (mask | m)
    return mask


class ScaledNLP:
    """Holds the problem functions, its scaling and the fixed derivative patterns."""

    def __init__(self, objective, eq, ineq, n, params, x_scale, x_ref, seed=0, pattern_params=None):
        """params: the reference problem (scaling); pattern_params: where the sparsity is detected
        (default params): one at which no parameter zeroes a term that other problems of this
        shape have, since a derivative missing from the pattern is dropped for every problem."""
        self.f, self.ce, self.ci = objective, eq or _empty, ineq or _empty
        self.n = n
        self.s = jnp.asarray(x_scale, dtype=jnp.float64)
        z_ref = jnp.asarray(x_ref) / self.s
        self.m_eq = int(jax.eval_shape(self.ce, z_ref, params).shape[0])
        self.m_in = int(jax.eval_shape(self.ci, z_ref, params).shape[0])
        rng = np.random.default_rng(seed)

        def rand_z(r):
            return z_ref + jnp.asarray(r.uniform(0.5, 1.5, n) * np.where(r.random(n) < 0.5, -1, 1))

        pp = params if pattern_params is None else pattern_params
        jac = jax.jit(lambda z: self._jac_dense(z, pp))
        hess = jax.jit(lambda z, le, li: self._hess_dense(z, le, li, pp, 1.0))
        je_mask = _detect(lambda r: jac(rand_z(r))[0], 3, rng)
        ji_mask = _detect(lambda r: jac(rand_z(r))[1], 3, rng)
        h_mask = _detect(lambda r: hess(rand_z(r), jnp.asarray(r.standard_normal(self.m_eq)),
                                        jnp.asarray(r.standard_normal(self.m_in))), 3, rng)
        h_mask = np.triu(h_mask | h_mask.T | np.eye(n, dtype=bool))
        self.je = Pattern(*np.nonzero(je_mask), (self.m_eq, n))
        self.ji = Pattern(*np.nonzero(ji_mask), (self.m_in, n))
        self.h = Pattern(*np.nonzero(h_mask), (n, n))
        self._je_col = JacobianColoring(self.je.rows, self.je.cols, self.je.shape)
        self._ji_col = JacobianColoring(self.ji.rows, self.ji.cols, self.ji.shape)
        self._h_col = HessianColoring(self.h.rows, self.h.cols, n)
        self._fix_scaling(z_ref, params)
        # NumPy copies for the osqp back-end's host loop (each conversion of a JAX array costs µs)
        self.s_np, self.eq_scale_np, self.in_scale_np = (np.asarray(a) for a in (self.s, self.eq_scale, self.in_scale))
        self.derivatives_jit = jax.jit(self.derivatives)
        sizes = dict(f=1, g=n, ce=self.m_eq, ci=self.m_in, je=self.je.nnz, ji=self.ji.nnz, h=self.h.nnz)
        ends = np.cumsum(list(sizes.values()))
        self._flat_slices = {k: slice(int(e - s), int(e)) for (k, s), e in zip(sizes.items(), ends)}
        self._values_flat = jax.jit(lambda z, p: jnp.concatenate([jnp.ravel(v) for v in self.values(z, p)]))
        self._derivatives_flat = jax.jit(self._derivatives_concatenated)

    # --- scaled functions -------------------------------------------------------------------
    def _fs(self, z, params):
        return self.f(self.s * z, params)

    def _ces(self, z, params):
        return self.ce(self.s * z, params)

    def _cis(self, z, params):
        return self.ci(self.s * z, params)

    def _jac_dense(self, z, params):
        return jax.jacfwd(self._ces)(z, params), jax.jacfwd(self._cis)(z, params)

    def _lagrangian(self, z, le, li, params, obj_w):
        return (obj_w * self._fs(z, params) + jnp.dot(le, self._ces(z, params))
                + jnp.dot(li, self._cis(z, params)))

    def _hess_dense(self, z, le, li, params, obj_w):
        return jax.hessian(self._lagrangian)(z, le, li, params, obj_w)

    def _fix_scaling(self, z_ref, params):
        """Gradient-based scaling (as IPOPT): no row or objective gradient above 100 at the start."""
        g = jax.grad(self._fs)(z_ref, params)
        je, ji = jax.jit(self._jac_dense)(z_ref, params)
        def factor(gmax):           # 1 where the reference gradient is not finite (nothing to scale by)
            gmax = np.asarray(gmax, dtype=float)
            return np.where(np.isfinite(gmax), np.minimum(1.0, 100.0 / np.maximum(gmax, 1e-12)), 1.0)

        rowmax = lambda J: np.max(np.abs(np.asarray(J)), axis=1, initial=0.0)
        self.obj_scale = float(factor(np.max(np.abs(np.asarray(g)), initial=0.0)))
        self.eq_scale = jnp.asarray(factor(rowmax(je)))
        self.in_scale = jnp.asarray(factor(rowmax(ji)))

    # --- what one SQP iteration needs ---------------------------------------------------------
    def values(self, z, params):
        """Scaled objective, constraint values (jittable)."""
        return (self.obj_scale * self._fs(z, params), self.eq_scale * self._ces(z, params),
                self.in_scale * self._cis(z, params))

    def derivatives(self, z, le, li, params):
        """Scaled f, ∇f, eq, ineq, Jacobian and Lagrangian-Hessian values at the patterns (jittable).

        le, li are multipliers of the *scaled* constraints; the Hessian is of
        obj_scale·f + leᵀ(eq_scale·eq) + liᵀ(in_scale·ineq).
        """
        f, ce, ci = self.values(z, params)
        g = self.obj_scale * jax.grad(self._fs)(z, params)
        je = self._je_col(lambda v: self._ces(v, params), z) * self.eq_scale[self.je.rows]
        ji = self._ji_col(lambda v: self._cis(v, params), z) * self.in_scale[self.ji.rows]
        grad_l = jax.grad(lambda v: self._lagrangian(v, le * self.eq_scale, li * self.in_scale, params,
                                                     self.obj_scale))
        return dict(f=f, g=g, ce=ce, ci=ci, je=je, ji=ji, h=self._h_col(grad_l, z))

    def _derivatives_concatenated(self, z, le, li, params):
        d = self.derivatives(z, le, li, params)
        return jnp.concatenate([jnp.ravel(d[k]) for k in self._flat_slices])   # the order derivatives_np splits in

    def values_np(self, z, params):
        """`values` as NumPy (f, ce, ci), from one jitted call with one output (each output of a
        jitted call costs its own transfer: a few µs, of a call of a few hundred)."""
        flat = np.asarray(self._values_flat(z, params))
        return flat[0], flat[1:1 + self.m_eq], flat[1 + self.m_eq:]

    def derivatives_np(self, z, le, li, params):
        """`derivatives` as a dict of NumPy arrays (read-only views of one jitted call's one output);
        None where any is not finite."""
        flat = np.asarray(self._derivatives_flat(z, le, li, params))
        if not np.all(np.isfinite(flat)):
            return None
        d = {k: flat[s] for k, s in self._flat_slices.items()}
        d["f"] = d["f"].reshape(())
        return d

    def derivatives_dense(self, z, le, li, params):
        """As `derivatives`, by dense Jacobians and Hessian (a reference for the colourings)."""
        f, ce, ci = self.values(z, params)
        g = self.obj_scale * jax.grad(self._fs)(z, params)
        je, ji = self._jac_dense(z, params)
        je = self.eq_scale[:, None] * je
        ji = self.in_scale[:, None] * ji
        hd = self._hess_dense(z, le * self.eq_scale, li * self.in_scale, params, self.obj_scale)
        return dict(f=f, g=g, ce=ce, ci=ci, je=je[self.je.rows, self.je.cols],
                    ji=ji[self.ji.rows, self.ji.cols], h=hd[self.h.rows, self.h.cols])
