"""The experiment pipeline: estimation, rolling friction in sims, streaming and swapping plans, the pipeline, the verb."""
import subprocess
import sys

import numpy as np
import pytest

from sims import estimation, friction, stream
from sims.point import c_engine, stepping
from sims.point.scene import Scene

U = np.array([0.0, 1.0, 0.0])


def _motion(t, y0, v0, mu):
    return y0 + np.outer(v0 * t - 0.5 * mu * friction.GRAVITY * t**2, U)


def test_fit_recovers_the_model_and_agrees_with_linear_least_squares():
    t = np.arange(1, 31) * 0.01
    y0 = np.array([0.0, -0.2, 0.0])
    est = estimation.fit(t, _motion(t - t[0], y0, 0.66, 0.02))
    assert abs(est.friction - 0.02) < 1e-7 and abs(est.velocity[1] - 0.66) < 1e-7 and est.r2 > 1 - 1e-12
    noisy = _motion(t - t[0], y0, 0.66, 0.02) + 1e-3 * np.random.default_rng(1).standard_normal((len(t), 3))
    est = estimation.fit(t, noisy)
    assert est.iterations <= 8          # whitened from the least-squares start: a few (about 27 without)
    # independent solution: along one axis (u = 1) the model is linear in (y0, ẏ0, μ)
    tau = t - t[0]
    one = estimation.fit(t, noisy[:, 1:2])
    theta = np.linalg.lstsq(np.stack([np.ones_like(tau), tau, -0.5 * friction.GRAVITY * tau**2], 1), noisy[:, 1],
                            rcond=None)[0]
    np.testing.assert_allclose([one.position[0], one.velocity[0], one.friction], theta, rtol=1e-6, atol=1e-9)
    y, yd = estimation.predict(est, t)
    assert 0.99 < est.r2 < 1.0 and np.sqrt(np.mean(np.sum((y - noisy) ** 2, 1))) == pytest.approx(est.rms, rel=1e-6)
    stop = 0.66 / (0.02 * friction.GRAVITY)               # the model rests once stopped
    later = estimation.predict(estimation.fit(t, _motion(tau, y0, 0.66, 0.02)), t[0] + stop + np.array([0.0, 1.0]))
    assert np.allclose(later[0][0], later[0][1]) and np.allclose(later[1], 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="at least 4"):
        estimation.fit(t[:3], noisy[:3])


def test_rolling_friction_impulse_equals_the_momentum_change_in_the_c_engine():
    sc = Scene(rolling_friction=0.02)
    q0, v0 = sc.initial_state(np.zeros(3), 0.3 * U, 0.5 * U, -U)
    ref = stream.hold(0.5 * U, -U, sc.object_mass, sc.timestep, 800)
    tr = c_engine.run_one(sc, ref, q0, v0)
    assert tr.force.max() == 0.0                          # no contact: friction alone
    before = np.vstack([v0[None, :3], tr.yd[:-1]])        # the force acts on the velocity before each step
    impulse = sum(friction.force(np, v, 0.02, sc.object_mass) for v in before) * sc.timestep
    np.testing.assert_allclose(sc.object_mass * (tr.yd[-1] - v0[:3]), impulse, rtol=1e-9, atol=1e-12)
    t = (np.arange(800) + 1) * sc.timestep
    ts, ys = estimation.track(t, tr.y, sigma=0.0)
    assert np.allclose(np.diff(ts), 0.01)
    assert estimation.fit(ts, ys).friction == pytest.approx(0.02, rel=2e-3)   # ε-smoothing of the law only


