"""The paper's halt-push sweeps (jaxto.studies.paper_sweeps, docs/reproduce.md): the paper variant against the
published behaviour and against CasADi + IPOPT, and the canonical formulation's decoupled halt."""
import sys
from pathlib import Path

import numpy as np
import pytest

from jaxto.problem import scenario
from jaxto.studies import paper_sweeps

sys.path.insert(0, str(Path(__file__).parents[1] / "scripts"))


def _by(table, key):
    """The table's columns sorted by the swept value: (values, α−1, α+1, peak force, contact duration)."""
    order = np.argsort(table[key])
    return [np.asarray(table[k])[order] for k in (key, "alpha_deformation", "alpha_restitution", "peak_force",
                                                   "contact_duration")]


def test_the_paper_variant_follows_both_published_sweeps(paper_sweeps_ci):
    s = paper_sweeps_ci[0]["paper"]
    # growing the workspace, or moving the goal from 0.8 back to 0.4 m, lowers α−1 and the peak force
    for key, sign in (("workspace", 1), ("desired_position", -1)):
        assert s[key]["status"] == ["converged"] * len(s[key][key])
        _, a, a_push, peak, _ = _by(s[key], key)
        assert np.all(sign * np.diff(a) < 0) and np.all(sign * np.diff(peak) < 0), (key, a, peak)
        assert np.allclose(a_push, 20.0, atol=1e-6)            # α+1 at its upper bound
    # a similar contact duration over the desired positions
    _, _, _, _, duration = _by(s["desired_position"], "desired_position")
    assert duration.max() <= 1.15 * duration.min(), duration
    # the narrow halt chooses a larger desired force
    ws = s["workspace"]
    assert ws["desired_force"][ws["workspace"].index(0.1)] > 3 * ws["desired_force"][ws["workspace"].index(0.5)]


def test_the_paper_variant_magnitudes_against_the_published(paper_sweeps_ci):
    s = paper_sweeps_ci[0]["paper"]
    ws, ds = s["workspace"], s["desired_position"]
    for table, key, value, published in ((ws, "workspace", 0.1, 7.72), (ws, "workspace", 0.5, 2.23),
                                         (ds, "desired_position", 0.4, 1.75)):
        a = table["alpha_deformation"][table[key].index(value)]
        assert abs(a / published - 1) <= 0.25, (key, value, a, published)


def test_the_paper_variant_agrees_with_casadi_ipopt(paper_sweeps_ci):
    """The same transcription in CasADi + IPOPT (scripts/casadi_peer.py: the time limit, the halting stage's
    free f_d at its price) at the ends of both sweeps: the same α, chosen f_d and objective."""
    pytest.importorskip("casadi")
    paper_variants = pytest.importorskip("paper_variants")
    _, frame, formulation, _, options = paper_variants.CANDIDATES["horizon + free halt f_d"]
    curves = paper_sweeps_ci[1]["paper"]
    for key, values, index in (("workspace", (0.5, 0.2, 0.1), 2), ("desired_position", (0.8, 0.6, 0.4), 2)):
        raw = paper_variants.base()
        formulation(raw)
        frame(raw, *((values[index], 0.8) if key == "workspace" else (0.5, values[index])))
        peer = paper_variants.casadi_peer.build(raw, **options).solve()
        ours = curves[key][index]
        assert peer["success"], peer["status"]
        assert abs(ours.alpha[-1] - peer["alpha"]["-1"]) <= 1e-4 * peer["alpha"]["-1"], (ours.alpha, peer["alpha"])
        assert abs(ours.desired[-1] - peer["desired"][0]) <= 1e-4 * peer["desired"][0]
        assert abs(ours.objective - peer["objective"]) <= 1e-5 * abs(peer["objective"])


def test_the_canonical_formulation_halts_whatever_the_goal(paper_sweeps_ci):
    s = paper_sweeps_ci[0]["canonical"]
    assert s["workspace"]["status"] == ["converged"] * len(s["workspace"]["workspace"])
    _, a, a_push, _, _ = _by(s["workspace"], "workspace")
    assert len(a) >= 2 and np.all(np.diff(a) < 0) and np.allclose(a_push, 20.0, atol=1e-6)
    # the halt is bounded by the workspace only: α−1 does not move with y*
    _, a, _, peak, _ = _by(s["desired_position"], "desired_position")
    assert np.ptp(a) < 1e-3 and np.allclose(peak, 20.0, atol=0.01)     # the peak is the push's desired 20 N


def test_the_variants_differ_only_in_what_the_paper_variant_sets():
    structure, params = scenario.load(paper_sweeps.SCENARIO)
    push_structure, push = scenario.load("halt_push")
    st, canonical = paper_sweeps.variant(structure, params, "canonical")
    assert st == push_structure and structure.free_desired == (-1,) and structure.horizon
    assert {s: set(t) for s, t in canonical.items()} == {s: set(t) for s, t in push.items()}
    for key in paper_sweeps.CANONICAL:
        np.testing.assert_array_equal(scenario.get_path(canonical, key), scenario.get_path(push, key))
    p = paper_sweeps.task(params, 0.3, 0.6)
    assert float(p["robot"]["workspace_hi"][1]) == pytest.approx(0.5) and float(p["goal"]["position"][1]) == pytest.approx(0.35)
