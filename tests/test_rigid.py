"""The rigid object model: translational optimum through the centre, derivatives, angular momentum, validation."""
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from jaxto.planning.planner import Planner
from jaxto.problem import body, object_models, scenario, surfaces
from jaxto.problem.scenario import ScenarioError
from jaxto.studies import scenes


@pytest.fixture(scope="module")
def rigid():
    """One rigid Planner (the structure of `halt` with object.model = "rigid"); off-centre and through-centre plans."""
    structure, off = scenario.load("halt_offcentre")
    raw = scenario.read("halt")
    raw["object"] = dict(raw["object"], model="rigid")
    centre_structure, centre = scenario.parse(raw)
    assert centre_structure == structure
    planner = Planner(structure, off)
    return planner, off, planner.solve(off), planner.solve(centre)


def test_through_centre_the_rigid_model_has_the_translational_optimum(halt, rigid):
    reference, plan = halt[2], rigid[3]
    assert plan.status == "converged"
    assert abs(plan.objective - reference.objective) < 1e-8
    assert np.max(np.abs(plan.traj["th"])) < 1e-12 and np.max(np.abs(plan.traj["om"])) < 1e-12
    assert abs(plan.alpha[-1] - reference.alpha[-1]) < 1e-6


def test_off_centre_halt_converges_and_balances_angular_momentum(rigid):
    planner, p, plan, _ = rigid
    assert plan.status == "converged"
    tr, goal = plan.traj, p["goal"]
    om, th, y, c, f = tr["om"], tr["th"], tr["y"], tr["c"], tr["f"]
    assert np.max(np.abs(th[:, :2])) < 1e-12 and np.max(np.abs(om[:, :2])) < 1e-12    # a yaw about z only
    # the contact torque (c − y) × f, from the plan's own points, integrated as the transcription does
    torque = np.cross(c - y, f)[:, 2]
    impulse = np.sum(np.diff(plan.time) / 2 * (torque[:-1] + torque[1:]))
    j_z = float(p["object"]["inertia"][2])
    assert abs(impulse) > 0.05                        # off-centre: a real torque, not a zero balance
    assert abs(j_z * (om[-1, 2] - om[0, 2]) - impulse) < 1e-6
    # the task: stopped along the approach, the spin, turn and drift within their bounds
    yd = tr["yd"][-1]
    assert abs(yd[1]) < 1e-8
    assert abs(om[-1, 2]) <= float(goal["spin"]) + 1e-8 and np.max(np.abs(th)) <= float(goal["max_rotation"]) + 1e-8
    assert np.max(np.abs(yd)) <= float(goal["drift"]) + 1e-8
    assert np.min(plan.normal_force) > -1e-9                                          # it only pushes


def test_euler_angle_rates_give_the_body_rates():
    th = jnp.array([0.3, -0.4, 1.1])
    om = jnp.array([0.7, -0.2, 0.5])
    R = body.rotation(th)
    Rdot = jax.jvp(body.rotation, (th,), (body.angle_rates(th, om),))[1]
    W = np.asarray(R.T @ Rdot)                 # hat(ω_body)
    np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], om, atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_jacobians_match_central_differences(dim):
    raw = scenario.read("halt_offcentre")
    if dim == 2:                                  # the planar version: drop z
        raw["dimension"] = 2
        for sect, keys in (("initial", ("position", "velocity", "ee_position")), ("goal", ("velocity",)),
                           ("robot", ("workspace_lo", "workspace_hi"))):
            raw[sect] = dict(raw[sect], **{k: raw[sect][k][:2] for k in keys})
    raw["phase"] = [{"mode": "free", "knots": 2}, {"mode": "contact", "stage": -1, "knots": 2},
                    {"mode": "contact", "stage": 1, "knots": 2}]
    raw["object"] = dict(raw["object"], model="rigid", contact_point=[0.26, 0.3], inertia=0.1 if dim == 2 else [0.1, 0.2, 0.3])
    s, p = scenario.parse(raw)
    tr = object_models.transcription(s)
    rng = np.random.default_rng(0)
    x = tr.coasting_guess(p) + 0.1 * rng.standard_normal(tr.n)
    x = x.at[tr.n_knot_vars:].set(jnp.abs(x[tr.n_knot_vars:]) + 0.05).at[-1].set(0.27)
    h, E = 1e-6, jnp.eye(tr.n)
    fn = lambda x_: jnp.concatenate([tr.eq(x_, p), tr.ineq(x_, p)])  # noqa: E731
    J = np.asarray(jax.jit(jax.jacfwd(fn))(x))
    fd = np.asarray(jax.jit(jax.vmap(lambda e: (fn(x + h * e) - fn(x - h * e)) / (2 * h)))(E)).T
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
    ({"goal": {"velocity": [0, 0, 0], "drift": -0.1}, "object": {"model": "rigid"}}, "goal.drift"),
    ({"goal": {"velocity": [0, 0, 0], "drift": 0.1}}, "goal.drift"),                  # needs the rigid model
])
def test_rigid_keys_are_validated(change, key):
    raw = scenario.read("halt")
    for sect, table in change.items():
        raw[sect] = dict(raw.get(sect, {}), **table)
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        scenario.parse(raw)


def test_off_centre_replay_keeps_contact_and_ends_as_planned(rigid):
    """The C engine replays the off-centre plan (MJX, float32: scripts/replay_offcentre.py)."""
    _, p, plan, _ = rigid
    sc, (q, qd, gap) = scenes.rigid_replay(plan, p, "c")
    t = np.arange(1, len(gap) + 1) * sc.timestep
    t_contact = plan.time[np.argmax(np.any(plan.traj["f"] != 0, axis=1)) - 1]
    window = (t > t_contact + 0.02) & (t <= plan.time[-1])
    assert np.max(gap[window]) < 1e-3 and np.min(gap) > -2e-3
    end = np.searchsorted(t, plan.time[-1])
    assert abs(qd[end, 2] - plan.traj["om"][-1, 2]) < 0.05
    np.testing.assert_allclose(qd[end, :2], plan.traj["yd"][-1, :2], atol=0.01)


def test_the_scene_mesh_of_a_spline_has_the_spline_distance():
    pts = np.array([[0.12, 0.0], [0.06, 0.09], [-0.06, 0.09], [-0.12, 0.0], [-0.06, -0.09], [0.06, -0.09]])
    raw = scenario.read("halt_offcentre")
    raw["object"] = dict(raw["object"], shape="spline", points=pts.tolist(), contact_point=0.25)
    s, p = scenario.parse(raw)
    plan = type("P", (), {"structure": s})()
    m = scenes.rigid_scene(plan, p).model()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for a in rng.uniform(0, 2 * np.pi, 8):
        pos = 0.18 * np.array([np.cos(a), np.sin(a)])
        d.qpos[:] = [0, 0, 0, *pos]
        mujoco.mj_forward(m, d)
        gap = mujoco.mj_geomDistance(m, d, 1, 0, 0.2, None) + m.geom_size[1, 0]
        ref = float(surfaces.signed_distance("spline", jnp.asarray([*pos, 0.0]), p["object"]))
        assert abs(gap - ref) < 5e-4          # the mesh is a 16-per-segment polygon of the curve
