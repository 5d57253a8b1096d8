"""The arm: forward kinematics against MuJoCo, IK on the halt plan, and the studies' conclusions in the C engine."""
import mujoco
import numpy as np
import pytest

from jaxto.problem.scenario import ScenarioError
from jaxto.studies import scenes
from sims import metrics
from sims.arm import c_engine, ik, lwr
from sims.arm.scene import ArmScene


@pytest.fixture(scope="module")
def arm_halt(halt):
    _, params, plan = halt
    sc = scenes.scene(params, "arm")
    ref = scenes.reference(plan, sc, scenes.steps_for([plan], sc, hold=0.3))
    return sc, params, plan, ref


@pytest.fixture(scope="module")
def aware(arm_halt):
    sc, params, plan, ref = arm_halt
    record = {}
    tr = c_engine.run_one(sc, ref, *scenes.initial_state(sc, params), record=record)
    m = metrics.evaluate(tr, sc.timestep, plan.normal, sc.half_size, *scenes.workspace(params), planned_force=ref.fn)
    return tr, m, record


def _mujoco_tip(sc, q):
    """Tip centre and tool axis from MuJoCo's own kinematics (independent of ik.fk)."""
    m = sc.model()
    d = mujoco.MjData(m)
    out = []
    for qi in q:
        d.qpos[lwr.NQ_OBJECT:] = qi
        mujoco.mj_kinematics(m, d)
        out.append(np.concatenate([d.site_xpos[0], d.site_xmat[0].reshape(3, 3)[:, 2]]))
    return np.array(out)


def test_forward_kinematics_matches_mujoco():
    q = np.random.default_rng(0).uniform(-1, 1, (5, 7)) * lwr.LIMITS
    ours = np.array([np.concatenate(ik.fk(qi)) for qi in q])
    np.testing.assert_allclose(ours, _mujoco_tip(ArmScene(), q), atol=1e-12)


def test_ik_tracks_the_halt_plan_under_1mm_within_joint_limits(arm_halt):
    sc, _, plan, ref = arm_halt
    assert np.all(np.abs(ref.q) <= lwr.LIMITS)                       # joint limits respected, every row
    rows = np.arange(0, len(ref.fn), 25)
    tip = _mujoco_tip(sc, ref.q[rows].astype(np.float64))
    target = ref.c[rows] - sc.tip_radius * plan.normal
    assert np.linalg.norm(tip[:, :3] - target, axis=1).max() < 1e-3    # float32 rows: well under 1 mm
    assert np.abs(tip[:, 3:] - plan.normal).max() < 1e-3               # the tool along n
    # joint velocities are those of the tip: J q̇ = ċ (by MuJoCo's Jacobian)
    m = sc.model()
    d = mujoco.MjData(m)
    jac = np.zeros((3, m.nv))
    k = rows[len(rows) // 4]
    d.qpos[lwr.NQ_OBJECT:] = ref.q[k]
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_jacSite(m, d, jac, None, 0)
    np.testing.assert_allclose(jac[:, lwr.NQ_OBJECT:] @ ref.qd[k], ref.cd[k], atol=2e-3)


def test_impact_aware_on_the_arm_tracks_the_plan_keeps_contact_and_halts(arm_halt, aware):
    sc, params, plan, _ = arm_halt
    tr, m, record = aware
    assert abs(m["peak_force"] - plan.peak_force) <= 0.25 * plan.peak_force
    assert not m["contact_lost"] and m["halted"] and not m["diverged"] and m["success"]
    v0 = np.asarray(params["initial"]["velocity"])                    # impulse = the object's momentum change
    dp = sc.object_mass * ((v0 - tr.yd[-1]) @ -plan.normal)
    assert abs(m["impulse"] - dp) <= 0.01 * sc.object_mass * np.linalg.norm(v0)
    t, sensed, solved = record["sensed"].T                           # the tool's sensor against the contact solution
    assert np.all(np.diff(t) == pytest.approx(0.01)) and solved.max() > 10
    np.testing.assert_allclose(sensed, solved, atol=1e-6 * solved.max())


def test_compliance_only_on_the_arm_hits_at_least_ten_times_harder(arm_halt, aware):
    sc, params, plan, plan_ref = arm_halt
    ref = scenes.compliance(sc, params, 10.0, len(plan_ref.fn))     # one row count: one IK compilation
    tr = c_engine.run_one(sc, ref, *scenes.initial_state(sc, params))
    assert tr.force.max() >= 10 * aware[1]["peak_force"]
    v0 = np.asarray(params["initial"]["velocity"])
    dp = sc.object_mass * ((v0 - tr.yd[-1]) @ -plan.normal)
    assert abs(tr.force.sum() * sc.timestep - dp) <= 0.01 * sc.object_mass * np.linalg.norm(v0)


def test_the_arm_refuses_what_it_cannot_reach_or_play(halt, arm_halt):
    sc, _, plan, ref = arm_halt
    with pytest.raises(ValueError, match="cannot reach"):
        sc.joints_at([0.0, 3.0, 0.0], plan.normal)
    with pytest.raises(ValueError, match="cannot follow"):
        sc.adapt(ref._replace(c=ref.c + np.linspace(0, 2.0, len(ref.fn))[:, None] * np.array([0, 1, 0], np.float32)))
    with pytest.raises(ScenarioError, match="--robot"):
        scenes.scene(halt[1], "humanoid")
