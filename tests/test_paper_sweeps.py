"""The paper's halt-push sweeps (jaxto.studies.paper_sweeps, docs/reproduce.md): the paper variant against the
published behaviour, the canonical formulation's decoupled halt, and the gaps that remain."""
import copy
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


def test_the_paper_variant_magnitudes_against_the_published(paper_sweeps_ci):
    s = paper_sweeps_ci[0]["paper"]
    ws, ds = s["workspace"], s["desired_position"]
    assert ws["workspace"][0] == 0.5 and ds["desired_position"][0] == 0.8 and ds["desired_position"][-1] == 0.4
    # within 25 % of the paper's 2.23 (w = 0.5 m, y* = 0.8 m) and 1.75 (y* = 0.4 m), both below it
    assert 0.75 * 2.23 <= ws["alpha_deformation"][0] < 2.23
    assert 0.75 * 1.75 <= ds["alpha_deformation"][-1] < 1.75
    # the gap: the contact lengthens with the push back (the paper: a similar duration)
    _, _, _, _, duration = _by(ds, "desired_position")
    assert np.all(np.diff(duration) < 0) and duration[0] > 2 * duration[-1]


def test_the_canonical_formulation_halts_whatever_the_goal(paper_sweeps_ci):
    s = paper_sweeps_ci[0]["canonical"]
    _, a, a_push, _, _ = _by(s["workspace"], "workspace")
    assert np.all(np.diff(a) < 0) and np.allclose(a_push, 20.0, atol=1e-6)
    # the halt is bounded by the workspace only: α−1 does not move with y*
    _, a, _, peak, _ = _by(s["desired_position"], "desired_position")
    assert np.ptp(a) < 1e-3 and np.allclose(peak, 20.0, atol=0.01)     # the peak is the push's desired 20 N


def test_the_variants_differ_only_in_what_the_paper_variant_sets():
    structure, params = scenario.load(paper_sweeps.SCENARIO)
    _, push = scenario.load("halt_push")
    canonical = paper_sweeps.variant(params, "canonical")
    for key in paper_sweeps.CANONICAL:
        np.testing.assert_array_equal(scenario.get_path(canonical, key), scenario.get_path(push, key))
    assert structure == scenario.load("halt_push")[0]          # one compiled planner serves both
    p = paper_sweeps.task(params, 0.3, 0.6)
    assert float(p["robot"]["workspace_lo"][1]) == 0.7 and float(p["goal"]["position"][1]) == 0.6


def test_the_narrow_workspace_and_a_steady_contact_need_a_time_limit_and_a_free_halting_force():
    """CasADi + IPOPT (scripts/casadi_peer.py) at the ends of both sweeps.  `halt_push_paper` cannot halt within
    the paper's 0.1 m workspace: halting 20 kg from 0.4 m/s there takes more than the cd-DS rising from zero
    to 20 N gives.  The formulation jaxto cannot express (docs/formulation.md, "The paper's halt-push
    variant") reaches it, with α−1 within 25 % of the paper's 7.72, 2.23 and 1.75, falling in both sweeps
    with the peak force, and the contact within 15 % over y*."""
    pytest.importorskip("casadi")
    paper_variants = pytest.importorskip("paper_variants")
    base = scenario.read(paper_sweeps.SCENARIO)

    def solve(candidate, w, y):
        _, frame, formulation, _, options = paper_variants.CANDIDATES[candidate]
        raw = copy.deepcopy(base)
        formulation(raw)
        frame(raw, w, y)
        return paper_variants.casadi_peer.build(raw, **options).solve()

    assert not solve("peer check", 0.1, 0.8)["success"]             # halt_push_paper as it is
    narrow, wide, back = (solve("horizon + free halt f_d", w, y) for w, y in ((0.1, 0.8), (0.5, 0.8), (0.5, 0.4)))
    for r in (narrow, wide, back):
        assert r["success"] and abs(r["alpha"]["1"] - 20.0) < 1e-3, r["status"]   # α+1 at its upper bound
    for r, published in ((narrow, 7.72), (wide, 2.23), (back, 1.75)):
        assert abs(r["alpha"]["-1"] / published - 1) <= 0.25, (r["alpha"], published)
    assert narrow["alpha"]["-1"] > wide["alpha"]["-1"] > back["alpha"]["-1"]
    assert narrow["peak_force"] > wide["peak_force"] > back["peak_force"]
    assert narrow["desired"][0] > 3 * wide["desired"][0]          # the narrow halt asks for a larger force
    durations = (wide["contact_duration"], back["contact_duration"])
    assert max(durations) <= 1.15 * min(durations)
