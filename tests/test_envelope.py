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


# tasks of `python scripts/envelope.py --full` (seed 0) that once ended at the iteration cap, with IPOPT's
# outcome from its default guess: light or slow halt_push tasks (f_d near M a_max in the first three),
# whose exact steps the l1 merit cut to 1/128 for hundreds of iterations, and a heavy one that IPOPT finds
# infeasible, where no step decreased the merit at a violation of 1.2e-5
HARD = {
    149: dict(mass=6.584087740270398, speed=0.3716163825539581, length=0.8780996074647232, f_d=33.00541859741921,
              a_max=4.88103658165743, lo=0.1580398023338142, c0=0.7042011254425754, y_goal=0.1248298112100947,
              ipopt_objective=-9.19069960587879),
    188: dict(mass=5.818190261704394, speed=0.35437490437515773, length=0.6476301027191852, f_d=32.55390752171655,
              a_max=4.552132670299487, lo=0.31098274579667673, c0=0.46203685036274456, y_goal=0.27185495653129477,
              ipopt_objective=-6.345687529926646),
    241: dict(mass=5.16650101702679, speed=0.4079673627149011, length=1.0451336389580188, f_d=33.40160340444612,
              a_max=5.406861145954364, lo=0.32513576727600557, c0=0.6057156135048571, y_goal=0.3691608555488286,
              ipopt_objective=-17.081965556806924),
    370: dict(mass=12.008400047648703, speed=0.27571681875989495, length=0.9911001319923647, f_d=33.80581034031224,
              a_max=12.73282826826382, lo=0.277502780224169, c0=0.5413373232313412, y_goal=0.32381554304663573,
              ipopt_objective=-19.40620836128793),
}
INFEASIBLE_213 = dict(mass=29.840130906311764, speed=0.8308630865587275, length=0.7698133936614469,
                      f_d=31.627513706213957, a_max=7.716632954470025, lo=0.20989415364339167,
                      c0=0.7919965328242846, y_goal=0.19240136757031998)


def _planner_for(halt_push, row, options=None):
    """A planner built for the task alone (its own scaling, no hot start), and the task."""
    params = task_params(halt_push[1], row)
    return Planner(halt_push[0].structure, params, options), params


@pytest.mark.parametrize("task", sorted(HARD))
def test_a_light_or_slow_halt_push_task_converges_to_ipopts_optimum(halt_push, task):
    row = HARD[task]
    planner, params = _planner_for(halt_push, row)
    plan = planner.solve(params)
    assert plan.status == "converged", plan.info
    assert abs(plan.objective - row["ipopt_objective"]) <= AGREE * abs(row["ipopt_objective"])


@pytest.mark.parametrize("task", [149, 188])
def test_the_watchdog_is_what_takes_the_light_tasks_to_the_optimum(halt_push, task):
    """Without the watchdog the merit cuts the steps short and 100 iterations from each guess do not reach it."""
    row = HARD[task]
    plans = {on: _planner_for(halt_push, row, {"watchdog": on, "max_iterations": 100}) for on in (True, False)}
    plans = {on: planner.solve(params) for on, (planner, params) in plans.items()}
    assert plans[True].status == "converged" and plans[False].status == "max_iterations"
    assert plans[True].objective < plans[False].objective


def test_a_heavy_task_ipopt_finds_infeasible_ends_infeasible_without_the_cap(halt_push):
    """No step decreases the merit near feasibility (1.2e-5): the restoration certifies a stationary point of the violation."""
    planner, params = _planner_for(halt_push, INFEASIBLE_213)
    plan = planner.solve(params)
    assert plan.status == "infeasible", plan.info
    assert plan.iterations < 100
    labels = planner.options["row_labels"]
    assert plan.info["blocking"] in set(labels["eq"]) | set(labels["ineq"])
