"""The engines a scene is simulated in, and the dispatch to a scene type's own rollouts and steppers.

ENGINES: "mjx" (MuJoCo MJX, a batch in one jitted call, float32) and "c" (MuJoCo's C engine, one
rollout after another, float64). A scene class (sims.point.scene.Scene, sims.arm.scene.ArmScene)
holds its engines in its `engines` attribute, engine name → Engine, its default one (on a CPU)
first; `rollout` and `stepper` look them up on the scene, so that no caller branches on the robot:

    play = rollout(scene, "mjx", "time")           # play(Reference batch, qpos0 (B, nq), qvel0 (B, nv)) → Trace (B, T, …)
    st = stepper(scene, "c", qpos0, qvel0, 20)     # st.advance(refs, steps) → Trace (B, steps, …); st.latched (B,)

References are the scene's (`scene.adapt` of a sims.controller.Reference, stacked with
sims.controller.stack for a batch); playback is one of sims.controller.PLAYBACKS. The engines'
own modules share `serial` (a batch played one rollout at a time) and `model` (a scene's MjModel,
compiled once).
"""
from __future__ import annotations

import functools
from typing import Callable, NamedTuple

import numpy as np

from sims.trace import Trace

ENGINES = ("mjx", "c")
BATCHED = ("mjx",)      # the engines that play a whole batch in one call (the others: one rollout at a time)


class Engine(NamedTuple):
    """How one engine plays one scene type."""
    rollout: Callable   # (scene, playback, batch) → the batched rollout function of `rollout` below
    stepper: Callable   # (scene, qpos0 (B, nq), qvel0 (B, nv), segment, playback, [latch]) → a stepper (`stepper` below)
    run_one: Callable | None = None   # (scene, reference, qpos0, qvel0, playback, record) → Trace: one rollout
                                      # that records its joint positions (`replay` below); None: the engine can't


def default_engine(scene) -> str:
    """The engine a scene (or scene class) plays in unless told otherwise on a CPU: the first of its `engines`."""
    return next(iter(scene.engines))


def engine_of(scene, engine) -> Engine:
    """The scene's Engine named `engine`; ValueError naming the scene's engines when it has no such one."""
    if engine not in scene.engines:
        raise ValueError(f"engine {engine!r}: one of {tuple(scene.engines)} for this scene")
    return scene.engines[engine]


def rollout(scene, engine, playback="time", batch=None) -> Callable:
    """The scene's rollout in `engine`: a function (references (B, T, …), qpos0 (B, nq), qvel0 (B, nv)) → Trace (B, T, …).

    references: the scene's references stacked (sims.controller.stack), one row per physics step;
    playback: sims.controller.PLAYBACKS; batch (MJX only): how the one-rollout function maps over
    the batch, `jax.vmap` (None) or a map sharded over devices. The result is in the engine's
    dtype (MJX: float32 jax arrays; C: float64 numpy arrays)."""
    return engine_of(scene, engine).rollout(scene, playback, batch)


def stepper(scene, engine, qpos0, qvel0, segment, playback="time", latch=None):
    """The scene's rollouts of a batch in `engine`, advanced in segments: initial states qpos0 (B, nq), qvel0 (B, nv).

    The stepper's `advance(refs, steps)` runs every rollout `steps` physics steps on from where it
    stands (refs: B references, full length from t = 0, played as `playback`; MJX: steps a
    multiple of `segment`, the length of its one compiled scan) and returns those steps' Trace
    rows (B, steps, …), recorded after each step; `latched` (B,) says which measured contact.
    latch: what latches contact, "force" (the contact force every physics step) or, on a robot with a
    force sensor, "sensor" (its readings); None: the scene's stepper's default."""
    kw = {} if latch is None else {"latch": latch}
    return engine_of(scene, engine).stepper(scene, qpos0, qvel0, segment, playback=playback, **kw)


def replay(scene, ref, qpos0, qvel0, playback="time", engine="c"):
    """One rollout of the scene's reference ref (no batch axis) from qpos0 (nq,), qvel0 (nv,) that records the
    joint positions, for renders and viewers: (Trace (T, …), qpos (T, nq)), rows after each step."""
    run = engine_of(scene, engine).run_one
    if run is None:
        raise ValueError(f"engine {engine!r} does not record joint positions; replay in one of "
                         f"{tuple(k for k, e in scene.engines.items() if e.run_one is not None)}")
    record = {}
    trace = run(scene, ref, qpos0, qvel0, playback, record)
    return trace, record["qpos"]


def serial(run_one) -> Callable:
    """The `Engine.rollout` of an engine that plays one rollout at a time.

    run_one(scene, reference, qpos0 (nq,), qvel0 (nv,), playback) → Trace (T, …); the batched
    rollout maps it over the batch's rows and stacks the Traces."""
    def make_rollout(scene, playback="time", batch=None):
        if batch is not None:
            raise ValueError("this engine plays one rollout at a time: it takes no batch map")

        def play(refs, qpos0, qvel0) -> Trace:
            runs = [run_one(scene, type(refs)(*(a[i] for a in refs)), qpos0[i], qvel0[i], playback)
                    for i in range(len(qpos0))]
            return Trace(*(np.stack(a) for a in zip(*runs)))

        return play

    return make_rollout


@functools.lru_cache(maxsize=8)
def model(scene):
    """The scene's MjModel (`scene.model()`), compiled once per scene value for the C engines and steppers."""
    return scene.model()
