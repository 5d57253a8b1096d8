"""sims: the controller and physics in MuJoCo's C engine, the metrics, and the package boundary."""
import ast
import pathlib

import numpy as np
import pytest

from jaxto.studies import scenes
from sims import controller, metrics
from sims.point import c_engine
from sims.trace import Trace


@pytest.fixture(scope="session")
def halt_sim(halt):
    _, params, plan = halt
    sc = scenes.scene(params)
    return sc, params, plan


@pytest.fixture(scope="session")
def aware_run(halt_sim):
    sc, params, plan = halt_sim
    ref = scenes.reference(plan, sc, scenes.steps_for([plan], sc, hold=0.5))
    tr = c_engine.run_one(sc, ref, *scenes.initial_state(sc, params))
    return ref, tr, metrics.evaluate(tr, sc.timestep, plan.normal, sc.half_size, *scenes.workspace(params),
                                     planned_force=ref.fn)


def compliance_peaks(sc, params, stiffness):
    n = np.array([0.0, -1.0, 0.0])
    out = []
    for k in stiffness:
        ref = controller.compliance(np.asarray(params["initial"]["ee_position"]), k, sc.object_mass, n, 1600)
        tr = c_engine.run_one(sc, ref, *scenes.initial_state(sc, params))
        out.append(tr)
    return out


def test_contact_impulse_equals_the_objects_momentum_change(halt_sim, aware_run):
    sc, params, plan = halt_sim
    _, tr, m = aware_run
    v0 = np.asarray(params["initial"]["velocity"])
    dp = sc.object_mass * ((v0 - tr.yd[-1]) @ -plan.normal)
    assert abs(m["impulse"] - dp) <= 1e-6 * sc.object_mass * np.linalg.norm(v0)
    for tr_c in compliance_peaks(sc, params, [100.0]):       # an impact, too
        dp = sc.object_mass * ((v0 - tr_c.yd[-1]) @ -plan.normal)
        assert abs(tr_c.force.sum() * sc.timestep - dp) <= 1e-6 * sc.object_mass * np.linalg.norm(v0)


def test_compliance_only_hits_with_hundreds_of_newtons_whatever_the_stiffness(halt_sim, aware_run):
    sc, params, _ = halt_sim
    peaks = np.array([tr.force.max() for tr in compliance_peaks(sc, params, [10.0, 100.0, 1000.0])])
    assert np.all(peaks >= 200.0)
    assert peaks.max() / peaks.min() < 2.0
    assert peaks.min() >= 10 * aware_run[2]["peak_force"]


def test_impact_aware_replay_tracks_the_plan(halt_sim, aware_run):
    sc, params, plan = halt_sim
    ref, tr, m = aware_run
    assert abs(m["peak_force"] - plan.peak_force) <= 0.25 * plan.peak_force
    assert not m["contact_lost"] and m["halted"] and not m["diverged"] and m["success"]
    assert m["force_max_error"] <= 0.25 * plan.peak_force     # no impact spike at the first touch
    hi = np.asarray(params["robot"]["workspace_hi"])
    assert np.all(tr.c <= hi + metrics.WORKSPACE_TOL)


def test_impact_agnostic_replay_loses_contact_or_overshoots(halt_sim, agnostic_plan):
    sc, _, _ = halt_sim
    plan, params = agnostic_plan
    ref = scenes.reference(plan, sc, scenes.steps_for([plan], sc, hold=0.5))
    tr = c_engine.run_one(sc, ref, *scenes.initial_state(sc, params))
    m = metrics.evaluate(tr, sc.timestep, plan.normal, sc.half_size, *scenes.workspace(params))
    assert m["contact_lost"] or m["peak_force"] > 1.25 * plan.peak_force
    assert not m["success"]


def test_playback_follows_the_knots_then_holds_still(halt_sim):
    sc, _, plan = halt_sim
    steps = scenes.steps_for([plan], sc, hold=0.2)
    ref = scenes.reference(plan, sc, steps)
    t = np.arange(steps) * sc.timestep
    k = np.clip(np.round(plan.time / sc.timestep).astype(int), 0, steps - 1)
    on_grid = np.abs(t[k] - plan.time) < 1e-9
    np.testing.assert_allclose(ref.c[k[on_grid]], plan.traj["c"][on_grid], atol=1e-5)
    after = t > plan.time[-1]
    np.testing.assert_allclose(ref.c[after], np.broadcast_to(plan.traj["c"][-1], ref.c[after].shape), atol=1e-6)
    assert np.all(ref.cd[after] == 0) and np.all(ref.fn[after] == 0)
    in_contact = t > plan.contact_start + 1e-3
    np.testing.assert_allclose(ref.stiffness[in_contact], plan.mass * plan.alpha[-1] ** 2, rtol=1e-5)
    np.testing.assert_allclose(ref.damping[in_contact], 2 * plan.mass * plan.alpha[-1], rtol=1e-5)
    assert ref.c.dtype == np.float32


