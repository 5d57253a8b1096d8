"""The planner on the canonical tasks (docs/formulation.md) (independent optimum: J = 2.49636, α−1 = 2.196)."""
import numpy as np

from jaxto.planning.planner import Planner
from jaxto.problem import scenario


def test_halt_reaches_the_independent_optimum(halt):
    planner, params, plan = halt
    assert plan.status == "converged"
    assert abs(plan.objective - 2.49636) <= 1e-4
    assert abs(plan.alpha[-1] - 2.196) <= 1e-3
    assert plan.constraint_violation <= 1e-8


def test_halt_physics_invariants(halt):
    planner, params, plan = halt
    M, v0 = float(params["object"]["mass"]), np.asarray(params["initial"]["velocity"])
    # the contact impulse equals the momentum the object loses
    assert abs(plan.impulse - M * np.linalg.norm(v0)) <= 1e-6
    # the force never exceeds the desired force (the cd-DS rises monotonically towards f_d)
    assert np.max(plan.normal_force) <= float(params["force"]["desired"][0]) + 1e-9
    # impact-aware: zero force at the first contact knot, end-effector moving with the object there
    k = int(np.argmax(plan.in_contact))
    assert abs(plan.normal_force[k]) <= 1e-9
    np.testing.assert_allclose(plan.traj["cd"][k], plan.traj["yd"][k], atol=1e-8)
    # every constraint of the transcription holds at the returned point
    tr = planner.tr
    x = tr.pack({k_: np.asarray(v) for k_, v in {**plan.traj, "dt": plan.dt,
                 "alpha": np.array(list(plan.alpha.values()))}.items()})
    assert np.max(np.abs(tr.eq(x, params))) <= 1e-8
    assert np.max(tr.ineq(x, params)) <= 1e-8
    lo, hi = tr.bounds(params)
    assert np.all(x >= lo - 1e-8) and np.all(x <= hi + 1e-8)


def test_halt_push_workspace_sweep(halt_push):
    """Growing the workspace lowers α−1 and lengthens contact; α+1 stays at its bound (the paper).

    Solved by continuation from the widest workspace down (each solve warm-started from the
    previous plan), as a study would.
    """
    planner, params = halt_push
    alphas, durations, x = [], [], None
    for hi in (1.0, 0.9, 0.8, 0.7):
        plan = planner.solve(scenario.set_path(params, "robot.workspace_hi.1", hi), x0=x)
        assert plan.status == "converged", hi
        assert abs(plan.alpha[1] - 20.0) <= 1e-6
        alphas.append(plan.alpha[-1])
        durations.append(plan.contact_duration)
        x = plan.x
    assert np.all(np.diff(alphas) > 0)          # narrower workspace, stiffer halting
    assert np.all(np.diff(durations) < 0)


def test_agnostic_contact_is_short_and_hard(halt, agnostic_plan):
    plan, _ = agnostic_plan
    assert plan.status == "converged"
    assert plan.contact_duration < 0.3
    assert plan.peak_force > 5 * halt[2].peak_force
    assert plan.alpha == {}


def test_a_hot_started_solve_reaches_the_same_optimum_without_osqp_on_its_first_qp(halt, monkeypatch):
    """Hot start (the default): a neighbour's first-QP working sets replace OSQP's guess; same optimum."""
    from solvers.qp_osqp import OSQPBackend
    planner, params = Planner.from_scenario("halt")     # its own planner (the structure's build): no hot start yet
    neighbour = scenario.set_path(params, "initial.velocity", 1.05 * np.asarray(params["initial"]["velocity"]))
    calls = []
    solve = OSQPBackend.solve
    monkeypatch.setattr(OSQPBackend, "solve", lambda self, *a, **k: calls.append(1) or solve(self, *a, **k))
    planner.hot_start = False
    try:
        ref = planner.solve(neighbour)
    finally:
        planner.hot_start = True
    scratch_calls = len(calls)
    planner.solve(params)
    calls.clear()
    hot = planner.solve(neighbour)
    assert ref.status == hot.status == "converged"
    assert abs(hot.objective - ref.objective) <= 1e-8 * max(1.0, abs(ref.objective))
    np.testing.assert_allclose(hot.x, ref.x, rtol=1e-5, atol=1e-7)
    assert scratch_calls >= 1 and len(calls) < scratch_calls
    # a hot start made for another pattern of rows is ignored, not an error
    wrong = (np.ones(3, bool), np.zeros(3, bool))
    st = planner._sqp.init(np.asarray(hot.x), {"exact": wrong, "convex": wrong})
    assert st["working"] is None and st["hot_start"] is None


def test_the_merit_of_a_shorter_step_is_compiled_with_the_planner(caplog):
    """A solve whose full steps are all taken never evaluates the values alone; the first one that
    backtracks (a re-plan, mid-pipeline) must not pay their compilation."""
    import logging

    import jax
    planner, params = Planner.from_scenario("halt")
    z = np.asarray(planner._start(params)[2]) / np.asarray(planner.nlp.s)
    with jax.log_compiles(), caplog.at_level(logging.DEBUG):
        f, ce, ci = planner.nlp.values_np(z, params)
        f2, _, _ = planner.nlp.values_np(z, params)
    assert np.isfinite(f) and f == f2 and ce.shape == (planner.nlp.m_eq,) and ci.shape == (planner.nlp.m_in,)
    compiled = [r.getMessage() for r in caplog.records if "ompil" in r.getMessage()]
    assert not compiled, compiled
