"""A fixed sample of the task envelope against IPOPT's optima: converged where IPOPT solves, infeasible where it finds none.

tests/data/envelope_sample.json holds tasks of `scripts/envelope.py`'s random draw (light and
heavy objects, `halt`, `halt_push` and the impact-agnostic `halt`, inside the envelope and in the
10 % band around it) with the status and objective that the CasADi + IPOPT transcription
(scripts/casadi_peer.py) reached from its default guess; it was made by the command in its
"made_by" field.  Where that outcome left ours unconfirmed (ours lower, or IPOPT without a
solution), the row also holds the CasADi transcription's objective and violation at our plan of the
time (and IPOPT's outcome started from it); where it holds that plan feasible, the task is solved
and the lower objective is its reference.  One planner per structure solves its tasks in sequence from the default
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


PEER_FEASIBLE = 1e-6


def peer_certified(row):
    """Whether the row holds our plan of the time as feasible in the CasADi transcription (its violation there)."""
    return row.get("peer_violation", np.inf) <= PEER_FEASIBLE


def solved(row):
    return row["ipopt_status"] in SOLVED or peer_certified(row)


def reference(row):
    """The best objective known for a solved row: IPOPT's from its default guess, or the CasADi
    transcription's own objective at a plan of ours that it holds feasible."""
    refs = ([row["ipopt_objective"]] if row["ipopt_status"] in SOLVED else []) + ([row["peer_objective"]] if peer_certified(row) else [])
    return min(refs)


def test_a_reference_from_our_plan_is_feasible_and_no_higher_than_ipopts():
    word = [r for r in SAMPLE if "peer_violation" in r]
    assert word and all(peer_certified(r) for r in word)
    assert all(r["peer_objective"] <= r["ipopt_objective"] + AGREE * max(1.0, abs(r["ipopt_objective"]))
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


# tasks of `python scripts/envelope.py --full` (seed 0) whose first solve in the run's sequence does not
# converge, with IPOPT's optimum from its default guess: halt_push 209 on the scaling of the planner's
# reference task (206) after 208; the agnostic 89 at a local stationary point of the violation
SEQUENCES = {
    "halt_push": [dict(mass=18.7984475409747, speed=0.6529595660755629, lo=0.24805130089043875, length=0.718582495959385,
                       c0=0.4098464839844922, f_d=39.983768624481826, a_max=13.652518225138461, y_goal=0.22093906769121538),
                  dict(mass=10.62168172636174, speed=0.6889146111968758, lo=0.25904574467263997, length=0.684293461954314,
                       c0=0.6664444123428045, f_d=16.788931719584053, a_max=8.62683241611622, y_goal=0.2641139706385933),
                  dict(mass=11.458780132375589, speed=0.3226720547257525, lo=0.3218395582090782, length=0.8188847854342319,
                       c0=0.6039518759950027, f_d=40.91711808278167, a_max=9.646087989190594, y_goal=0.32729403707405913,
                       ipopt_objective=-19.358208140796172)],
    "agnostic": [dict(mass=29.36258591305988, speed=0.8183377839423664, lo=0.15117231931910619, length=0.5302311647169722,
                      c0=0.4850594366056082, f_d=18.029104965564336, a_max=14.709520833228437, ipopt_objective=0.18697396676318465)],
}


@pytest.mark.parametrize("kind", sorted(SEQUENCES))
def test_a_task_whose_first_solve_fails_converges_to_ipopts_optimum(planners, kind):
    """The planner built on the sequence's first task (its scaling), solving the rest in order."""
    rows = SEQUENCES[kind]
    structure, params = planners[kind][0].structure, planners[kind][1]
    planner = Planner(structure, task_params(params, rows[0]))
    for row in rows[1:] or rows:
        plan = planner.solve(task_params(params, row))
    ref = rows[-1]["ipopt_objective"]
    assert plan.status == "converged", plan.info
    assert abs(plan.objective - ref) <= AGREE * max(1.0, abs(ref))
