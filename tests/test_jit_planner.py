"""The planner as a pure JAX function: jax.jit and jax.vmap from user code, against the osqp back-end."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxto.planning.jit_planner import JitPlanner
from jaxto.problem import scenario


@pytest.fixture(scope="module")
def jit_halt(halt):
    planner, params, plan = halt
    return JitPlanner(planner.structure, params), params, plan


def _with_velocity(params, v):
    q = jax.tree_util.tree_map(lambda a: a, params)
    q["initial"]["velocity"] = q["initial"]["velocity"].at[1].set(v)
    return q


def test_jit_solve_matches_the_osqp_backend(jit_halt):
    jp, params, ref = jit_halt
    sol = jax.jit(jp.solve)(params)
    assert sol.status_names == ["converged"]
    assert abs(float(sol.objective) - ref.objective) <= 1e-6 * abs(ref.objective)
    assert abs(float(sol.alpha[0]) - ref.alpha[-1]) <= 1e-5
    M, v0 = float(params["object"]["mass"]), float(params["initial"]["velocity"][1])
    assert abs(float(sol.impulse) - M * v0) <= 1e-6
    assert float(sol.constraint_violation) <= 1e-8
    assert abs(float(sol.contact_duration) - ref.contact_duration) <= 1e-5
    assert abs(float(sol.peak_force) - ref.peak_force) <= 1e-4


def test_vmap_batch_equals_single_solves_and_the_osqp_backend(jit_halt, halt):
    jp, params, _ = jit_halt
    planner = halt[0]
    vs = jnp.asarray([0.5, 0.8])
    batch = jax.jit(jax.vmap(lambda v: jp.solve(_with_velocity(params, v))))(vs)
    assert batch.status_names == ["converged", "converged"]
    single = jax.jit(jp.solve)
    for i, v in enumerate(vs):
        one = single(_with_velocity(params, v))
        np.testing.assert_allclose(batch.x[i], one.x, rtol=1e-7, atol=1e-9)
        ref = planner.solve(_with_velocity(params, v))
        assert ref.status == "converged"
        assert abs(float(batch.objective[i]) - ref.objective) <= 1e-6 * abs(ref.objective)
        M = float(params["object"]["mass"])
        assert abs(float(batch.impulse[i]) - M * float(v)) <= 1e-6


def test_unknown_qp_backend_is_rejected():
    from jaxto.planning.planner import Planner
    structure, params = scenario.load("halt")
    with pytest.raises(ValueError, match="qp"):
        Planner(structure, params, {"qp": "cvx"})
