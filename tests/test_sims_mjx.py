"""sims in MJX: one small batched rollout (an aware plan and a compliance-only hit) against MuJoCo's C engine."""
import numpy as np
import pytest

from jaxto.studies import scenes
from sims import controller, metrics
from sims.point import c_engine
from sims.point.mjx_engine import make_rollout


@pytest.fixture(scope="module")
def batch(halt):
    _, params, plan = halt
    sc = scenes.scene(params)
    steps = scenes.steps_for([plan], sc, hold=0.1)
    refs = [scenes.reference(plan, sc, steps),
            controller.compliance(np.asarray(params["initial"]["ee_position"]), 100.0, sc.object_mass,
                                  plan.normal, steps)]
    q0, v0 = scenes.initial_state(sc, params)
    out = make_rollout(sc)(controller.stack(refs), np.stack([q0, q0]), np.stack([v0, v0]))
    return sc, params, plan, refs, (q0, v0), out


def test_mjx_runs_in_float32_under_x64(batch):
    *_, out = batch
    assert all(np.asarray(a).dtype == np.float32 for a in out)


def test_mjx_agrees_with_the_c_engine(batch):
    sc, params, plan, refs, state, out = batch
    for i, ref in enumerate(refs):
        c = c_engine.run_one(sc, ref, *state)
        assert np.abs(np.asarray(out.y[i]) - c.y).max() <= 1e-3
        assert np.abs(np.asarray(out.c[i]) - c.c).max() <= 1e-3
        assert abs(float(np.max(out.force[i])) - c.force.max()) <= 0.05 * c.force.max()


def test_mjx_aware_peak_matches_the_plan_and_compliance_hits_hard(batch):
    sc, params, plan, refs, state, out = batch
    tr = type(out)(*(np.asarray(a, np.float64) for a in out))
    m = metrics.evaluate(tr, sc.timestep, plan.normal, sc.half_size, *scenes.workspace(params))
    assert abs(m["peak_force"][0] - plan.peak_force) <= 0.25 * plan.peak_force
    assert not m["contact_lost"][0] and m["halted"][0]
    assert m["peak_force"][1] >= 10 * m["peak_force"][0]
