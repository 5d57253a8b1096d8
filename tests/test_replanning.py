"""Re-planning tasks (jaxto.studies.pipeline.closed_loop_task): the phantom object makes a played plan tolerate the
object's position errors that the plain plan does not, and a re-plan from a mid-approach state
converges from the default guess with the margin it was built for."""
import numpy as np
import pytest

from jaxto.problem import scenario
from jaxto.studies import pipeline, scenes
from jaxto.studies.criteria import FORCE_FACTOR
from sims import metrics
from sims.friction import GRAVITY
from sims.point import c_engine
from sims.point.scene import Scene

MU, SPEED = 0.005, 0.63


@pytest.fixture(scope="module")
def setup(halt_friction):
    planner, params = halt_friction
    params = scenario.set_path(params, "initial.velocity", [0.0, SPEED, 0.0])
    ini = params["initial"]
    state = (np.asarray(ini["position"]), np.asarray(ini["velocity"]), np.asarray(ini["ee_position"]), np.zeros(3), MU)
    return planner, params, state


def _task(params, state, planner, margin, closing, acceleration=1.0):
    """The pipeline's task with the given margin, closing speed and share of the acceleration limit, its
    lead time from a first solve."""
    old = pipeline.CONTACT_MARGIN, pipeline.CLOSING_SPEED
    pipeline.CONTACT_MARGIN, pipeline.CLOSING_SPEED = margin, closing
    try:
        lead = planner.solve(pipeline.closed_loop_task(params, *state, 0.0, margin, acceleration=acceleration)).contact_start
        return pipeline.closed_loop_task(params, *state, lead, margin, acceleration=acceleration)
    finally:
        pipeline.CONTACT_MARGIN, pipeline.CLOSING_SPEED = old


def _succeeds(plan, params, ahead):
    """The plan played (C engine) against the real object of `params` placed `ahead` m further along its
    motion: halted, contact kept, peak within FORCE_FACTOR × planned (jaxto.studies.criteria's success, divergence aside)."""
    sc = Scene(dim=3, object_mass=20.0, half_size=0.1, rolling_friction=MU)
    ref = scenes.reference(plan, sc, scenes.steps_for([plan], sc, 0.8))
    real = scenario.set_path(params, "initial.position", [0.0, ahead, 0.0])
    tr = c_engine.run_one(sc, ref, *scenes.initial_state(sc, real))
    m = metrics.evaluate(tr, sc.timestep, plan.normal, 0.1, *scenes.workspace(params))
    return bool(m["success"]) and m["peak_force"] <= FORCE_FACTOR * plan.peak_force


def test_the_phantom_tolerates_position_errors_the_plain_plan_does_not(setup):
    planner, params, state = setup
    plain = planner.solve(_task(params, state, planner, 0.0, 0.0))
    phantom = planner.solve(_task(params, state, planner, pipeline.CONTACT_MARGIN, pipeline.CLOSING_SPEED))
    assert plain.status == "converged" and phantom.status == "converged"
    assert not _succeeds(plain, params, 1e-3)          # 1 mm early: the tip is still turning at a_max
    assert _succeeds(phantom, params, 1e-3) and _succeeds(phantom, params, -1.5e-3)


def test_a_mid_approach_replan_converges_with_its_margin(setup):
    planner, params, state = setup
    first = planner.solve(_task(params, state, planner, pipeline.CONTACT_MARGIN, pipeline.CLOSING_SPEED,
                                pipeline.RESERVE))
    t = 0.25                                           # the tip is rushing towards the object
    c, cd = (np.array([np.interp(t, first.time, first.traj[k][:, j]) for j in range(3)]) for k in ("c", "cd"))
    assert cd[1] < -0.3
    u = np.array([0.0, 1.0, 0.0])
    y, yd = (SPEED * t - 0.5 * MU * GRAVITY * t**2) * u, (SPEED - MU * GRAVITY * t) * u     # the real object
    lead = first.contact_start - t
    p = pipeline.closed_loop_task(params, y, yd, c, cd, MU, lead)
    assert pipeline.matchable(p)
    plan = planner.solve(p)
    assert plan.status == "converged" and plan.iterations <= pipeline.MAX_ITERATIONS
    assert plan.constraint_violation < 1e-6
    np.testing.assert_allclose(plan.traj["cd"][0], cd, atol=1e-8)
    assert np.abs(plan.traj["cdd"]).max() <= pipeline.RESERVE * 10.0 + 1e-6
    # the real object (independently: constant friction deceleration) is CONTACT_MARGIN + CLOSING_SPEED ×
    # (lead − T) behind the tip's planned contact point at the re-plan's contact time T
    T = plan.contact_start
    k = int(np.argmax(plan.in_contact))
    real = (SPEED * (t + T) - 0.5 * MU * GRAVITY * (t + T) ** 2)
    gap = plan.traj["c"][k] @ u - real - 0.1
    expected = pipeline.CONTACT_MARGIN + pipeline.CLOSING_SPEED * (lead - T)
    assert abs(gap - expected) < 5e-5 and 0.5 * pipeline.CONTACT_MARGIN < gap
