"""The shared success criteria: ε sampling, the success definition, the reported statistics."""
import numpy as np
import pytest

from jaxto.problem.scenario import ScenarioError
from jaxto.studies import criteria


def test_epsilons_grid_and_seeded_samples():
    e = criteria.epsilons(5, 0.1)
    np.testing.assert_allclose(e, [-0.1, -0.05, 0.0, 0.05, 0.1])
    r = criteria.epsilons(200, 0.2, seed=3)
    assert np.all(np.abs(r) <= 0.2) and r.std() > 0.05
    np.testing.assert_array_equal(r, criteria.epsilons(200, 0.2, seed=3))
    assert not np.array_equal(r, criteria.epsilons(200, 0.2, seed=4))
    for bad in ((0, 0.1), (3, -0.1), (3, 1.0)):
        with pytest.raises(ScenarioError):
            criteria.epsilons(*bad)


def test_success_needs_halted_contact_kept_bounded_force_and_no_divergence():
    base = {"success": np.array([True, True, True, False]), "diverged": np.array([False, False, True, False]),
            "peak_force": np.array([10.0, 31.0, 10.0, 10.0]), "contact_lost": np.zeros(4, bool),
            "halted": np.array([True, True, True, False])}
    o = criteria.outcome(base, 30.0)
    assert o["success"].tolist() == [True, False, False, False]
    s = criteria.summarise(o)
    assert s["success_rate"] == 0.25 and s["diverged_rate"] == 0.25 and s["halted_rate"] == 0.75


def test_percentiles_are_ordered():
    x = np.random.default_rng(0).lognormal(3, 1, 101)
    p = criteria.percentiles(x)
    assert p["p50"] <= p["p95"] <= p["max"] == x.max()
