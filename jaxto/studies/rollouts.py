"""The studies' one rollout runner: batches of references played on a scene in one engine, chunked and sharded.

`Rollouts(scene, engine)` plays rollout j of a batch as refs[which[j]] from (qpos0[j], qvel0[j])
through the scene's own engine (sims.engines): MJX a chunk of the batch per call (sharded over
devices, each chunk padded to one shape: one compilation), MuJoCo's C engine one rollout at a
time; `play` returns the whole Trace, `evaluate` each chunk's metrics (sims.metrics) as it comes,
so that a large batch is never held whole. A tqdm bar follows the chunks of a batch of 64 or more.
"""
from __future__ import annotations

import time

import jax
import numpy as np
from tqdm import tqdm

import sims.engines
from jaxto.planning import sharding
from jaxto.problem import scenario
from sims import controller, metrics
from sims.trace import Trace

BAR_FROM = 64          # rollouts in a batch from which the progress bar shows


def mesh(engine, devices):
    """The mesh an engine's batches are sharded over (`--devices`: None, a count or "all"); ScenarioError naming
    --engine for an engine sims does not have, naming --devices for several devices to an engine that plays
    one rollout at a time."""
    if engine not in sims.engines.ENGINES:
        raise scenario.ScenarioError(f"--engine: {' or '.join(map(repr, sorted(sims.engines.ENGINES)))} (got {engine!r})")
    m = sharding.mesh(devices)
    if engine not in sims.engines.BATCHED and m.devices.size > 1:
        raise scenario.ScenarioError(f"--devices {devices}: sharding applies to MJX batches (--engine mjx); "
                                     "the C engine runs on the host, one rollout at a time")
    return m


class Rollouts:
    """Batches of rollouts of one scene in one engine; `played` and `seconds` count the rollouts played and their time."""

    def __init__(self, scene, engine="c", chunk=None, devices=None, bar=False):
        """engine: one of the scene's engines (sims.engines); chunk: rollouts per MJX call, rounded up to a multiple
        of the devices (None: a whole batch per call, unpadded); devices: a ``--devices`` value (None: one device);
        bar: show the progress bar."""
        self.mesh = mesh(engine, devices)
        self.scene, self.engine, self.bar = scene, engine, bar
        self.batched = engine in sims.engines.BATCHED
        self.chunk = None if chunk is None else sharding.padded(chunk, self.mesh)
        self.devices = sharding.names(self.mesh) if self.batched else []
        self.played, self.seconds = 0, 0.0
        self._play = {}

    def rollout(self, playback):
        """The scene's batched rollout in the engine for `playback` (sims.controller.PLAYBACKS), built once."""
        if playback not in self._play:
            shard = (lambda one: sharding.spmd(jax.vmap(one), self.mesh)) if self.batched else None
            self._play[playback] = sims.engines.rollout(self.scene, self.engine, playback, shard)
        return self._play[playback]

    def chunks(self, refs, which, qpos0, qvel0, playback="time", desc="rollouts"):
        """Trace (n, T, …) float64 of each chunk in turn, rollouts in order: rollout j plays refs[which[j]] from
        qpos0[j] (nq,), qvel0[j] (nv,)."""
        which = np.asarray(which)
        total = len(which)
        size = (self.chunk or total) if self.batched else 1
        t0 = time.perf_counter()
        for a in tqdm(range(0, total, size), desc=desc, disable=not self.bar or total < BAR_FROM, leave=False):
            idx = np.arange(a, min(a + size, total))
            pad = np.concatenate([idx, np.full(size - len(idx), idx[-1])]) if self.batched and self.chunk else idx
            batch = controller.stack([refs[i] for i in which[pad]])
            if self.batched:
                args = jax.tree.map(lambda x: np.asarray(x, np.float32), (batch, qpos0[pad], qvel0[pad]))  # MJX's dtype
                tr = sharding.run(self.rollout(playback), self.mesh, *args)
            else:
                tr = self.rollout(playback)(batch, qpos0[pad], qvel0[pad])
            yield Trace(*(np.asarray(x, np.float64)[:len(idx)] for x in tr))
        self.seconds += time.perf_counter() - t0
        self.played += total

    def play(self, refs, qpos0, qvel0, which=None, playback="time", desc="rollouts") -> Trace:
        """The Trace (N, T, …) float64 of N rollouts (`chunks`; which None: rollout j plays refs[j])."""
        which = np.arange(len(refs)) if which is None else which
        parts = list(self.chunks(refs, which, qpos0, qvel0, playback, desc))
        return Trace(*(np.concatenate(a) for a in zip(*parts)))

    def evaluate(self, refs, which, qpos0, qvel0, workspace, playback="time", desc="rollouts") -> dict:
        """sims.metrics.evaluate of every rollout of `chunks`, against refs[0]'s normal and the scene's half-size,
        the end-effector within workspace (lo, hi): dict metric → (N,)."""
        sc, n = self.scene, refs[0].normal.astype(np.float64)
        parts = [metrics.evaluate(tr, sc.timestep, n, sc.half_size, *workspace)
                 for tr in self.chunks(refs, which, qpos0, qvel0, playback, desc)]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
