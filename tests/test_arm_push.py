"""halt_push on the arm within its stiffness limit (C engine), and a stiffness limit below what a task needs."""
import jax
import numpy as np
import pytest

from jaxto.planning.planner import Planner
from jaxto.problem import scenario
from jaxto.problem.transcription import Transcription
from jaxto.studies import handover, scenes
from sims import controller
from sims.arm import controller as arm_controller
from sims.arm.scene import ArmScene


@pytest.fixture(scope="module")
def pushed():
    return handover.play("arm", "c", hold=0.1)


def test_halt_push_on_the_arm_keeps_contact_reaches_the_goal_and_its_planned_peak(pushed):
    s = pushed
    assert s["status"] == "converged"
    assert s["max_stiffness"] is not None and s["stiffness"]["1"] <= s["max_stiffness"] * (1 + 1e-9)
    assert s["stiffness"]["1"] >= 0.99 * s["max_stiffness"]          # the pushing stage as stiff as allowed
    assert not s["contact_lost"] and s["max_gap_in_contact"] < 1e-3   # contact kept through the hand-over
    assert s["handover_force"] > 1.0 and s["least_force_near_handover"] > 0.5 * s["planned_handover_force"]
    assert abs(s["handover_force"] - s["planned_handover_force"]) <= 0.1 * s["planned_handover_force"]
    assert s["position_error"] <= 0.01                                # the object pushed to y* within 1 cm
    assert s["peak_error"] <= 0.1                                     # the measured peak within 10 % of the plan


def test_the_arms_limit_follows_its_rule():
    sc = ArmScene(object_mass=20.0)
    n = np.array([0.0, -1.0, 0.0])
    points = np.array([[0.0, y, 0.0] for y in (0.3, 0.7, 1.0)])
    masses = [sc.apparent_mass(p, n) for p in points]
    assert 1.0 < min(masses) < 10.0
    k = sc.max_stiffness(n, np.vstack([points, [[0.0, 3.0, 0.0]]]))      # an unreachable point is skipped
    assert k == pytest.approx(min(masses) ** 2 / (4 * 20.0 * arm_controller.CONTROL_PERIOD**2), rel=1e-12)
    assert ArmScene(object_mass=40.0).max_stiffness(n, points) == pytest.approx(k / 2, rel=1e-9)
    with pytest.raises(ValueError, match="reaches none"):
        sc.max_stiffness(n, [[0.0, 3.0, 0.0]])


def test_the_tasks_for_each_robot():
    structure, params = scenes.task("halt", "point")                   # the point robot: no limit, unchanged
    assert not structure.stiffness_limit and "max_stiffness" not in params["robot"]
    structure, params = scenes.task("halt_push", "arm")
    assert structure.stiffness_limit
    line = scenes.workspace_line(params)
    assert line[:, 1].min() == pytest.approx(0.2) and line[:, 1].max() == pytest.approx(1.0)
    assert np.allclose(line[:, [0, 2]], 0.0)
    k = float(params["robot"]["max_stiffness"])
    assert k == pytest.approx(scenes.scene(params, "arm").max_stiffness(np.array([0.0, -1.0, 0.0]), line))
    raw = scenario.read("halt_push")                                   # a scenario's own limit is kept
    raw["robot"]["max_stiffness"] = 3000.0
    structure, params = scenes.limited(*scenario.parse(raw), "arm")
    assert float(params["robot"]["max_stiffness"]) == 3000.0


def test_the_arm_applies_a_stages_gains_along_n_only():
    n = np.array([0.0, -1.0, 0.0])
    row = controller.Reference(c=np.zeros(3), cd=np.zeros(3), cdd=np.zeros(3), fn=np.float64(0.0),
                               stiffness=np.float64(8000.0), damping=np.float64(800.0), k_free=np.float64(5000.0),
                               b_free=np.float64(245.0), normal=n)
    c, cd = np.array([1e-3, 2e-3, -1e-3]), np.array([0.01, 0.02, 0.03])
    f = arm_controller.cartesian_force(np, row, c, cd, True)
    assert f[1] == pytest.approx(-8000.0 * 2e-3 - 800.0 * 0.02)                       # along n: the stage's gains
    assert f[[0, 2]] == pytest.approx(-5000.0 * c[[0, 2]] - 245.0 * cd[[0, 2]])       # across n: the free ones
    free = arm_controller.cartesian_force(np, row, c, cd, False)
    assert free == pytest.approx(-5000.0 * c - 245.0 * cd)


@pytest.fixture(scope="module")
def limited_halt():
    structure, params = scenario.with_stiffness_limit(*scenario.load("halt"), 1e4)
    return Planner(structure, params), params


def test_a_limit_above_the_need_leaves_the_plan(limited_halt, halt):
    planner, params = limited_halt
    plan = planner.solve(params)
    assert plan.status == "converged" and abs(plan.objective - halt[2].objective) <= 1e-6


@pytest.mark.parametrize("fraction", [0.5, 0.9])
def test_a_limit_below_what_the_task_needs_is_infeasible(limited_halt, halt, fraction):
    """halt needs K = M α−1² = 96.5 N/m to halt within its workspace; below, no plan exists."""
    planner, params = limited_halt
    need = halt[2].mass * halt[2].alpha[-1] ** 2
    plan = planner.solve(scenario.set_path(params, "robot.max_stiffness", fraction * need))
    assert plan.status == "infeasible"
    labels = planner.options["row_labels"]
    assert plan.info["blocking"] in set(labels["eq"]) | set(labels["ineq"])      # the certificate names a group
    assert plan.alpha[-1] <= np.sqrt(fraction * need / plan.mass) * (1 + 1e-9)    # α never beyond the limit


@pytest.mark.parametrize("limit", [15.0])
def test_a_limit_far_below_the_need_is_infeasible_never_failed(limited_halt, limit):
    """A sixth of the 96.5 N/m that halt needs and less: the elastic steps' merit weight grows to its
    cap (the Hessian's multipliers with it) before the violation is stationary; still "infeasible"."""
    planner, params = limited_halt
    plan = planner.solve(scenario.set_path(params, "robot.max_stiffness", limit))
    assert plan.status == "infeasible", plan.info
    labels = planner.options["row_labels"]
    assert plan.info["blocking"] in set(labels["eq"]) | set(labels["ineq"])
    assert plan.alpha[-1] <= np.sqrt(limit / plan.mass) * (1 + 1e-9)


def test_the_limit_is_a_traced_parameter(limited_halt):
    planner, params = limited_halt
    tr = Transcription(planner.structure)
    mass = float(params["object"]["mass"])

    def alpha_hi(k):
        return tr.bounds(scenario.set_path(params, "robot.max_stiffness", k))[1][-1]

    assert float(jax.jit(alpha_hi)(80.0)) == pytest.approx(np.sqrt(80.0 / mass))
    assert float(jax.grad(alpha_hi)(80.0)) == pytest.approx(0.5 / np.sqrt(80.0 * mass))
    assert np.allclose(jax.vmap(alpha_hi)(np.array([20.0, 1e5])), [1.0, 20.0])     # capped, then force.alpha's
