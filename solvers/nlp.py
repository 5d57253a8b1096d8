"""A scaled NLP with sparse derivatives from JAX at a sparsity pattern fixed once.

min f(x)  s.t.  eq(x) = 0,  ineq(x) ≤ 0,  lower ≤ x ≤ upper,  with x = s ⊙ z.

The solver works in z.  Jacobians and the Lagrangian Hessian are computed by JAX (dense inside
XLA, then gathered at the pattern), so one jitted call returns every value an SQP iteration
needs as flat arrays in a fixed (COO) order.  What does not depend on the scaling (sizes,
patterns, colourings and the jitted kernels, which take the scaling as an argument) is a
`Kernels` object that any number of ScaledNLPs of one problem share.
"""
from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from solvers import sparsity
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


class Scaling(NamedTuple):
    """x = s ⊙ z; the objective times obj, eq rows times eq, ineq rows times ineq (arrays)."""

    s: jax.Array
    obj: jax.Array
    eq: jax.Array
    ineq: jax.Array


def _detect(dense_fn, n_samples, rng):
    mask = None
    for _ in range(n_samples):
        m = np.asarray(dense_fn(rng)) != 0
        mask = m if mask is None else (mask | m)
    return mask


def _factor(gmax):
    """Gradient-based scale factor: 1 where the reference gradient is not finite (nothing to scale by)."""
    gmax = np.asarray(gmax, dtype=float)
    return np.where(np.isfinite(gmax), np.minimum(1.0, 100.0 / np.maximum(gmax, 1e-12)), 1.0)


