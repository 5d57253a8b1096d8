"""The impact-agnostic baseline: the scenario's own task with the agnostic method, w_T = 1 and no [robust] section."""
import importlib.resources

import numpy as np

from jaxto.problem import scenario
from jaxto.studies import baselines


def test_agnostic_task_is_the_scenario_with_the_agnostic_method():
    structure, params = baselines.agnostic_task("halt")
    aware, aware_params = scenario.load("halt")
    assert structure.method == "agnostic" and aware.method == "aware"
    assert float(params["cost"]["duration"]) == 1.0 and float(aware_params["cost"]["duration"]) == 0.0
    np.testing.assert_array_equal(params["initial"]["velocity"], aware_params["initial"]["velocity"])


def test_agnostic_task_drops_the_robust_section(tmp_path):
    halt = importlib.resources.files("jaxto.scenarios").joinpath("halt.toml").read_text()
    f = tmp_path / "robust_halt.toml"
    f.write_text(halt + "\n[robust]\nmax_advance = 0.0\n")
    assert scenario.load(str(f))[0].robust is not None
    structure, params = baselines.agnostic_task(str(f))
    assert structure.robust is None and "robust" not in params
