"""What the planners of one structure build once, kept per process and on disk (docs/startup.md).

A `Build` holds what depends only on the static structure (and on which task parameters are
zero, the one way a task's values reach the derivatives' sparsity): the transcription, its
derivative patterns and colourings, the compiled kernels of `solvers.nlp.Kernels` (which take
a task and a scaling as arguments), the start function (bounds, first guess and variable scale
of a task), the row labels and the two-sided inequality pairs.  `Build.of(structure, params)`
returns the process's build of that key, else the on-disk one (`jaxto.planning.store`), else
builds it (and stores it).  A planner of a known structure then costs two calls of compiled
functions: its own scaling, at its own reference task, as a planner built alone would have.
"""
from __future__ import annotations

import hashlib
import json
from concurrent.futures import ThreadPoolExecutor

import jax
import jax.numpy as jnp
import numpy as np

from jaxto.planning import store
from jaxto.problem import object_models
from jaxto.problem.phases import Structure
from solvers.nlp import Kernels, ScaledNLP

_BUILDS: dict = {}


def digest(params) -> str:
    """SHA-256 of a task's tree and values (a key part for what bakes a task in)."""
    leaves, tree = jax.tree_util.tree_flatten(params)
    h = hashlib.sha256(str(tree).encode())
    for v in leaves:
        h.update(np.asarray(v, dtype=np.float64).tobytes())
    return h.hexdigest()


def signature(params) -> tuple:
    """Which numbers of a task are zero (and the tree and shapes of its parameters): tasks of one
    structure alike in this share derivative patterns (those found at the task's `pattern_params`;
    tasks that differ only where those set a value, the rolling friction, may share them too)."""
    leaves, tree = jax.tree_util.tree_flatten(params)
    return str(tree), tuple((np.shape(v), np.flatnonzero(np.ravel(np.asarray(v)) == 0).tobytes()) for v in leaves)


class Build:
    """The structure's transcription `tr`, `kernels`, `labels` (the solver's row_labels option),
    `mirror` (the two-sided pairs of inequality rows, `Kernels.mirrors`) and `start(params)` → one flat array
    [lower, upper, first guess, variable scale] (compiled)."""

    def __init__(self, structure: Structure, params):
        """Built from scratch at the task `params` (patterns at its `pattern_params`), the start function
        and the kernels compiled ahead of time."""
        self._begin(structure)
        self._install({}, params, ("start",))
        lo, hi, guess, s = self.split(self.start(params))
        tr = self.tr
        self.kernels = Kernels(tr.objective, tr.eq, tr.ineq, tr.n, tr.pattern_params(params), s, guess)
        self.labels = tr.row_labels(params)
        self._install({}, params, Kernels.JITTED)
        nlp = self.nlp(params)
        self.mirror = self.kernels.mirrors(params, nlp.s) if nlp.m_in else np.zeros(0, int)

    def _begin(self, structure):
        self.structure = structure
        self.tr = object_models.transcription(structure)
        self.start = jax.jit(self._start)

    @classmethod
    def of(cls, structure: Structure, params) -> Build:
        """The build of this structure and signature: the process's, the disk's, or a new one (stored)."""
        k = (structure, signature(params))
        if k not in _BUILDS:
            name = store.key(*k) if store.folder() is not None else None
            build = cls._load(structure, params, name) if name else None
            if build is None:
                build = cls(structure, params)
                if name:
                    build._save(name)
            _BUILDS[k] = build
        return _BUILDS[k]

    def _start(self, q):
        tr = self.tr
        return jnp.concatenate([*tr.bounds(q), tr.initial_guess(q), tr.typical_scale(q)])

    @staticmethod
    def split(flat):
        """(lower, upper, first guess, variable scale) of `start`'s output, as NumPy arrays."""
        return np.split(np.asarray(flat), 4)

    def nlp(self, params) -> ScaledNLP:
        """The scaled NLP at the reference task `params` (its own scaling, the shared kernels)."""
        _, _, guess, s = self.split(self.start(params))
        return ScaledNLP.from_kernels(self.kernels, s, self.kernels.scaling(guess / s, params, s))

    # --- compiled functions -------------------------------------------------------------------
    def _install(self, executables: dict, params, names=("start", *Kernels.JITTED)):
        """Use the executable given for each of `names` (name → jax.stages.Compiled), compiling the
        others ahead of time at the shapes and types of `params`; each falls back to its jitted
        function for arguments of other shapes or types."""
        np_params = jax.tree_util.tree_map(np.asarray, params)
        fns = {k: self.start if k == "start" else getattr(self.kernels, k) for k in names}
        args = {k: (np_params,) if k == "start" else self.kernels.arguments(np_params)[k] for k in names}
        todo = [k for k in names if k not in executables]
        compiled = {}
        if todo:
            with ThreadPoolExecutor(len(todo)) as pool:        # XLA compiles without the GIL: side by side
                compiled = dict(zip(todo, pool.map(lambda k: store.compile_whole(fns[k], args[k], store.QUICK), todo)))
        for k in names:
            wrapped = _Compiled(executables[k] if k in executables else compiled[k], fns[k])
            if k == "start":
                self.start = wrapped
            else:
                setattr(self.kernels, k, wrapped)

    # --- on disk --------------------------------------------------------------------------------
    def _save(self, name):
        labels = {k: [None if v is None else str(v) for v in rows] for k, rows in self.labels.items()}
        arrays = {**self.kernels.state(), "mirror": self.mirror,
                  "labels": np.frombuffer(json.dumps(labels).encode(), np.uint8)}
        store.save(name, arrays, {"start": self.start.compiled,
                                  **{k: getattr(self.kernels, k).compiled for k in Kernels.JITTED}})

    @classmethod
    def _load(cls, structure, params, name):
        """The stored build `name`, or None (none, or one that does not hold: then removed)."""
        entry = store.load(name)
        if entry is None:
            return None
        arrays, payloads = entry
        build = cls.__new__(cls)
        build._begin(structure)
        tr = build.tr
        try:
            build.kernels = Kernels(tr.objective, tr.eq, tr.ineq, tr.n, None, state=arrays)
            build.mirror = arrays["mirror"]
            build.labels = {k: np.asarray(v, dtype=object) for k, v in json.loads(arrays["labels"].tobytes()).items()}
            np_params = jax.tree_util.tree_map(np.asarray, params)
            args = {"start": (np_params,), **build.kernels.arguments(np_params)}
            if set(payloads) != set(args):
                raise ValueError("executables missing")
            executables = {k: store.executable(payloads[k], args[k]) for k in args}
            for k, compiled in executables.items():        # each runs, or the entry is not used
                jax.block_until_ready(compiled(*args[k]))
            build._install(executables, params)
        except Exception:                    # noqa: BLE001 — a stored build that does not load is not used
            store.discard(name)
            return None
        return build


class _Compiled:
    """A compiled function; arguments of other types or shapes go to its jitted function (traced)."""

    def __init__(self, compiled, jitted):
        self.compiled, self._jitted = compiled, jitted

    def __call__(self, *args):
        try:
            return self.compiled(*args)
        except TypeError:
            return self._jitted(*args)