class Kernels:
    """The scale-free part of a ScaledNLP: sizes, derivative patterns, colourings and jitted kernels.

    objective(x, params) → scalar, eq(x, params) → (m_eq,), ineq(x, params) → (m_in,), x of size n.
    The kernels (`JITTED`) are jitted functions of the scaling (`Scaling`):
      values_flat(z, params, sc) → [f, eq, ineq] scaled, flat;
      derivatives_flat(z, le, li, params, sc) → [f, ∇f, eq, ineq, Jeq, Jineq, H] at the patterns, flat.
    Each may be replaced by a compiled executable of the same signature (`arguments` gives example
    arguments to lower them at).  `state()` is every array the patterns and colourings consist of;
    `Kernels(..., state=that)` rebuilds them without detection."""

    JITTED = ("values_flat", "derivatives_flat")

    def __init__(self, objective, eq, ineq, n, params, x_scale=None, x_ref=None, seed=0, state=None):
        """params: where the patterns are detected (at random points around x_ref, in z = x / x_scale):
        one at which no parameter zeroes a term that other problems of this shape have, since a
        derivative missing from the pattern is dropped for every problem.  state: a `state()` of the
        same problem (no detection; params, x_scale, x_ref, seed unused)."""
        self.f, self.ce, self.ci = objective, eq or _empty, ineq or _empty
        self.n = n
        # the dense Jacobians at (z, params, s): pattern detection and the two-sided pairs (`mirrors`)
        self._jac = jax.jit(self._jac_dense)
        if state is None:
            state = self._detect(params, jnp.asarray(x_scale, dtype=jnp.float64), jnp.asarray(x_ref), seed)
        self.m_eq, self.m_in = int(state["m_eq"]), int(state["m_in"])
        self.je = Pattern(state["je_rows"], state["je_cols"], (self.m_eq, n))
        self.ji = Pattern(state["ji_rows"], state["ji_cols"], (self.m_in, n))
        self.h = Pattern(state["h_rows"], state["h_cols"], (n, n))
        self.je_col = JacobianColoring(self.je.rows, self.je.cols, self.je.shape, color=state.get("je_color"))
        self.ji_col = JacobianColoring(self.ji.rows, self.ji.cols, self.ji.shape, color=state.get("ji_color"))
        self.h_col = HessianColoring(self.h.rows, self.h.cols, n, color=state.get("h_color"),
                                     dense=state.get("h_dense"))
        sizes = dict(f=1, g=n, ce=self.m_eq, ci=self.m_in, je=self.je.nnz, ji=self.ji.nnz, h=self.h.nnz)
        ends = np.cumsum(list(sizes.values()))
        self.flat_slices = {k: slice(int(e - s), int(e)) for (k, s), e in zip(sizes.items(), ends)}
        self.values_flat = jax.jit(self._values_concatenated)
        self.derivatives_flat = jax.jit(self._derivatives_concatenated)

    def _detect(self, params, s, x_ref, seed):
        """The patterns: read off the functions' jaxpr (`solvers.sparsity`, nothing compiled), or where that
        has no rule, the nonzeros of dense derivatives at three random points around x_ref."""
        n = self.n
        m_eq = int(jax.eval_shape(self.ce, x_ref, params).shape[0])
        m_in = int(jax.eval_shape(self.ci, x_ref, params).shape[0])
        try:
            (_, je_mask, ji_mask), h_mask = sparsity.patterns(
                lambda z, p, sc: (self.fs(z, p, sc), self.ces(z, p, sc), self.cis(z, p, sc)), n, x_ref / s, params, s)
        except sparsity.Unsupported:
            je_mask, ji_mask, h_mask = self._sampled(params, s, x_ref / s, m_eq, m_in, seed)
        h_mask = np.triu(h_mask | h_mask.T | np.eye(n, dtype=bool))
        (je_rows, je_cols), (ji_rows, ji_cols), (h_rows, h_cols) = map(np.nonzero, (je_mask, ji_mask, h_mask))
        return dict(m_eq=m_eq, m_in=m_in, je_rows=je_rows, je_cols=je_cols, ji_rows=ji_rows, ji_cols=ji_cols,
                    h_rows=h_rows, h_cols=h_cols)

    def _sampled(self, params, s, z_ref, m_eq, m_in, seed):
        n, rng = self.n, np.random.default_rng(seed)

        def rand_z(r):
            return z_ref + jnp.asarray(r.uniform(0.5, 1.5, n) * np.where(r.random(n) < 0.5, -1, 1))

        hess = jax.jit(lambda z, le, li: self._hess_dense(z, le, li, params, s))
        je_mask = _detect(lambda r: self._jac(rand_z(r), params, s)[0], 3, rng)
        ji_mask = _detect(lambda r: self._jac(rand_z(r), params, s)[1], 3, rng)
        h_mask = _detect(lambda r: hess(rand_z(r), jnp.asarray(r.standard_normal(m_eq)),
                                        jnp.asarray(r.standard_normal(m_in))), 3, rng)
        return je_mask, ji_mask, h_mask

    def state(self) -> dict:
        """The patterns and colourings as NumPy arrays (for `Kernels(..., state=...)`)."""
        return dict(m_eq=np.asarray(self.m_eq), m_in=np.asarray(self.m_in),
                    je_rows=self.je.rows, je_cols=self.je.cols, ji_rows=self.ji.rows, ji_cols=self.ji.cols,
                    h_rows=self.h.rows, h_cols=self.h.cols, je_color=self.je_col.color,
                    ji_color=self.ji_col.color, h_color=self.h_col.color, h_dense=self.h_col.dense)

    def arguments(self, params) -> dict:
        """Example arguments of each kernel of `JITTED` (the shapes and types they are called with)."""
        z, s = np.zeros(self.n), np.ones(self.n)
        sc = Scaling(s, np.ones(()), np.ones(self.m_eq), np.ones(self.m_in))
        return {"values_flat": (z, params, sc),
                "derivatives_flat": (z, np.zeros(self.m_eq), np.zeros(self.m_in), params, sc)}

    # --- scaled functions (pure JAX) -------------------------------------------------------
    def fs(self, z, params, s):
        return self.f(s * z, params)

    def ces(self, z, params, s):
        return self.ce(s * z, params)

    def cis(self, z, params, s):
        return self.ci(s * z, params)

    def _jac_dense(self, z, params, s):
        return jax.jacfwd(self.ces)(z, params, s), jax.jacfwd(self.cis)(z, params, s)

    def lagrangian(self, z, le, li, params, s, obj_w):
        return obj_w * self.fs(z, params, s) + jnp.dot(le, self.ces(z, params, s)) + jnp.dot(li, self.cis(z, params, s))

    def _hess_dense(self, z, le, li, params, s, obj_w=1.0):
        return jax.hessian(self.lagrangian)(z, le, li, params, s, obj_w)

    def scaling(self, z, params, s) -> np.ndarray:
        """Gradient-based scaling (as IPOPT) at z: [objective factor, eq row factors, ineq row factors],
        no row or objective gradient above 100 there (from the derivatives at the patterns)."""
        sc = Scaling(np.asarray(s, dtype=np.float64), np.ones(()), np.ones(self.m_eq), np.ones(self.m_in))
        flat = np.asarray(self.derivatives_flat(np.asarray(z, dtype=np.float64), np.zeros(self.m_eq),
                                                np.zeros(self.m_in), params, sc))
        d = {k: flat[sl] for k, sl in self.flat_slices.items()}

        def rowmax(vals, pat):
            out = np.zeros(pat.shape[0])
            np.maximum.at(out, pat.rows, np.abs(vals))        # NaN propagates: factor 1, as for inf
            return out

        return np.concatenate([_factor(np.max(np.abs(d["g"]), initial=0.0))[None],
                               _factor(rowmax(d["je"], self.je)), _factor(rowmax(d["ji"], self.ji))])

    # --- what one SQP iteration needs (pure JAX) -------------------------------------------
    def values(self, z, params, sc: Scaling):
        return (sc.obj * self.fs(z, params, sc.s), sc.eq * self.ces(z, params, sc.s),
                sc.ineq * self.cis(z, params, sc.s))

    def derivatives(self, z, le, li, params, sc: Scaling):
        f, ce, ci = self.values(z, params, sc)
        g = sc.obj * jax.grad(self.fs)(z, params, sc.s)
        je = self.je_col(lambda v: self.ces(v, params, sc.s), z) * sc.eq[self.je.rows]
        ji = self.ji_col(lambda v: self.cis(v, params, sc.s), z) * sc.ineq[self.ji.rows]
        grad_l = jax.grad(lambda v: self.lagrangian(v, le * sc.eq, li * sc.ineq, params, sc.s, sc.obj))
        return dict(f=f, g=g, ce=ce, ci=ci, je=je, ji=ji, h=self.h_col(grad_l, z))

    def _values_concatenated(self, z, params, sc):
        return jnp.concatenate([jnp.ravel(v) for v in self.values(z, params, sc)])

    def _derivatives_concatenated(self, z, le, li, params, sc):
        d = self.derivatives(z, le, li, params, sc)
        return jnp.concatenate([jnp.ravel(d[k]) for k in self.flat_slices])   # the order derivatives_np splits in

    def mirrors(self, params, s, seed=0) -> np.ndarray:
        """For each inequality row the row whose gradient is its negative everywhere (the other half
        of a two-sided bound), else -1: compared at two random points z (x = s ⊙ z), of size m_in
        (the Jacobian at its pattern, from the compiled `derivatives_flat`)."""
        rng = np.random.default_rng(seed)
        sc = Scaling(np.asarray(s, dtype=np.float64), np.ones(()), np.ones(self.m_eq), np.ones(self.m_in))
        key = np.zeros((self.m_in, 2 * self.n))
        for i in range(2):
            flat = np.asarray(self.derivatives_flat(rng.standard_normal(self.n), np.zeros(self.m_eq),
                                                    np.zeros(self.m_in), params, sc))
            key[self.ji.rows, i * self.n + self.ji.cols] = flat[self.flat_slices["ji"]]
        key = np.round(key, 12) + 0.0
        index = {k.tobytes(): i for i, k in enumerate(key)}
        return np.asarray([index.get((0.0 - k).tobytes(), -1) for k in key], dtype=int)


