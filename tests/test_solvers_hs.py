"""Hock-Schittkowski problems through `solvers.solve` (the generic solver contract, docs/method.md)."""

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hs_problems import INFEASIBLE_PROBLEMS, PROBLEMS  # noqa: E402


@pytest.fixture(scope="module")
def solve():
    # imported here so the solver-independent checks below run without `solvers`
    from solvers import solve

    return solve


def _ids(problems):
    return [p.name for p in problems]


@pytest.mark.parametrize("p", PROBLEMS, ids=_ids(PROBLEMS))
def test_hs_problem(solve, p):
    res = solve(p.objective, p.x0, eq=p.eq, ineq=p.ineq, lower=p.lower, upper=p.upper)
    f = float(res.objective)
    assert res.status == "converged", (res.status, f, res.iterations)
    assert abs(f - p.f_star) <= 1e-6 * max(1.0, abs(p.f_star)), (f, p.f_star)
    assert float(res.constraint_violation) <= 1e-8, res.constraint_violation
    # the reported objective is the objective at the returned x
    f_at_x = float(p.objective(jnp.asarray(res.x), None))
    assert abs(f_at_x - f) <= 1e-9 * max(1.0, abs(f)), (f_at_x, f)


JAX_SUBSET = [p for p in PROBLEMS if p.name in ("hs7", "hs21", "hs43", "hs71", "hs100")]


JAX_CASES = ([("jax", p) for p in JAX_SUBSET + list(INFEASIBLE_PROBLEMS[:1])]
             + [("ipm", p) for p in JAX_SUBSET if p.name in ("hs71", "hs100")] + [("ipm", INFEASIBLE_PROBLEMS[0])])


@pytest.mark.parametrize("qp, p", JAX_CASES, ids=[f"{qp}-{p.name}" for qp, p in JAX_CASES])
def test_jax_backend(solve, qp, p):
    """The whole SQP jitted, QPs by OSQP's ADMM ("jax") or the interior-point method ("ipm") in JAX:
    the same statuses and optima."""
    res = solve(p.objective, p.x0, eq=p.eq, ineq=p.ineq, lower=p.lower, upper=p.upper, options={"qp": qp})
    if p in INFEASIBLE_PROBLEMS:
        assert res.status == "infeasible", res.status
        return
    assert res.status == "converged", (res.status, res.objective, res.iterations)
    assert abs(res.objective - p.f_star) <= 1e-6 * max(1.0, abs(p.f_star))
    assert res.constraint_violation <= 1e-8


@pytest.mark.parametrize("p", INFEASIBLE_PROBLEMS, ids=_ids(INFEASIBLE_PROBLEMS))
def test_infeasible(solve, p):
    res = solve(p.objective, p.x0, eq=p.eq, ineq=p.ineq, lower=p.lower, upper=p.upper)
    assert res.status == "infeasible", (res.status, res.constraint_violation)
    assert float(res.constraint_violation) > 1e-3


# ------------------------------------------------ checks of the problem data itself
def _violation(p, x):
    v = 0.0
    if p.eq is not None:
        v = max(v, float(jnp.max(jnp.abs(p.eq(x, None)))))
    if p.ineq is not None:
        v = max(v, float(jnp.max(jnp.maximum(p.ineq(x, None), 0.0))))
    if p.lower is not None:
        v = max(v, float(np.max(np.maximum(p.lower - np.asarray(x), 0.0))))
    if p.upper is not None:
        v = max(v, float(np.max(np.maximum(np.asarray(x) - p.upper, 0.0))))
    return v


@pytest.mark.parametrize("p", PROBLEMS + INFEASIBLE_PROBLEMS,
                         ids=_ids(PROBLEMS + INFEASIBLE_PROBLEMS))
def test_problem_data(p):
    x0 = jnp.asarray(p.x0)
    assert x0.dtype == jnp.float64 and x0.ndim == 1
    f = jax.jit(p.objective)(x0, None)
    assert f.shape == () and f.dtype == jnp.float64
    jax.grad(p.objective)(x0, None)
    for fn in (p.eq, p.ineq):
        if fn is not None:
            c = jax.jit(fn)(x0, None)
            assert c.ndim == 1 and c.dtype == jnp.float64
            assert jax.jacfwd(fn)(x0, None).shape == (c.shape[0], p.n)
    for b in (p.lower, p.upper):
        assert b is None or b.shape == (p.n,)
    if p.x_star is not None:
        xs = jnp.asarray(p.x_star)
        # x* is given to the published (rounded) digits
        assert abs(float(p.objective(xs, None)) - p.f_star) <= 1e-4 * max(1.0, abs(p.f_star))
        assert _violation(p, xs) <= 1e-5
