"""Batches sharded over devices (`jaxto.planning.sharding`): 4 forced CPU devices give the results of one.

XLA_FLAGS must be set before JAX starts, and the suite's JAX already has, so the 4-device case
runs this file as a script in one subprocess (`child`): a 16-task sweep and a small MJX batch of
the studies' rollouts (jaxto.studies.rollouts) on 4 devices, written to a JSON file; the same on the suite's one device
runs here meanwhile (two processes: the two compilations of each program overlap).
"""
import json
import os
import socket
import subprocess
import sys

import jax
import numpy as np
import pytest

from jaxto import cli
from jaxto.planning import sharding
from jaxto.problem import scenario

SWEEP_KEY, SWEEP_VALUES = "initial.velocity.1", np.linspace(0.5, 0.8, 16)
ROLLOUTS = 6                                                      # not a multiple of 4: padded to 8


def small_task():
    """`halt` with few knots (4 free, 6 in contact): a quick planner build and quick solves."""
    raw = scenario.read("halt")
    raw["phase"] = [{"mode": "free", "knots": 4}, {"mode": "contact", "stage": -1, "knots": 6}]
    return scenario.parse(raw)


def results(count):
    """A 16-task sweep and a 6-rollout MJX batch of the studies' rollouts on `count` devices of this process."""
    from jaxto.planning.jit_planner import JitPlanner
    from jaxto.planning.sweep import Sweep, summary
    from jaxto.studies import rollouts, scenes
    from sims import controller
    from sims.point.scene import Scene

    structure, params = small_task()
    sweep = Sweep(JitPlanner(structure, params), params, SWEEP_KEY, devices=count)
    sol, seconds = sweep(SWEEP_VALUES)
    _, halt = scenario.load("halt")
    sc = Scene(dim=3, object_mass=20.0, half_size=0.1)
    n = np.array([0.0, -1.0, 0.0])
    refs = [controller.compliance(halt["initial"]["ee_position"], k, sc.object_mass, n, 1600) for k in (10.0, 100.0)]
    engine = rollouts.Rollouts(sc, "mjx", chunk=ROLLOUTS, devices=count, bar=False)
    states = scenes.initial_states(sc, [(halt, s) for s in 1.0 + np.linspace(-0.1, 0.2, ROLLOUTS)])
    m = engine.evaluate(refs, np.arange(ROLLOUTS) % 2, *states, scenes.workspace(halt), "time")
    return {"sweep": {**summary(structure, SWEEP_VALUES, sol, seconds, 0.0, sweep.devices), "x": np.asarray(sol.x).tolist()},
            "rollouts": {k: np.asarray(v, float).tolist() for k, v in m.items()},
            "engine_devices": engine.devices, "chunk": engine.chunk}


def child(path):
    """In a process with 4 CPU devices: `results` on all 4, and the C engine refusing 2 → JSON at path."""
    jax.config.update("jax_enable_x64", True)
    from jaxto.studies import rollouts
    from sims.point.scene import Scene

    out = {"available": len(jax.devices()), "4": results(4)}
    try:
        rollouts.Rollouts(Scene(dim=3, object_mass=20.0, half_size=0.1), "c", devices=2)
    except scenario.ScenarioError as e:
        out["c_engine_error"] = str(e)
    with open(path, "w") as f:
        json.dump(out, f)


@pytest.fixture(scope="module")
def four(tmp_path_factory):
    """(child's JSON, one device's results here, four devices' there): the two processes run at once."""
    path = tmp_path_factory.mktemp("sharding") / "out.json"
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=4", "JAXTO_CACHE_DIR": "off",
           "JAX_PLATFORMS": "cpu", "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, __file__, str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=env)
    try:
        one = results(1)
    finally:
        _, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err[-3000:]
    out = json.loads(path.read_text())
    return out, one, out["4"]


