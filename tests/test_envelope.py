"""A fixed sample of the task envelope against IPOPT's optima: converged where IPOPT solves, infeasible where it finds none.

tests/data/envelope_sample.json holds tasks of `scripts/envelope.py`'s random draw (light and
heavy objects, `halt`, `halt_push` and the impact-agnostic `halt`, inside the envelope and in the
10 % band around it) with the status and objective that the CasADi + IPOPT transcription
(scripts/casadi_peer.py) reached from its default guess; it was made by the command in its
"made_by" field.  Where that outcome left ours unconfirmed (ours lower, or IPOPT without a
solution), the row also holds IPOPT's outcome started from our plan; where IPOPT converges there,
the task is solved and the lower of IPOPT's two optima is its reference.  One planner per structure solves its tasks in sequence from the default
guess, hot-started as a user's loop would be.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from jaxto.planning.planner import Planner
from jaxto.problem import scenario

DATA = Path(__file__).parent / "data" / "envelope_sample.json"
SAMPLE = json.loads(DATA.read_text())["tasks"]
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
AGREE = 1e-6


@pytest.fixture(scope="module")
def planners(halt, halt_push):
    raw = scenario.read("halt")
    raw["method"] = "agnostic"
    structure, params = scenario.parse(raw)
    return {"halt": halt[:2], "halt_push": halt_push, "agnostic": (Planner(structure, params), params)}


def task_params(params, row):
    """The sample row's task on a planner's reference params (as scripts/envelope.py sets it)."""
    p = params
    for key, value in (("object.mass", row["mass"]), ("initial.velocity.1", row["speed"]),
                       ("robot.workspace_lo.1", row["lo"]), ("robot.workspace_hi.1", row["lo"] + row["length"]),
                       ("initial.ee_position.1", row["c0"]), ("robot.max_acceleration", row["a_max"])):
        p = scenario.set_path(p, key, value)
    p = scenario.set_path(p, "force.desired", np.full(np.shape(params["force"]["desired"]), row["f_d"]))
    return p if "y_goal" not in row else scenario.set_path(p, "goal.position.1", row["y_goal"])


def test_the_sample_covers_the_envelope():
    kinds = {r["kind"] for r in SAMPLE}
    masses = [r["mass"] for r in SAMPLE]
    assert len(SAMPLE) >= 60 and kinds == {"halt", "halt_push", "agnostic"}
    assert min(masses) < 8 and max(masses) > 28
    assert 3 <= sum(not solved(r) for r in SAMPLE) <= len(SAMPLE) // 4


def _name(r):
    return f"{r['kind']}-M{r['mass']:.1f}-v{r['speed']:.2f}"


def solved(row):
    return row["ipopt_status"] in SOLVED or row.get("ipopt_from_ours_status") == "Solve_Succeeded"


def reference(row):
    """IPOPT's optimum of a solved row: from its default guess, or the lower one it converges to from our plan."""
    refs = [row[k] for k, s in (("ipopt_objective", "ipopt_status"), ("ipopt_from_ours_objective", "ipopt_from_ours_status"))
            if row.get(s) in SOLVED]
    return min(refs)


def test_a_reference_from_our_plan_is_no_higher_than_ipopts_own():
    word = [r for r in SAMPLE if "ipopt_from_ours_status" in r]
    assert word and all(r["ipopt_from_ours_status"] == "Solve_Succeeded" for r in word)
    assert all(r["ipopt_from_ours_objective"] <= r["ipopt_objective"] + AGREE * max(1.0, abs(r["ipopt_objective"]))
               for r in word if r["ipopt_status"] in SOLVED)


CASES = [pytest.param(r, id=_name(r)) for r in SAMPLE]


@pytest.mark.parametrize("row", CASES)
def test_an_envelope_task_ends_as_ipopt_does(planners, row):
    planner, params = planners[row["kind"]]
    plan = planner.solve(task_params(params, row))
    if solved(row):
        assert plan.status == "converged", plan.info
        ref = reference(row)
        assert abs(plan.objective - ref) <= AGREE * max(1.0, abs(ref))
    else:
        assert plan.status == "infeasible", plan.info
        labels = planner.options["row_labels"]
        assert plan.info["blocking"] in set(labels["eq"]) | set(labels["ineq"])
