"""The batched planner (QPs by the interior-point method): one jitted, vmapped, differentiated call against the osqp planner.

One compiled function serves every test: value and ẏ₀-gradient of the objective, vmapped over 8 tasks
(7 across the envelope, 1 whose workspace is too short to halt in).
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxto.planning.jit_planner import JitPlanner
from jaxto.problem import scenario

KEY = "initial.velocity.1"
# mass, speed, workspace low end and length, start (fraction of the length), desired force, acceleration limit
TASKS = [(5.0, 0.3, 0.15, 0.5, 0.2, 15.0, 5.0), (30.0, 0.9, 0.35, 1.0, 0.8, 40.0, 15.0),
         (12.0, 0.6, 0.2, 0.7, 0.5, 25.0, 8.0), (25.0, 0.45, 0.3, 0.55, 0.3, 18.0, 12.0),
         (8.0, 0.8, 0.25, 0.9, 0.7, 35.0, 6.0), (18.0, 0.7, 0.15, 0.8, 0.4, 30.0, 10.0),
         (20.0, 0.55, 0.3, 0.6, 0.6, 20.0, 14.0)]
INFEASIBLE = (20.0, 0.7, 0.45, 0.3 * 20.0 * 0.7**2 / (2 * 20.0), 0.5, 20.0, 10.0)   # 0.3 of the travel in contact


def _task(params, mass, speed, lo, length, frac, f_d, a_max):
    p = scenario.set_path(params, "object.mass", mass)
    p = scenario.set_path(p, "robot.workspace_lo.1", lo)
    p = scenario.set_path(p, "robot.workspace_hi.1", lo + length)
    p = scenario.set_path(p, "initial.ee_position.1", lo + frac * length)
    p = scenario.set_path(p, "force.desired", f_d)
    return scenario.set_path(p, "robot.max_acceleration", a_max), speed


@pytest.fixture(scope="module")
def batch(halt):
    planner, params, _ = halt
    jp = JitPlanner(planner.structure, params, {"qp": "ipm"})
    tasks = [_task(params, *t) for t in TASKS + [INFEASIBLE]]
    stacked = jax.tree.map(lambda *v: jnp.stack([jnp.asarray(x) for x in v]), *[p for p, _ in tasks])
    speeds = jnp.asarray([v for _, v in tasks])

    def objective(p, v):
        sol = jp.solve(scenario.set_path(p, KEY, v))
        return sol.objective, sol

    fn = jax.jit(jax.vmap(jax.value_and_grad(objective, argnums=1, has_aux=True)))
    (obj, sol), grad = fn(stacked, speeds)
    refs = [planner.solve(scenario.set_path(p, KEY, v)) for p, v in tasks[:len(TASKS)]]
    return fn, stacked, speeds, obj, sol, grad, refs, planner.structure


def test_every_member_equals_the_osqp_planner(batch):
    _, _, _, obj, sol, _, refs, structure = batch
    status = sol.status_names
    for i, ref in enumerate(refs):
        assert ref.status == "converged" and status[i] == "converged", (i, ref.status, status[i])
        assert abs(float(obj[i]) - ref.objective) <= 1e-6 * abs(ref.objective), (i, float(obj[i]), ref.objective)
        alpha = np.asarray(sol.alpha[i])
        assert np.max(np.abs(alpha - [ref.alpha[s] for s in structure.stages])) <= 1e-6, (i, alpha, ref.alpha)
        assert float(sol.constraint_violation[i]) <= 1e-8


def test_an_infeasible_member_says_so_while_its_neighbours_converge(batch):
    _, _, _, _, sol, grad, _, _ = batch
    status = sol.status_names
    assert status[-1] == "infeasible"
    assert status[:-1] == ["converged"] * len(TASKS)
    assert float(sol.constraint_violation[-1]) > 1e-3
    assert float(grad[-1]) == 0.0            # no derivative at a point that is no solution


def test_the_batched_gradient_agrees_with_finite_differences(batch):
    fn, stacked, speeds, _, sol, grad, _, _ = batch
    h = 1e-5
    feasible = jax.tree.map(lambda v: v.at[-1].set(v[0]), (stacked, speeds))   # no infeasible member to wait for
    (up, _), _ = fn(feasible[0], feasible[1] + h)     # the same compiled function: the whole batch moved by ±h
    (down, _), _ = fn(feasible[0], feasible[1] - h)
    fd = (np.asarray(up) - np.asarray(down)) / (2 * h)
    g = np.asarray(grad)
    for i in range(len(TASKS)):
        assert int(sol.sensitivity_flag[i]) == 0, (i, int(sol.sensitivity_flag[i]))
        assert abs(g[i] - fd[i]) <= 1e-5 * max(1.0, abs(fd[i])), (i, g[i], fd[i])