def test_a_16_task_sweep_on_4_devices_equals_one_device(four):
    out, one, many = four
    assert out["available"] == 4
    assert len(one["sweep"]["devices"]) == 1 and len(many["sweep"]["devices"]) == 4
    assert len(set(many["sweep"]["devices"])) == 4
    a, b = one["sweep"], many["sweep"]
    assert a["status"] == b["status"] == ["converged"] * 16
    assert len(set(np.round(a["objective"], 6))) == 16            # distinct tasks: order is checked
    np.testing.assert_allclose(b["objective"], a["objective"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(b["alpha"]["-1"], a["alpha"]["-1"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(b["x"], a["x"], rtol=0, atol=1e-8)
    assert b["iterations"] == a["iterations"]


def test_a_robustness_batch_on_4_devices_equals_one_device(four):
    out, one, many = four
    assert one["engine_devices"] == one["sweep"]["devices"] and len(many["engine_devices"]) == 4
    assert one["chunk"] == ROLLOUTS and many["chunk"] == 8
    a, b = one["rollouts"], many["rollouts"]
    assert len(a["peak_force"]) == len(b["peak_force"]) == ROLLOUTS
    assert min(a["peak_force"]) > 100.0                           # the compliance-only hits happened
    for k in a:
        np.testing.assert_allclose(b[k], a[k], rtol=1e-6, atol=1e-9, err_msg=k)
    assert "--engine mjx" in out["c_engine_error"]


def test_devices_spec_and_padding():
    n = len(jax.devices())
    assert sharding.count(None) == 1 and sharding.count("all") == n and sharding.count(str(n)) == n
    for bad in ("0", str(n + 1), "two", "-1"):
        with pytest.raises(scenario.ScenarioError, match="--devices"):
            sharding.count(bad)
    m = sharding.mesh("all")
    x = np.arange(5.0)
    grown = sharding.pad({"x": x}, sharding.padded(5, m))
    assert grown["x"].shape[0] % n == 0 and grown["x"][-1] == 4.0
    fn = jax.jit(sharding.spmd(lambda v: 2.0 * v + 1.0, m))
    np.testing.assert_array_equal(sharding.run(fn, m, x), 2.0 * x + 1.0)


@pytest.mark.parametrize("verb", [["sweep", "halt", "--param", "object.mass", "--values", "10:20:2"],
                                  ["robustness", "halt"]])
@pytest.mark.parametrize("bad", ["0", "99", "many"])
def test_bad_devices_exit_2_naming_the_flag(verb, bad, capsys):
    assert cli.main([*verb, "--devices", bad]) == 2
    err = capsys.readouterr().err
    assert "--devices" in err and "Traceback" not in err


def host(path):
    """One of two processes (jax.distributed from the environment, 2 CPU devices each): a batch of 7 on 4."""
    sharding.initialize()
    m = sharding.mesh("all")
    out = sharding.run(jax.jit(sharding.spmd(lambda v: v ** 2 + jax.lax.axis_index(sharding.AXIS), m)), m,
                       np.arange(7.0))
    with open(f"{path}.{jax.process_index()}", "w") as f:
        json.dump({"processes": jax.process_count(), "devices": sharding.names(m), "out": out.tolist()}, f)


def test_two_processes_shard_one_batch_and_both_gather_it_in_order(tmp_path):
    with socket.socket() as s:
        s.bind(("localhost", 0))
        port = s.getsockname()[1]
    path = tmp_path / "host"
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2", "JAX_PLATFORMS": "cpu",
           "JAX_COORDINATOR_ADDRESS": f"localhost:{port}", "JAXTO_NUM_PROCESSES": "2",
           "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    procs = [subprocess.Popen([sys.executable, __file__, "--host", str(path)], env={**env, "JAXTO_PROCESS_ID": str(i)},
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-3000:]
    for i in range(2):
        r = json.loads((tmp_path / f"host.{i}").read_text())
        assert r["processes"] == 2 and len(set(r["devices"])) == 4
        # rows 0-1 on device 0, 2-3 on 1, 4-5 on 2, 6 (and the padding) on 3: v² + the device's index
        assert r["out"] == [k * k + k // 2 for k in range(7)]


def test_bad_distributed_environment_names_the_variable(monkeypatch):
    monkeypatch.setenv("JAX_COORDINATOR_ADDRESS", "localhost:1")
    monkeypatch.setenv("JAXTO_NUM_PROCESSES", "two")
    with pytest.raises(scenario.ScenarioError, match="JAXTO_NUM_PROCESSES"):
        sharding.initialize()
    monkeypatch.setenv("JAXTO_NUM_PROCESSES", "2")
    monkeypatch.setenv("JAXTO_PROCESS_ID", "2")
    with pytest.raises(scenario.ScenarioError, match="JAXTO_PROCESS_ID"):
        sharding.initialize()


if __name__ == "__main__":
    host(sys.argv[2]) if sys.argv[1] == "--host" else child(sys.argv[1])
