"""Reliability: random feasible tasks of the envelope converge and obey the physics; impossible
tasks are reported infeasible; non-finite function values never leak out of the solver.

The property envelope (slightly inside the documented envelope): mass 8–25 kg, speed 0.35–0.8 m/s, a
workspace 0.6–1.0 m long from y = 0.2–0.3, the end-effector starting 30–60 % along it, desired
force 15–40 N, acceleration limit 6–15 m/s², and the force-limited halting distance
M v² / (2 f_d) at most 35 % of the workspace.
"""
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import solvers
from jaxto.problem import scenario

sys.path.insert(0, str(Path(__file__).parents[1] / "scripts"))

SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
TOL = 1e-8


def task(params, mass, speed, lo, length, frac, f_d, a_max, y_goal=None):
    p = scenario.set_path(params, "object.mass", mass)
    p = scenario.set_path(p, "initial.velocity.1", speed)
    p = scenario.set_path(p, "robot.workspace_lo.1", lo)
    p = scenario.set_path(p, "robot.workspace_hi.1", lo + length)
    p = scenario.set_path(p, "initial.ee_position.1", lo + frac * length)
    p = scenario.set_path(p, "force.desired", f_d)
    p = scenario.set_path(p, "robot.max_acceleration", a_max)
    return p if y_goal is None else scenario.set_path(p, "goal.position.1", y_goal)


def check_physics(planner, params, plan, f_cap):
    """Impulse = momentum change, 0 ≤ n·f ≤ f_cap, and every constraint at the plan to 1e-8."""
    M = float(params["object"]["mass"])
    dv = np.linalg.norm(plan.traj["yd"][0] - plan.traj["yd"][-1])
    assert abs(plan.impulse - M * dv) <= 1e-6 * max(1.0, M * dv)
    assert np.min(plan.normal_force) >= -TOL and np.max(plan.normal_force) <= f_cap + TOL
    tr, x = planner.tr, jnp.asarray(plan.x)
    assert np.max(np.abs(tr.eq(x, params))) <= TOL
    assert np.max(tr.ineq(x, params)) <= TOL
    lo, hi = tr.bounds(params)
    assert np.all(x >= lo - TOL) and np.all(x <= hi + TOL)


envelope = dict(mass=st.floats(8, 25), speed=st.floats(0.35, 0.8), lo=st.floats(0.2, 0.3),
                length=st.floats(0.6, 1.0), frac=st.floats(0.3, 0.6), f_d=st.floats(15, 40),
                a_max=st.floats(6, 15))


@settings(max_examples=6, **SETTINGS)
@given(**envelope)
def test_halting_tasks_converge_and_obey_the_physics(halt, mass, speed, lo, length, frac, f_d, a_max):
    assume(mass * speed**2 / (2 * f_d) <= 0.35 * length)
    planner, params, _ = halt
    p = task(params, mass, speed, lo, length, frac, f_d, a_max)
    plan = planner.solve(p)
    assert plan.status == "converged", plan.info
    check_physics(planner, p, plan, f_d)


@settings(max_examples=4, **SETTINGS)
@given(**envelope, goal=st.floats(0.05, 0.15))
def test_halt_and_push_tasks_converge_and_obey_the_physics(halt_push, mass, speed, lo, length, frac, f_d,
                                                           a_max, goal):
    assume(mass * speed**2 / (2 * f_d) <= 0.35 * length)
    planner, params = halt_push
    p = task(params, mass, speed, lo, length, frac, f_d, a_max, y_goal=lo + goal - 0.1)
    plan = planner.solve(p)
    assert plan.status == "converged", plan.info
    check_physics(planner, p, plan, float(p["robot"]["max_force"]))
    assert abs(plan.traj["y"][-1][1] - float(p["goal"]["position"][1])) <= TOL


def test_light_fast_halt_push_converges_to_ipopts_optimum(halt_push):
    """Once a known gap (stalled at J = -19.2413 after 200 iterations; found by a random draw of
    the test above): converges since the QPs are solved coarsely and polished on the active set."""
    casadi_peer = pytest.importorskip("casadi_peer")
    planner, params = halt_push
    p = task(params, 8.0, 0.5, 0.25, 1.0, 0.5, 31.0, 6.0, y_goal=0.25 + 0.125 - 0.1)
    plan = planner.solve(p)
    assert plan.status == "converged", plan.info
    check_physics(planner, p, plan, float(p["robot"]["max_force"]))
    raw = scenario.read("halt_push")
    raw["object"]["mass"], raw["initial"]["velocity"][1], raw["force"]["desired"] = 8.0, 0.5, 31.0
    raw["robot"]["workspace_lo"][1], raw["robot"]["workspace_hi"][1] = 0.25, 1.25
    raw["initial"]["ee_position"][1], raw["robot"]["max_acceleration"] = 0.75, 6.0
    raw["goal"]["position"][1] = 0.275
    ref = casadi_peer.build(raw).solve()
    assert ref["success"]
    assert abs(plan.objective - ref["objective"]) <= 1e-6 * max(1.0, abs(ref["objective"]))


def test_narrow_halt_push_converges_from_the_default_guess_to_ipopts_optimum(halt_push):
    """workspace_hi.1 = 0.7: once reachable only by continuation from 0.8."""
    casadi_peer = pytest.importorskip("casadi_peer")
    planner, params = halt_push
    plan = planner.solve(scenario.set_path(params, "robot.workspace_hi.1", 0.7))
    raw = scenario.read("halt_push")
    raw["robot"]["workspace_hi"][1] = 0.7
    ref = casadi_peer.build(raw).solve()
    assert plan.status == "converged" and ref["success"]
    assert abs(plan.objective - ref["objective"]) <= 1e-6 * max(1.0, abs(ref["objective"]))


@settings(max_examples=2, **SETTINGS)
@given(mass=st.floats(10, 25), speed=st.floats(0.5, 0.8), f_d=st.floats(15, 30))
def test_a_workspace_too_short_to_halt_in_is_reported_infeasible(halt, mass, speed, f_d):
    """The cd-DS force never exceeds f_d, so the object travels at least M v² / (2 f_d) in contact,
    and the end-effector rides on it inside the workspace: a workspace 0.3 of that cannot halt it."""
    planner, params, _ = halt
    length = 0.3 * mass * speed**2 / (2 * f_d)
    p = task(params, mass, speed, 0.45, length, 0.5, f_d, 10.0)
    plan = planner.solve(p)
    assert plan.status == "infeasible"
    assert plan.info["blocking"] in set(planner.options["row_labels"]["eq"]) | set(planner.options["row_labels"]["ineq"])
    assert np.isfinite(plan.objective) and np.all(np.isfinite(plan.x))


def test_nan_outside_the_domain_is_backtracked_from():
    """min x − 2√x (optimum x = 1): the first Newton step from x = 4 lands at x = −4, where √x is NaN."""
    res = solvers.solve(lambda x, p: x[0] - 2 * jnp.sqrt(x[0]), jnp.array([4.0]))
    assert res.status == "converged"
    assert abs(res.x[0] - 1.0) <= 1e-6
    assert all(np.all(np.isfinite(v)) for v in (res.x, res.objective, *res.multipliers.values()))


def test_a_nan_start_fails_without_leaking_nan():
    res = solvers.solve(lambda x, p: jnp.sum(jnp.log(x)), jnp.array([-1.0, 2.0]),
                        eq=lambda x, p: x[:1] + x[1:] - 1.0)
    assert res.status == "failed" and "non-finite" in res.info["reason"]
    assert not np.isnan(res.objective) and np.all(np.isfinite(res.x))
