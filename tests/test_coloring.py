"""Coloured sparse derivatives equal the dense JAX ones (a second way of computing the same numbers)."""
import jax
import jax.numpy as jnp
import numpy as np

import solvers  # noqa: F401  (x64)


def test_coloured_derivatives_equal_dense(halt):
    planner, params, _ = halt
    nlp = planner.nlp
    rng = np.random.default_rng(1)
    z = planner.tr.initial_guess(params) / nlp.s + jnp.asarray(rng.standard_normal(nlp.n)) * 0.3
    le, li = jnp.asarray(rng.standard_normal(nlp.m_eq)), jnp.asarray(rng.standard_normal(nlp.m_in))
    a = nlp.derivatives_jit(z, le, li, params)
    b = jax.jit(nlp.derivatives_dense)(z, le, li, params)
    for k in ("je", "ji", "h", "g"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-12 * float(jnp.max(jnp.abs(b[k]))))
    assert nlp.kernels.je_col.n_colors < nlp.n / 10 and nlp.kernels.h_col.n_colors < nlp.n / 10
