import jax
import pytest

jax.config.update("jax_enable_x64", True)


@pytest.fixture(scope="session")
def halt():
    from jaxto.planner import Planner
    planner, params = Planner.from_scenario("halt")
    return planner, params, planner.solve(params)
