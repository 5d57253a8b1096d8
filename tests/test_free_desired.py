"""The paper variant's options (force.desired_range, cost.desired, timing.horizon): validation, the transcription they
add to, and jit/vmap/grad through it (no solve: `halt_push_paper`'s plans are tests/test_paper_sweeps.py's)."""
import copy

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxto.problem import scenario
from jaxto.problem.transcription import Transcription

PAPER = scenario.read("halt_push_paper")


def _raw(**changes):
    """halt_push_paper's raw dict with dotted keys set (None deletes)."""
    raw = copy.deepcopy(PAPER)
    for key, value in changes.items():
        sect, k = key.split("__")
        if value is None:
            raw[sect].pop(k, None)
        else:
            raw[sect][k] = value
    return raw


@pytest.mark.parametrize("changes, key, words", [
    ({"force__desired_range": {"2": [1.0, 200.0]}}, "force.desired_range.2", "no contact phase"),
    ({"force__desired_range": [1.0, 200.0]}, "force.desired_range", "table by contact stage"),
    ({"force__desired_range": {"-1": [1.0]}}, "force.desired_range.-1", "[low, high]"),
    ({"force__desired_range": {"-1": [50.0, 10.0]}}, "force.desired_range.-1", "low <= high"),
    ({"force__desired_range": {"-1": [0.0, 200.0]}}, "force.desired_range.0", "positive"),
    ({"force__desired_range": {"-1": [30.0, 200.0]}}, "force.desired (stage -1)", "must lie in"),
    ({"force__desired_range": None}, "cost.desired", "built without"),
    ({"cost__desired": -0.1}, "cost.desired", "must not be negative"),
    ({"timing__horizon": 0.2}, "timing.horizon", "shorter than every phase"),
    ({"timing__horizon": -1.0}, "timing.horizon", "positive"),
    ({"method": None, "cost__duration": 1.0}, "force.desired_range", "impact-aware"),
])
def test_bad_values_name_the_key(changes, key, words):
    raw = _raw(**{k: v for k, v in changes.items() if k != "method"})
    if "method" in changes:
        raw["method"] = "agnostic"
    with pytest.raises(ValueError) as e:
        scenario.parse(raw)
    msg = str(e.value)
    assert msg.startswith(key + ":") and words in msg, msg


def test_a_rotating_object_has_no_free_desired_force():
    raw = _raw()
    raw["object"] = dict(raw["object"], model="rigid")
    with pytest.raises(ValueError, match=r"^force\.desired_range: a free desired force needs"):
        scenario.parse(raw)


def test_the_options_are_static_and_absent_by_default():
    structure, params = scenario.load("halt_push")
    assert structure.free_desired == () and not structure.horizon
    assert "desired_range" not in params["force"] and "horizon" not in params["timing"] and "desired" not in params["cost"]
    assert Transcription(structure).n == structure.n_knots * 7 * 3 + structure.n_phases + 2
    paper, p = scenario.load("halt_push_paper")
    assert paper.free_desired == (-1,) and paper.horizon and Transcription(paper).n == Transcription(structure).n + 1
    np.testing.assert_array_equal(p["force"]["desired_range"], [[1.0, 200.0]])
    with pytest.raises(ValueError, match=r"^force\.desired_range: given to a planner built without"):
        scenario.check_params({**params, "force": {**params["force"], "desired_range": p["force"]["desired_range"]}},
                              structure)
    with pytest.raises(ValueError, match=r"^timing\.horizon: missing from the parameters"):
        scenario.check_params({**p, "timing": {"dt": p["timing"]["dt"]}}, paper)


def test_a_free_desired_force_at_the_tasks_value_is_the_fixed_transcription():
    """With f_d,−1 at the task's value the cd-DS rows equal those of the structure that fixes it; the price
    is cost.desired per N; the horizon row is Σ n_p ΔT_p − T."""
    paper, p = scenario.load("halt_push_paper")
    fixed = scenario.parse(_raw(force__desired_range=None, cost__desired=None, timing__horizon=None))[0]
    tr, tr0 = Transcription(paper), Transcription(fixed)
    x0 = tr0.coasting_guess(p)
    x = jnp.concatenate([x0, p["force"]["desired"][:1]])
    eq, eq0 = jax.jit(tr.eq), jax.jit(tr0.eq)
    np.testing.assert_allclose(eq(x, p), eq0(x0, p), atol=1e-12)
    moved = x.at[-1].add(5.0)
    assert float(jnp.max(jnp.abs(eq(moved, p) - eq(x, p)))) > 1e-3       # f_d,−1 enters the cd-DS
    assert float(tr.objective(moved, p) - tr.objective(x, p)) == pytest.approx(5.0 * 0.1)
    names = tr.row_labels(p)["ineq"]
    z = tr.unpack(x)
    n_p = jnp.asarray([ph.knots for ph in paper.phases], float)
    row = jax.jit(tr.ineq)(x, p)[list(names).index("horizon")]
    assert float(row) == pytest.approx(float(jnp.sum(n_p * z["dt"]) - 2.5))


def test_jit_vmap_and_grad_through_the_options():
    paper, p = scenario.load("halt_push_paper")
    tr = Transcription(paper)
    x = tr.coasting_guess(p)

    def price(prices, horizon):
        q = scenario.set_path(scenario.set_path(p, "cost.desired", prices), "timing.horizon", horizon)
        names = list(tr.row_labels(p)["ineq"])
        return tr.objective(x, q) + tr.ineq(x, q)[names.index("horizon")]

    g = jax.jit(jax.vmap(jax.grad(price, argnums=(0, 1))))(jnp.array([0.1, 0.2]), jnp.array([2.5, 3.0]))
    np.testing.assert_allclose(g[0], float(tr.unpack(x)["desired"][0]))      # ∂J/∂(price) = f_d,−1
    np.testing.assert_allclose(g[1], -1.0)
    lo, hi = jax.jit(tr.bounds)(p)
    assert (float(lo[-1]), float(hi[-1])) == (1.0, 200.0)
