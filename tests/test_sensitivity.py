"""Implicit differentiation of a plan: against central differences of warm re-solves, under vmap,
and at the degenerate points (an α at its bound, a weakly active bound, a failed solve)."""
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxto.planning.jit_planner import JitPlanner
from jaxto.planning.sensitivity import Sensitivity
from jaxto.problem import scenario
from solvers.implicit import FLAGS

KEYS = ["initial.velocity.1", "object.mass", "robot.workspace_hi.1", "force.desired"]
OUTS = ["objective", "alpha", "contact_duration", "peak_force"]
TIGHT = dict(stationarity_tol=1e-10, complementarity_tol=1e-10, feasibility_tol=1e-11)


def build(name):
    planner, params = JitPlanner.from_scenario(name, TIGHT)
    sens = Sensitivity(planner)
    fig, d, status, flag = sens(params, KEYS)
    assert status == 0 and FLAGS[flag] == "ok"
    return planner, params, sens, fig, d


@pytest.fixture(scope="module")
def halt():
    return build("halt")


@pytest.fixture(scope="module")
def halt_push():
    return build("halt_push")


def central(sens, params, key, x, rel=1e-4, keys=KEYS):
    """Central differences of re-solves warm-started from the nominal x."""
    v = float(np.ravel(scenario.get_path(params, key))[0])
    h = rel * abs(v)
    fp, fm = (sens(scenario.set_path(params, key, v + s), keys, x)[0] for s in (h, -h))
    return {o: (np.asarray(fp[o]) - np.asarray(fm[o])) / (2 * h) for o in OUTS}


def assert_close(ad, fd):
    err = np.abs(np.asarray(ad) - fd)
    assert np.all(err <= 1e-4 * np.maximum(np.abs(fd), 1e-4)), (ad, fd)


@pytest.mark.parametrize("name", ["halt", "halt_push"])
def test_derivatives_match_central_differences(name, request):
    planner, params, sens, fig, d = request.getfixturevalue(name)
    for i, key in enumerate(KEYS):
        fd = central(sens, params, key, fig["x"])
        for o in OUTS:
            assert_close(d[o][i], fd[o])
    if name == "halt_push":          # α_+1 sits at its upper bound with a positive multiplier: exactly 0
        assert fig["alpha"][1] == pytest.approx(params["force"]["alpha"][1])
        assert np.all(np.abs(np.asarray(d["alpha"][:, 1])) < 1e-12)        # zero to roundoff


def test_vmap_of_grad_equals_the_pointwise_derivatives(halt):
    planner, params, sens, fig, _ = halt
    speeds = jnp.array([0.6, 0.7])                      # cold starts: 0.05 m/s off, the nominal x is a poor guess
    alpha = lambda v: planner.solve(scenario.set_path(params, "initial.velocity.1", v)).alpha[0]
    grads = jax.jit(jax.vmap(jax.grad(alpha)))(speeds)
    for v, g in zip(speeds, grads):
        f, d, status, flag = sens(scenario.set_path(params, "initial.velocity.1", v), KEYS)
        assert status == 0 and flag == 0
        assert float(g) == pytest.approx(float(d["alpha"][0, 0]), rel=1e-8)


def test_weakly_active_bound_is_flagged_and_one_sided(halt):
    """α_−1's upper bound put at the free optimum: active with a zero multiplier.  Raising the bound
    changes nothing (right derivative 0), lowering it drags α down (left derivative 1)."""
    planner, params, sens, fig, _ = halt
    keys = ["force.alpha.1", *KEYS[1:]]
    p = scenario.set_path(params, "force.alpha.1", float(fig["alpha"][0]))
    f, d, status, flag = sens(p, keys, fig["x"])
    assert status == 0 and FLAGS[flag] == "weakly_active"
    assert np.all(np.isfinite(np.asarray(d["alpha"])))
    h = 1e-4
    up = sens(scenario.set_path(p, "force.alpha.1", float(fig["alpha"][0]) + h), keys, fig["x"])[0]
    down = sens(scenario.set_path(p, "force.alpha.1", float(fig["alpha"][0]) - h), keys, fig["x"])[0]
    right = (float(up["alpha"][0]) - float(f["alpha"][0])) / h
    left = (float(f["alpha"][0]) - float(down["alpha"][0])) / h
    assert abs(right) < 1e-4 and left == pytest.approx(1.0, abs=1e-3)
    assert float(d["alpha"][0, 0]) == pytest.approx(right, abs=1e-4)


def test_failed_solve_gives_zero_derivatives_and_a_flag(halt):
    planner, params, sens, fig, _ = halt
    hopeless = scenario.set_path(params, "robot.max_force", 1.0)       # cannot halt 20 kg with 1 N
    f, d, status, flag = sens(hopeless, KEYS, fig["x"])
    assert status != 0 and FLAGS[flag] == "not_converged"
    for o in OUTS:
        assert np.all(np.asarray(d[o]) == 0.0)


def test_cli_sensitivity_json(capsys):
    from jaxto import cli
    assert cli.main(["sensitivity", "halt", "--param", "robot.workspace_hi.1", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("param", "value", "d_objective", "d_alpha", "d_contact_duration", "d_peak_force"):
        assert key in rec
    assert rec["param"] == "robot.workspace_hi.1" and set(rec["d_alpha"]) == {"-1"}
    assert rec["d_objective"] < 0 and rec["d_contact_duration"] > 0     # more room: softer, longer
    assert cli.main(["sensitivity", "halt", "--param", "object.colour"]) == 2
