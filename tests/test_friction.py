"""`halt` with rolling friction (μ_r = 0.015, ẏ_0 = 0.6 m/s): a planner built for friction from the
frictionless task keeps the friction's derivatives, starts from a guess that obeys the friction
dynamics, and converges to IPOPT's optimum with the momentum balance of contact force and friction;
the frictionless planner (narrower patterns) refuses such a task and agrees with it at μ_r = 0."""
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from jaxto.problem import guess, physics, scenario

sys.path.insert(0, str(Path(__file__).parents[1] / "scripts"))

MU, SPEED = 0.015, 0.6


def friction_task(params):
    p = scenario.set_path(params, "object.rolling_friction", MU)
    return scenario.set_path(p, "initial.velocity", np.array([0.0, SPEED, 0.0]))


def test_the_friction_planner_keeps_the_friction_derivatives(halt_friction):
    """Sparse Jacobian- and Hessian-vector products at the planner's patterns equal JAX's own (jvp)
    for a friction task (patterns found at μ_r = 0 lack ∂a/∂ẏ and the free-motion ∂/∂ΔT: 576
    Jacobian and 93 Hessian entries)."""
    planner, params = halt_friction
    nlp, p = planner.nlp, friction_task(params)
    rng = np.random.default_rng(0)
    z = np.asarray(planner.tr.initial_guess(p)) / np.asarray(nlp.s) * rng.uniform(0.5, 1.5, nlp.n)
    le, li = rng.standard_normal(nlp.m_eq), rng.standard_normal(nlp.m_in)
    d = nlp.derivatives_jit(z, le, li, p)

    def sparse_mv(pattern, values, v, symmetric=False):
        out = np.zeros(pattern.shape[0])
        np.add.at(out, pattern.rows, np.asarray(values) * v[pattern.cols])
        if symmetric:
            off = pattern.rows != pattern.cols
            np.add.at(out, pattern.cols[off], np.asarray(values)[off] * v[pattern.rows[off]])
        return out

    @jax.jit
    def products(v):
        grad_l = jax.grad(lambda w: nlp._lagrangian(w, le * nlp.eq_scale, li * nlp.in_scale, p, nlp.obj_scale))
        return (jax.jvp(lambda w: nlp._ces(w, p), (z,), (v,))[1] * nlp.eq_scale,
                jax.jvp(lambda w: nlp._cis(w, p), (z,), (v,))[1] * nlp.in_scale, jax.jvp(grad_l, (z,), (v,))[1])

    for _ in range(2):
        v = rng.standard_normal(nlp.n)
        je_v, ji_v, h_v = products(v)
        np.testing.assert_allclose(sparse_mv(nlp.je, d["je"], v), je_v, rtol=1e-10, atol=1e-11)
        np.testing.assert_allclose(sparse_mv(nlp.ji, d["ji"], v), ji_v, rtol=1e-10, atol=1e-11)
        np.testing.assert_allclose(sparse_mv(nlp.h, d["h"], v, symmetric=True), h_v, rtol=1e-9, atol=1e-9)


def test_the_guess_obeys_the_friction_dynamics(halt_friction):
    """The object's guessed trajectory solves the trapezoidal dynamics with friction (also in free
    motion, where friction alone acts), rides on the end-effector in contact, and reaches contact moving."""
    planner, params = halt_friction
    tr, p = planner.tr, friction_task(params)
    x = tr.initial_guess(p)
    rows = dict.fromkeys(("object dynamics", "contact kinematics"), 0.0)
    for name, r in tr._eq_rows(x, p):
        if name in rows:
            rows[name] = max(rows[name], float(np.max(np.abs(r))))
    assert rows["object dynamics"] <= 1e-12 and rows["contact kinematics"] <= 1e-12, rows
    yd = np.asarray(tr.unpack(x)["yd"])[:, 1]
    kc = int(np.argmax(tr._in_contact))
    assert yd[kc] >= guess.ARRIVAL * SPEED and yd[kc] < SPEED - 0.1 * MU * physics.GRAVITY  # slowed, still arriving


def test_friction_halt_converges_to_ipopts_optimum_with_the_momentum_balance(halt_friction):
    casadi_peer = pytest.importorskip("casadi_peer")
    planner, params = halt_friction
    p = friction_task(params)
    plan = planner.solve(p)
    assert plan.status == "converged" and plan.iterations <= 30
    M = float(p["object"]["mass"])
    h = np.diff(plan.time)
    yd, f = plan.traj["yd"], plan.traj["f"]
    friction = np.asarray(physics.object_acceleration(yd, 0 * f, np.zeros(len(yd)), p)) * M
    friction_impulse = np.sum(h[:, None] / 2 * (friction[:-1] + friction[1:]), axis=0)
    contact_impulse = np.sum(h[:, None] / 2 * (f[:-1] + f[1:]), axis=0)
    # contact force and friction together take the object's momentum; friction takes part of it
    np.testing.assert_allclose(contact_impulse + friction_impulse, M * (yd[-1] - yd[0]), atol=1e-8)
    assert 0.1 * M * SPEED < -friction_impulse[1] < M * SPEED
    # plan.impulse (of n·f) takes the rest of the momentum, exactly up to the object dynamics' residuals
    # (each within the feasibility tolerance; summed over the knots and times M they bound the balance)
    residual = sum(float(np.sum(np.abs(np.asarray(r)[:, 1]))) for name, r in planner.tr._eq_rows(plan.x, p)
                   if name == "object dynamics")
    assert residual <= 30 * 1e-8
    assert abs(plan.impulse - friction_impulse[1] - M * SPEED) <= M * residual + 1e-12
    raw = scenario.read("halt")
    raw["object"]["rolling_friction"], raw["initial"]["velocity"] = MU, [0.0, SPEED, 0.0]
    ref = casadi_peer.build(raw, expand=True).solve()
    assert ref["success"]
    assert abs(plan.objective - ref["objective"]) <= 1e-6 * max(1.0, abs(ref["objective"]))
    assert abs(plan.alpha[-1] - ref["alpha"]["-1"]) <= 1e-4


def test_the_frictionless_planner_is_narrower_refuses_friction_and_agrees_at_zero(halt, halt_friction):
    planner, params, plan = halt
    wide, _ = halt_friction
    assert not planner.structure.friction and wide.structure.friction
    assert len(planner.nlp.je.rows) < len(wide.nlp.je.rows) and len(planner.nlp.h.rows) < len(wide.nlp.h.rows)
    with pytest.raises(scenario.ScenarioError, match="object.rolling_friction"):
        planner.solve(friction_task(params))
    wide.hot_start = False              # both from OSQP's guess (as `halt`'s first solve): the same path
    try:
        other = wide.solve(params)
    finally:
        wide.hot_start = True
    assert plan.status == other.status == "converged"
    assert abs(plan.objective - other.objective) <= 1e-9 * abs(other.objective)
    np.testing.assert_allclose(plan.x, other.x, rtol=1e-6, atol=1e-8)
