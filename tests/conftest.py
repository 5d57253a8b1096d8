import jax
import pytest

from jaxto.cli.display import choose_gl

jax.config.update("jax_enable_x64", True)
choose_gl()          # headless, MuJoCo renders through EGL: set before any test imports mujoco


@pytest.fixture(scope="session")
def halt():
    from jaxto.planning.planner import Planner
    planner, params = Planner.from_scenario("halt")
    return planner, params, planner.solve(params)


@pytest.fixture(scope="session")
def halt_friction():
    """`halt`'s planner built to take rolling friction too: (planner, frictionless params)."""
    from jaxto.planning.planner import Planner
    from jaxto.problem import scenario
    structure, params = scenario.load("halt")
    return Planner(scenario.with_friction(structure), params), params


@pytest.fixture(scope="session")
def halt_push():
    from jaxto.planning.planner import Planner
    return Planner.from_scenario("halt_push")


@pytest.fixture(scope="session")
def agnostic_plan():
    """The impact-agnostic `halt`: (plan, params)."""
    from jaxto.studies import baselines
    return baselines.agnostic_plan("halt")
