"""The rigid object model: translational optimum through the centre, derivatives, angular momentum, validation."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxto import body, object_models, scenario
from jaxto.planner import Planner
from jaxto.scenario import ScenarioError


def _small(raw, **object_keys):
    raw = dict(raw, dimension=2, phase=[{"mode": "free", "knots": 4}, {"mode": "contact", "stage": -1, "knots": 8}])
    raw["initial"] = {"position": [0.0, 0.0], "velocity": [0.0, 0.65], "ee_position": [0.0, 0.5]}
    raw["goal"] = {"velocity": [0.0, 0.0]}
    raw["robot"] = dict(raw["robot"], workspace_lo=[-0.1, 0.2], workspace_hi=[0.1, 1.0])
    raw["object"] = dict(raw["object"], **object_keys)
    return raw


def test_through_centre_the_rigid_model_has_the_translational_optimum():
    raw = scenario.read("halt")
    out = []
    for keys in ({}, {"model": "rigid"}):
        s, p = scenario.parse(_small(raw, **keys))
        plan = Planner(s, p).solve(p)
        assert plan.status == "converged"
        out.append(plan)
    a, b = out
    assert abs(a.objective - b.objective) < 1e-8
    assert np.max(np.abs(b.traj["th"])) < 1e-12 and np.max(np.abs(b.traj["om"])) < 1e-12
    assert abs(a.alpha[-1] - b.alpha[-1]) < 1e-6


def test_euler_angle_rates_give_the_body_rates():
    th = jnp.array([0.3, -0.4, 1.1])
    om = jnp.array([0.7, -0.2, 0.5])
    R = body.rotation(th)
    Rdot = jax.jvp(body.rotation, (th,), (body.angle_rates(th, om),))[1]
    W = np.asarray(R.T @ Rdot)                 # hat(ω_body)
    np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], om, atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_jacobians_match_central_differences(dim):
    raw = scenario.read("halt_offcentre" if dim == 2 else "halt")
    raw["phase"] = [{"mode": "free", "knots": 2}, {"mode": "contact", "stage": -1, "knots": 2},
                    {"mode": "contact", "stage": 1, "knots": 2}]
    raw["object"] = dict(raw["object"], model="rigid", contact_point=[0.26, 0.3], inertia=0.1 if dim == 2 else [0.1, 0.2, 0.3])
    s, p = scenario.parse(raw)
    tr = object_models.transcription(s)
    rng = np.random.default_rng(0)
    x = tr.coasting_guess(p) + 0.1 * rng.standard_normal(tr.n)
    x = x.at[tr.n_knot_vars:].set(jnp.abs(x[tr.n_knot_vars:]) + 0.05).at[-1].set(0.27)
    h, E = 1e-6, jnp.eye(tr.n)
    for fn in (tr.eq, tr.ineq):
        J = np.asarray(jax.jit(jax.jacfwd(fn))(x, p))
        col = jax.jit(jax.vmap(lambda e: (fn(x + h * e, p) - fn(x - h * e, p)) / (2 * h)))
        fd = np.asarray(col(E)).T
        np.testing.assert_allclose(J, fd, atol=1e-6, rtol=1e-6)


@pytest.mark.parametrize("change, key", [
    ({"object": {"shape": "box"}}, "object.shape"),                                 # needs the rigid model
    ({"object": {"model": "spinning"}}, "object.model"),
    ({"object": {"model": "rigid", "shape": "cone"}}, "object.shape"),
    ({"object": {"model": "rigid", "shape": "spline", "points": [[0.1, 0], [0, 0.1], [-0.1, 0], [0, -0.1]]}},
     "object.contact_point"),
    ({"object": {"model": "rigid", "shape": "spline", "contact_point": 0.1,
                 "points": [[0, -0.1], [-0.1, 0], [0, 0.1], [0.1, 0]]}}, "object.points"),   # clockwise
    ({"object": {"model": "rigid", "shape": "spline", "contact_point": 0.1,
                 "points": [[0.3, 0], [0.2, 0.1], [0.1, 0], [0.2, -0.1]]}}, "object.points"),  # off-centre origin
    ({"object": {"model": "rigid", "inertia": -1.0}}, "object.inertia"),
    ({"object": {"model": "rigid", "contact_point": [0.1, 0.2]}}, "object.contact_point"),     # crosses a corner
    ({"goal": {"velocity": [0, 0, 0], "spin": -1.0}, "object": {"model": "rigid"}}, "goal.spin"),
])
def test_rigid_keys_are_validated(change, key):
    raw = scenario.read("halt")
    for sect, table in change.items():
        raw[sect] = dict(raw.get(sect, {}), **table)
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        scenario.parse(raw)
