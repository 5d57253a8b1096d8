"""Structure builds: a second planner of a structure compiles nothing and plans the same; the
on-disk entries are keyed, checked and rebuilt when stale or corrupt (docs/startup.md)."""
import jax
import numpy as np
import pytest

from jaxto.planning import builds, store
from jaxto.planning.planner import Planner
from jaxto.problem import scenario


@pytest.fixture
def small():
    """A small structure of `halt` (few knots: quick to build), and a second task of it."""
    raw = scenario.read("halt")
    raw["phase"][0]["knots"], raw["phase"][1]["knots"] = 5, 10
    structure, params = scenario.parse(raw)
    return structure, params, scenario.set_path(params, "initial.velocity.1", 0.6)


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """No build in this process yet; the store in a temporary folder (None: off)."""
    monkeypatch.setattr(builds, "_BUILDS", {})
    monkeypatch.setattr(store, "_folder", None)
    return tmp_path / "builds"


class Compilations:
    """Counts XLA compilations (jax.monitoring) while active."""

    def __init__(self):
        self.count, self.on = 0, False
        jax.monitoring.register_event_duration_secs_listener(self._listen)

    def _listen(self, name, *_, **__):
        if self.on and name == "/jax/core/compile/backend_compile_duration":
            self.count += 1

    def __enter__(self):
        self.count, self.on = 0, True
        return self

    def __exit__(self, *exc):
        self.on = False


@pytest.fixture(scope="module")
def compilations():
    return Compilations()


def test_a_second_planner_compiles_nothing_and_plans_the_same(small, fresh, compilations):
    structure, params, other = small
    first = Planner(structure, params)
    first.solve(params)
    with compilations as c:
        second = Planner(structure, other)          # the same structure, another reference task
        plan = second.solve(other)
    assert c.count == 0 and second.build is first.build
    builds._BUILDS.clear()                          # the same task by a planner built alone
    alone = Planner(structure, other).solve(other)
    assert plan.status == alone.status == "converged" and plan.iterations == alone.iterations
    np.testing.assert_array_equal(plan.x, alone.x)


def test_a_stored_build_loads_without_compiling_and_a_corrupt_one_is_rebuilt(small, fresh, compilations):
    structure, params, _ = small
    store.configure(fresh)
    ref = Planner(structure, params).solve(params)
    (entry,) = fresh.glob("*.npz")
    builds._BUILDS.clear()
    with compilations as c:                         # a warm process: nothing traced into XLA
        warm = Planner(structure, params).solve(params)
    assert c.count == 0
    np.testing.assert_array_equal(warm.x, ref.x)
    data = bytearray(entry.read_bytes())
    data[len(data) // 2] ^= 0xFF                    # one flipped byte
    entry.write_bytes(bytes(data))
    builds._BUILDS.clear()
    with compilations as c:
        again = Planner(structure, params).solve(params)
    assert c.count > 0                              # rebuilt, not trusted
    np.testing.assert_array_equal(again.x, ref.x)
    assert entry.exists() and entry.read_bytes() != bytes(data)    # and written whole again


def test_a_stale_key_is_not_used(small, fresh, monkeypatch):
    structure, params, _ = small
    store.configure(fresh)
    Planner(structure, params)
    (old,) = fresh.glob("*.npz")
    monkeypatch.setattr(store, "_environment", store.environment() + "another jaxto or JAX version")
    builds._BUILDS.clear()
    Planner(structure, params)
    assert len(list(fresh.glob("*.npz"))) == 2      # a new entry under the new key
    name = store.key(structure, builds.signature(params))
    (fresh / f"{name}.npz").write_bytes(old.read_bytes())          # the old entry under the new name
    assert store.load(name) is None and not (fresh / f"{name}.npz").exists()


def test_a_stored_executable_is_loaded_checked_and_rebuilt(fresh):
    store.configure(fresh)
    fn = jax.jit(lambda x: {"twice": 2.0 * x, "sum": x.sum()})
    args = (jax.ShapeDtypeStruct((3,), np.float64),)
    out = jax.tree_util.tree_structure({"twice": 0, "sum": 0})
    first = store.Executable(("test", 1), fn, args, out)
    assert not first.loaded and first(np.arange(3.0))["sum"] == 3.0
    second = store.Executable(("test", 1), fn, args, out)
    assert second.loaded and np.array_equal(second(np.arange(3.0))["twice"], [0.0, 2.0, 4.0])
    (entry,) = fresh.glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:-100])                   # a truncated entry
    third = store.Executable(("test", 1), fn, args, out)
    assert not third.loaded and third(np.ones(3))["sum"] == 3.0
    assert not store.Executable(("test", 2), fn, args, out).loaded    # another key: not that entry