def _trace(gap_mm, speed=0.0, force=1.0, steps=200):
    """A synthetic 1-D trace: object at 0 (half-size 0.1), tip at the given gap per step."""
    y = np.zeros((steps, 1))
    c = (0.1 + np.asarray(gap_mm, float) * 1e-3).reshape(-1, 1) * np.ones((steps, 1))
    f = np.full(steps, force)
    return Trace(y, np.full((steps, 1), speed), c, np.zeros((steps, 1)), f)


@pytest.mark.parametrize("run_ms,lost", [(19, False), (22, True)])
def test_contact_lost_needs_a_gap_over_1mm_for_over_20ms(run_ms, lost):
    gap = np.zeros(200)
    gap[50:50 + 2 * run_ms] = 1.5               # 0.5 ms steps
    m = metrics.evaluate(_trace(gap), 5e-4, [-1.0], 0.1, [-1.0], [1.0])
    assert bool(m["contact_lost"]) is lost


def test_halted_needs_the_object_at_rest_against_the_tip():
    at_rest = metrics.evaluate(_trace(np.zeros(200), speed=0.01), 5e-4, [-1.0], 0.1, [-1.0], [1.0])
    drifting = metrics.evaluate(_trace(np.full(200, 5.0), speed=0.01), 5e-4, [-1.0], 0.1, [-1.0], [1.0])
    moving = metrics.evaluate(_trace(np.zeros(200), speed=0.05), 5e-4, [-1.0], 0.1, [-1.0], [1.0])
    outside = metrics.evaluate(_trace(np.zeros(200), speed=0.01), 5e-4, [-1.0], 0.1, [-1.0], [0.05])
    assert at_rest["halted"] and not drifting["halted"] and not moving["halted"] and not outside["halted"]


def test_diverged_rollouts_are_flagged_and_never_succeed():
    ok = metrics.evaluate(_trace(np.zeros(200)), 5e-4, [-1.0], 0.1, [-1.0], [1.0])
    assert ok["success"] and not ok["diverged"]
    through = np.zeros(200)
    through[100:] = -50.0                       # the tip 5 cm inside the box
    nan = _trace(np.zeros(200))
    nan.y[120] = np.nan
    for tr in (_trace(through), nan):
        m = metrics.evaluate(tr, 5e-4, [-1.0], 0.1, [-1.0], [1.0])
        assert m["diverged"] and not m["success"] and not m["halted"]


def test_sims_never_imports_jaxto_or_solvers():
    for path in pathlib.Path(__file__).parents[1].joinpath("sims").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            assert not any(n.split(".")[0] in ("jaxto", "solvers") for n in names), path


def test_the_paper_contact_model_is_stated_once_and_only_where_asked(halt):
    import sims.contact as contact
    _, params, _ = halt
    # the model reproduces the numbers it was stated from, and a scene asks for it by name only
    assert abs(contact.impact_peak(contact.PAPER_STIFFNESS, contact.PAPER_SPEED, *contact.PAPER_MASSES)
               - contact.PAPER_PEAK) < 1e-9
    assert 1.4e5 < contact.PAPER_STIFFNESS < 1.6e5
    rigid, paper = scenes.scene(params), scenes.scene(params, contact="paper")
    assert rigid.solref == contact.RIGID_SOLREF == (0.002, 1.0)
    tau = 0.9 / (0.95 * (contact.PAPER_STIFFNESS / contact.reduced_mass(20.0, 2.0)) ** 0.5)
    assert paper.solref == pytest.approx((tau, 1.0)) and 3.2e-3 < tau < 3.4e-3
    assert f'solref="{paper.solref[0]} 1.0"' in paper.xml()
    # the stiffness is the contact's: a heavier object (a larger reduced mass) needs a longer time constant for it
    assert contact.solref("paper", 40.0, 2.0)[0] > tau
    with pytest.raises(ValueError, match="contact"):
        contact.solref("bullet", 20.0, 2.0)