def test_stream_interpolates_200hz_samples_and_splice_fades_the_offset_as_one_curve():
    sc = Scene()
    steps = 400
    a = stream.hold(0.5 * U, -U, 20.0, sc.timestep, steps)
    t = np.arange(steps) * sc.timestep
    b = a._replace(c=(0.5 + 0.3 * np.sin(7 * t))[:, None] * U.astype(np.float32), cd=(2.1 * np.cos(7 * t))[:, None] * U)
    s = stream.stream(b, sc.timestep)
    np.testing.assert_allclose(s.c[::10], b.c[::10])       # the 200 Hz samples pass through
    h = 10 * sc.timestep                                    # the cubic through them: its midpoint, its slope there
    mid = 0.5 * (b.c[0:-10:10] + b.c[10::10]) + h / 8 * (b.cd[0:-10:10] - b.cd[10::10])
    np.testing.assert_allclose(s.c[5:-10:10], mid, atol=1e-6)
    np.testing.assert_allclose(s.cd[5:-10:10], 1.5 * (b.c[10::10] - b.c[0:-10:10]) / h
                               - 0.25 * (b.cd[0:-10:10] + b.cd[10::10]), atol=1e-4)
    np.testing.assert_allclose(s.cd[1:-1], np.gradient(s.c, sc.timestep, axis=0)[1:-1], atol=2e-3)   # consistent
    k, blend = 100, int(round(stream.BLEND / sc.timestep))
    s = s._replace(fn=np.linspace(0.0, 8.0, steps).astype(np.float32))
    sp = stream.splice(a, s, k, sc.timestep)
    np.testing.assert_array_equal(sp.c[:k + 1], a.c[:k + 1])   # the old rows until k, the new curve starts there
    np.testing.assert_allclose(sp.cd[k], a.cd[k], atol=1e-6)
    np.testing.assert_allclose(sp.c[k + blend:], s.c[k + blend:])
    tau = (np.arange(k, k + blend) - k) * sc.timestep
    x = tau / stream.BLEND
    w = (x**3 * (10 - 15 * x + 6 * x**2))[:, None]              # the quintic smoothstep
    offset = (a.c[k] - s.c[k]) + tau[:, None] * (a.cd[k] - s.cd[k])
    np.testing.assert_allclose(sp.c[k:k + blend], s.c[k:k + blend] + (1 - w) * offset, atol=1e-6)
    np.testing.assert_allclose(sp.fn[k:k + blend], (1 - w[:, 0]) * a.fn[k:k + blend] + w[:, 0] * s.fn[k:k + blend],
                               atol=1e-5)                          # the force cross-faded
    dt, k = 1e-5, 1000                                            # fine rows: a difference quotient checks the curve
    t = np.arange(4000) * dt
    old = stream.hold(0.5 * U, -U, 20.0, dt, 4000)
    new = old._replace(c=(0.5 + 0.01 * np.sin(7 * t))[:, None] * U, cd=(0.07 * np.cos(7 * t))[:, None] * U,
                       cdd=(-0.49 * np.sin(7 * t))[:, None] * U)
    fine = stream.splice(old, new, k, dt)
    inside = np.r_[2:k - 1, k + 2:k + 1998, k + 2002:3998]             # the rows off the fade's two ends
    np.testing.assert_allclose(fine.cd[inside], np.gradient(fine.c, dt, axis=0)[inside], atol=1e-6)
    np.testing.assert_allclose(fine.cdd[inside], np.gradient(fine.cd, dt, axis=0)[inside], atol=1e-3)
    assert np.abs(fine.cdd[k:] - new.cdd[k:]).max() > 1.0      # the fade is a real acceleration, in the feed-forward


def test_mjx_stepper_agrees_with_the_c_stepper_with_friction():
    sc = Scene(rolling_friction=0.01)
    q0, v0 = sc.initial_state(np.zeros(3), 0.4 * U, 0.5 * U, -U)
    ref = stream.hold(0.45 * U, -U, sc.object_mass, sc.timestep, 80)
    cs, ms = stepping.CStepper(sc, q0[None], v0[None]), stepping.MjxStepper(sc, q0[None], v0[None], 40)
    a, b = cs.advance([ref], 80), ms.advance([ref], 80)         # two segments: the state carries over
    assert np.abs(a.y - b.y).max() < 1e-5 and np.abs(a.c - b.c).max() < 1e-5
    assert a.yd[0, -1, 1] == pytest.approx(0.4 - 0.01 * friction.GRAVITY * 0.04, abs=1e-4)   # slowed by μ g


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "jaxto", "experiment", *args], capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("kw, flag", [({"speeds": [-1.0]}, "--speed"), ({"noise": -0.1}, "--noise"),
                                      ({"replan": 500.0}, "--replan"), ({"robot": "arm9"}, "--robot"),
                                      ({"friction": float("nan")}, "--friction"), ({"engine": "gpu"}, "--engine")])
def test_bad_options_name_the_flag(kw, flag):
    from jaxto.problem import scenario
    from jaxto.studies import experiment
    with pytest.raises(scenario.ScenarioError, match=flag):
        experiment.check(**kw)


@pytest.mark.parametrize("args, flag", [(("--spread", "0.2", "--replan", "0"), "--replan"),
                                        (("--calibration", "-1"), "--calibration")])
def test_the_verb_exits_2_on_bad_input(args, flag):
    r = _cli("halt", *args)
    assert r.returncode == 2 and flag in r.stderr and "Traceback" not in r.stderr


def test_a_replan_starts_from_the_moving_end_effector(halt):
    from jaxto.problem import scenario
    planner, params, nominal = halt
    p = scenario.set_path(scenario.set_path(params, "initial.ee_velocity", [0.0, -0.3, 0.0]), "initial.position.1", 0.02)
    plan = planner.solve(p)
    assert plan.status == "converged" and nominal.status == "converged"
    np.testing.assert_allclose(plan.traj["cd"][0], [0.0, -0.3, 0.0], atol=1e-8)
    assert abs(plan.impulse - 20.0 * 0.65) < 1e-6        # the contact still takes all the object's momentum


def test_every_run_starts_from_the_warm_up_not_from_the_run_before():
    """Runs are independent: a run's first plan is hot-started by the warm-up's solve, whatever ran
    before it (else a run after another speed started from that run's last re-plan, near contact)."""
    from jaxto.studies.experiment import Experiment
    exp = Experiment("halt", engine="c")
    first, _ = exp.run(0.88)
    exp.run(0.66, replan=20.0)
    again, _ = exp.run(0.88)
    assert first["plan_status"] == again["plan_status"] == "converged"
    for key in ("estimated_velocity", "planned_peak_force", "peak_force"):
        assert again[key] == first[key], key           # the same first plan to the last bit
