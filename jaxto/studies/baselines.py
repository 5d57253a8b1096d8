"""The impact-aware plan's baselines: the impact-agnostic variant of a scenario, and compliance-only."""
from __future__ import annotations

from jaxto.planning.planner import Planner
from jaxto.problem import scenario

METHODS = ("aware", "agnostic", "compliance")   # the impact-aware plan, then its two baselines
COMPLIANCE_STIFFNESS = 10.0    # N/m of the compliance-only baseline (critically damped), the paper's K = 10


def agnostic_task(source):
    """(Structure, params) of the impact-agnostic variant of a scenario file or built-in name: the
    paper's baseline, with the agnostic method's own default duration weight w_T = 1 and no [robust]
    section."""
    raw = scenario.read(source)
    raw["method"] = "agnostic"
    raw.pop("robust", None)
    raw.get("cost", {}).pop("duration", None)
    return scenario.parse(raw)


def agnostic_plan(source):
    """(Plan, params) of `agnostic_task(source)`, solved by the osqp Planner from its default guess."""
    structure, params = agnostic_task(source)
    return Planner(structure, params).solve(params), params