class ScaledNLP:
    """Holds the problem functions, its scaling and the fixed derivative patterns."""

    def __init__(self, objective, eq, ineq, n, params, x_scale, x_ref, seed=0, pattern_params=None):
        """params: the reference problem (scaling); pattern_params: where the sparsity is detected
        (default params): one at which no parameter zeroes a term that other problems of this
        shape have, since a derivative missing from the pattern is dropped for every problem."""
        pp = params if pattern_params is None else pattern_params
        kernels = Kernels(objective, eq, ineq, n, pp, x_scale, x_ref, seed)
        s = np.asarray(x_scale, dtype=np.float64)
        self._set(kernels, s, kernels.scaling(np.asarray(x_ref) / s, params, s))

    @classmethod
    def from_kernels(cls, kernels: Kernels, x_scale, factors):
        """The NLP of shared kernels at scaling x_scale, factors: the output of ``kernels.scaling``."""
        nlp = cls.__new__(cls)
        nlp._set(kernels, x_scale, np.asarray(factors))
        return nlp

    def _set(self, kernels, s, factors):
        k = self.kernels = kernels
        self.f, self.ce, self.ci, self.n, self.m_eq, self.m_in = k.f, k.ce, k.ci, k.n, k.m_eq, k.m_in
        self.je, self.ji, self.h = k.je, k.ji, k.h
        # NumPy arrays (constants where traced; each conversion of a JAX array costs µs in the host loop)
        self.s = np.asarray(s, dtype=np.float64)
        self.obj_scale = float(factors[0])
        self.eq_scale = np.asarray(factors[1:1 + self.m_eq], dtype=np.float64)
        self.in_scale = np.asarray(factors[1 + self.m_eq:], dtype=np.float64)
        self.s_np, self.eq_scale_np, self.in_scale_np = self.s, self.eq_scale, self.in_scale
        self.scaling = Scaling(self.s, np.asarray(self.obj_scale, dtype=np.float64), self.eq_scale, self.in_scale)
        self.derivatives_jit = jax.jit(self.derivatives)

    # --- scaled functions -------------------------------------------------------------------
    def _fs(self, z, params):
        return self.kernels.fs(z, params, self.s)

    def _ces(self, z, params):
        return self.kernels.ces(z, params, self.s)

    def _cis(self, z, params):
        return self.kernels.cis(z, params, self.s)

    def _lagrangian(self, z, le, li, params, obj_w):
        return self.kernels.lagrangian(z, le, li, params, self.s, obj_w)

    # --- what one SQP iteration needs ---------------------------------------------------------
    def values(self, z, params):
        """Scaled objective, constraint values (jittable)."""
        return self.kernels.values(z, params, self.scaling)

    def derivatives(self, z, le, li, params):
        """Scaled f, ∇f, eq, ineq, Jacobian and Lagrangian-Hessian values at the patterns (jittable).

        le, li are multipliers of the *scaled* constraints; the Hessian is of
        obj_scale·f + leᵀ(eq_scale·eq) + liᵀ(in_scale·ineq).
        """
        return self.kernels.derivatives(z, le, li, params, self.scaling)

    def values_np(self, z, params):
        """`values` as NumPy (f, ce, ci), from one jitted call with one output (each output of a
        jitted call costs its own transfer: a few µs, of a call of a few hundred)."""
        flat = np.asarray(self.kernels.values_flat(z, params, self.scaling))
        return flat[0], flat[1:1 + self.m_eq], flat[1 + self.m_eq:]

    def derivatives_np(self, z, le, li, params):
        """`derivatives` as a dict of NumPy arrays (read-only views of one jitted call's one output);
        None where any is not finite."""
        flat = np.asarray(self.kernels.derivatives_flat(z, le, li, params, self.scaling))
        if not np.all(np.isfinite(flat)):
            return None
        d = {k: flat[s] for k, s in self.kernels.flat_slices.items()}
        d["f"] = d["f"].reshape(())
        return d

    def derivatives_dense(self, z, le, li, params):
        """As `derivatives`, by dense Jacobians and Hessian (a reference for the colourings)."""
        k = self.kernels
        f, ce, ci = self.values(z, params)
        g = self.obj_scale * jax.grad(self._fs)(z, params)
        je, ji = k._jac_dense(z, params, self.s)
        je = self.eq_scale[:, None] * je
        ji = self.in_scale[:, None] * ji
        hd = k._hess_dense(z, le * self.eq_scale, li * self.in_scale, params, self.s, self.obj_scale)
        return dict(f=f, g=g, ce=ce, ci=ci, je=je[self.je.rows, self.je.cols],
                    ji=ji[self.ji.rows, self.ji.cols], h=hd[self.h.rows, self.h.cols])
