"""The robust formulation ([robust]): its constraints hold on the solved plan, a restriction never
improves the optimum, the jitted planner agrees with the osqp one, bad input names the key."""
import subprocess
import sys

import jax
import numpy as np
import pytest

from jaxto.planning.jit_planner import JitPlanner
from jaxto.planning.planner import Planner
from jaxto.problem import robust_approach, scenario
from jaxto.problem.transcription import Transcription

SECTION = {"max_advance": 0.0, "velocity_interval": [0.9, 1.2], "scaled_limits": True}
RELAXED = {"robust.max_advance": 100.0, "robust.velocity_interval": np.array([1.0, 1.0])}   # the canonical problem


def small(section=None):
    """`halt` along its line of motion (dimension 1) on a short horizon (free 5, halting 10 knots),
    with an optional [robust] section."""
    raw = scenario.read("halt")
    raw["dimension"] = 1
    for sect, key in (("initial", "position"), ("initial", "velocity"), ("initial", "ee_position"),
                      ("goal", "velocity"), ("robot", "workspace_lo"), ("robot", "workspace_hi")):
        raw[sect][key] = raw[sect][key][1:2]
    raw["phase"] = [{"mode": "free", "knots": 5}, {"mode": "contact", "stage": -1, "knots": 10}]
    if section is not None:
        raw["robust"] = dict(section)
    return scenario.parse(raw)


def with_values(params, values):
    for key, v in values.items():
        params = scenario.set_path(params, key, v)
    return params


@pytest.fixture(scope="module")
def plans():
    """One planner of the robust structure: its plan, and the plan with the robust values relaxed."""
    structure, params = small(SECTION)
    planner = Planner(structure, params)
    return planner, params, planner.solve(params), planner.solve(with_values(params, RELAXED))


def away_speed(plan):
    """The end-effector's speed along the object's motion (−n·ċ) at every knot."""
    return -(plan.traj["cd"] @ plan.normal)


def test_no_section_leaves_the_canonical_problem(plans):
    structure, params = scenario.load("halt")
    assert structure.robust is None and "robust" not in params
    planner, robust_params, plan, _ = plans                     # relaxed values: canonical rows and bounds
    canonical, canonical_params = small()
    tr, tr0 = planner.tr, Transcription(canonical)
    relaxed = with_values(robust_params, RELAXED)
    for a, b in zip(tr.bounds(relaxed), tr0.bounds(canonical_params)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(tr.eq(plan.x, relaxed), tr0.eq(plan.x, canonical_params))
    g, g0 = tr.ineq(plan.x, relaxed), tr0.ineq(plan.x, canonical_params)
    np.testing.assert_array_equal(g[:len(g0)], g0)
    assert len(g) == len(g0) + 5 and np.all(g[len(g0):] < -99)   # + the 5 inactive advance rows


def test_the_solved_plan_satisfies_the_robust_constraints(plans):
    planner, params, plan, _ = plans
    assert plan.status == "converged" and plan.constraint_violation <= 1e-8
    j = robust_approach.approach(planner.structure)
    assert len(j) == 5
    u = away_speed(plan)
    assert np.all(u[j] >= -1e-8), "a free-motion knot moves toward the object"
    v, hi = float(np.linalg.norm(params["initial"]["velocity"])), SECTION["velocity_interval"][1]
    a_max, f_max = float(params["robot"]["max_acceleration"]), float(params["robot"]["max_force"])
    assert np.max(np.abs(plan.traj["cdd"])) * hi**2 <= a_max + 1e-8     # time-scaled to the fastest speed
    assert plan.peak_force * hi**2 <= f_max + 1e-8
    M = float(params["object"]["mass"])
    assert abs(plan.impulse - M * v) <= 1e-6                             # contact impulse = momentum change


def test_a_restriction_cannot_improve_the_optimum(plans):
    planner, params, robust_plan, nominal = plans
    assert nominal.status == "converged"
    assert np.min(away_speed(nominal)[:5]) < -0.1          # the canonical optimum rushes toward the object
    assert robust_plan.objective >= nominal.objective + 1e-3  # the robust rows are active: strictly worse
    for key, value in (("robust.max_advance", 0.1), ("robust.velocity_interval", np.array([0.9, 1.1]))):
        eased = planner.solve(scenario.set_path(params, key, value))    # a looser restriction: between the two
        assert eased.status == "converged"
        assert nominal.objective - 1e-9 <= eased.objective <= robust_plan.objective + 1e-9


def test_the_jit_planner_agrees_with_the_osqp_planner(plans):
    planner, params, ref, _ = plans
    sol = jax.jit(JitPlanner(planner.structure, params).solve)(params)
    assert sol.status_names == ["converged"]
    assert abs(float(sol.objective) - ref.objective) <= 1e-6 * abs(ref.objective)
    np.testing.assert_allclose(np.asarray(sol.alpha), [ref.alpha[-1]], rtol=1e-6)
    assert abs(float(sol.contact_duration) - ref.contact_duration) <= 1e-6


@pytest.mark.parametrize("section, key", [
    ({"max_advance": -0.1}, "robust.max_advance"),
    ({"max_advance": True}, "robust.max_advance"),
    ({"velocity_interval": [1.1, 1.3]}, "robust.velocity_interval"),
    ({"velocity_interval": [0.9]}, "robust.velocity_interval"),
    ({"velocity_interval": [0.9, "fast"]}, "robust.velocity_interval.1"),
    ({"scaled_limits": True}, "robust.scaled_limits"),
    ({"scaled_limits": "yes", "velocity_interval": [0.9, 1.1]}, "robust.scaled_limits"),
    ({"no_advance": True}, "robust.no_advance"),
])
def test_bad_robust_input_names_the_key(section, key):
    with pytest.raises(scenario.ScenarioError, match=key.replace(".", r"\.")):
        small(section)


def test_traced_values_out_of_range_are_caught():
    structure, params = small(SECTION)
    for key, value in (("robust.velocity_interval", np.array([0.8, 0.9])), ("robust.max_advance", -1.0)):
        with pytest.raises(scenario.ScenarioError, match=key.replace(".", r"\.")):
            scenario.check_params(scenario.set_path(params, key, value), structure)


def test_the_cli_exits_2_on_a_bad_robust_section(tmp_path):
    raw = (scenario.importlib.resources.files("jaxto.scenarios") / "halt.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(raw + "\n[robust]\nvelocity_interval = [0.9, 0.95]\n")
    r = subprocess.run([sys.executable, "-m", "jaxto", "plan", str(bad)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "robust.velocity_interval" in r.stderr and "Traceback" not in r.stderr
