"""The on-disk cache of structure builds: keyed files of arrays and compiled executables (docs/startup.md).

An entry is one ``.npz`` file named by the SHA-256 of its key: the format version, the jaxto
version and a digest of the source its functions are traced from, the JAX and jaxlib versions,
the backend, device and CPU, ``XLA_FLAGS``, and what the caller adds (the structure).  It holds
named NumPy arrays and serialised executables with a checksum each; it is written to a temporary
file and renamed, so a reader sees a whole entry or none.  An entry whose key, checksums, format
or executables' argument shapes do not match is dropped and built again, never used.

The folder is off until `configure` names one (the `jaxto` command does: beside JAX's persistent
compilation cache).  It must be writable by you alone: executables are loaded from it.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

FORMAT = 1
_SOURCES = ("jaxto/problem", "jaxto/planning", "solvers", "sims/friction.py")   # what is traced
_folder: Path | None = None
_environment: str | None = None


def configure(folder):
    """Keep builds in `folder` (created when first written); None: no on-disk cache."""
    global _folder
    _folder = None if folder is None else Path(folder)


def folder() -> Path | None:
    return _folder


def _source_digest() -> str:
    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for rel in _SOURCES:
        p = root / rel
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def _cpu() -> str:
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        lines = []
    picked = [next((ln for ln in lines if ln.startswith(k)), "") for k in ("model name", "flags")]
    return hashlib.sha256("\n".join([platform.machine(), *picked]).encode()).hexdigest()


def environment() -> str:
    """What every key includes: format, versions, source digest, backend, device, CPU, XLA flags."""
    global _environment
    if _environment is None:
        from importlib.metadata import PackageNotFoundError, version

        import jax
        import jaxlib
        try:
            ours = version("jaxto")
        except PackageNotFoundError:
            ours = "unknown"
        dev = jax.devices()[0]
        _environment = json.dumps([FORMAT, ours, _source_digest(), jax.__version__, jaxlib.__version__,
                                   dev.platform, dev.client.platform_version, dev.device_kind, jax.device_count(),
                                   _cpu(), os.environ.get("XLA_FLAGS", ""), sys.version_info[:2]])
    return _environment


def key(*parts) -> str:
    """The entry name of `parts` (reprs of the caller's key) in this environment."""
    return hashlib.sha256("\n".join([environment(), *map(repr, parts)]).encode()).hexdigest()


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def save(name: str, arrays: dict, executables: dict):
    """Write entry `name`: arrays (name → NumPy array), executables (name → jax.stages.Compiled of one
    array output).  Nothing is written (and nothing raised) where the folder is off or not writable."""
    if _folder is None:
        return
    from jax.experimental import serialize_executable
    members = {f"a_{k}": np.asarray(v) for k, v in arrays.items()}
    for k, compiled in executables.items():
        try:
            payload, _, _ = serialize_executable.serialize(compiled)
        except (ValueError, NotImplementedError):       # an executable that cannot be serialised: no entry
            return
        members[f"x_{k}"] = np.frombuffer(payload, dtype=np.uint8)
    manifest = {"format": FORMAT, "name": name, "digests": {k: _digest(v) for k, v in members.items()}}
    members["manifest"] = np.frombuffer(json.dumps(manifest).encode(), dtype=np.uint8)
    try:
        _folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=_folder, prefix=".tmp-", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **members)
            os.replace(tmp, _folder / f"{name}.npz")
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError:
        return


def load(name: str):
    """(arrays, executable payloads) of entry `name`, or None when there is none or it does not hold
    (a checksum, the format or the name not as written: the entry is removed)."""
    if _folder is None:
        return None
    path = _folder / f"{name}.npz"
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            members = {k: z[k] for k in z.files}
        manifest = json.loads(members.pop("manifest").tobytes())
        if (manifest.get("format") != FORMAT or manifest.get("name") != name
                or set(manifest["digests"]) != set(members)
                or any(_digest(v) != manifest["digests"][k] for k, v in members.items())):
            raise ValueError("stale or corrupt")
    except Exception:                        # noqa: BLE001 — whatever is wrong with it, it is not used
        discard(name)
        return None
    return ({k[2:]: v for k, v in members.items() if k.startswith("a_")},
            {k[2:]: v.tobytes() for k, v in members.items() if k.startswith("x_")})


def discard(name: str):
    """Remove entry `name` (one found not to hold)."""
    if _folder is not None:
        try:
            (_folder / f"{name}.npz").unlink()
        except OSError:
            pass


def executable(payload: bytes, args, out_tree=None):
    """The compiled executable of a payload, to be called with `args` (a tuple of example arguments or
    jax.ShapeDtypeStruct), returning a pytree of `out_tree` (default: one array); ValueError where its
    argument shapes or types differ from those."""
    import jax
    from jax.experimental import serialize_executable
    if b"custom-call" in payload or b"lapack" in payload:   # its HLO is in the payload: initialise where it calls out
        _initialize_lapack()
    out_tree = jax.tree_util.tree_structure(0) if out_tree is None else out_tree
    compiled = serialize_executable.deserialize_and_load(
        payload, jax.tree_util.tree_structure((tuple(args), {})), out_tree)
    want = [(tuple(getattr(a, "shape", np.shape(a))), np.dtype(a.dtype)) for a in jax.tree_util.tree_leaves(args)]
    have = [(tuple(i.shape), np.dtype(i.dtype)) for i in jax.tree_util.tree_leaves(compiled.args_info)]
    if want != have:
        raise ValueError("argument shapes or types differ")
    return compiled


def _initialize_lapack():
    """Load the LAPACK routines an executable's custom calls use (lowering them does it; loading one
    lowered elsewhere does not, and running it then crashes), as `jax.export` does for what it loads."""
    from jax._src.lax import linalg
    linalg.initialize_lapack()


# XLA's backend optimisation off: the planner's kernels (straight-line code of small fused loops)
# compile in about two thirds of the time and run as fast (docs/startup.md)
QUICK = {"xla_backend_optimization_level": 0}


def compile_whole(fn, args, options=None):
    """The jitted fn compiled ahead of time at args, by XLA itself and not from JAX's persistent
    compilation cache (an executable read from there is not whole once serialised again): under a
    compiler option of its own (at its default value), so that no entry of that cache has its key,
    and with nothing written to that cache meanwhile.  options: more XLA options (`QUICK`)."""
    with _no_cache_writes():
        return fn.lower(*args).compile({"xla_embed_ir_in_executable": False, **(options or {})})


_writes_off = {"depth": 0, "keep": None, "lock": threading.Lock()}


@contextlib.contextmanager
def _no_cache_writes():
    """Nothing written to JAX's persistent cache while inside, from any thread (re-entrant: the
    setting comes back when the last compile that turned it off ends)."""
    import jax
    w = _writes_off
    with w["lock"]:
        if w["depth"] == 0:
            w["keep"] = jax.config.jax_persistent_cache_min_compile_time_secs
            jax.config.update("jax_persistent_cache_min_compile_time_secs", float("inf"))
        w["depth"] += 1
    try:
        yield
    finally:
        with w["lock"]:
            w["depth"] -= 1
            if w["depth"] == 0:
                jax.config.update("jax_persistent_cache_min_compile_time_secs", w["keep"])


class Executable:
    """A jitted function compiled at fixed arguments, kept as the entry of `key(*parts)`: loaded from
    it when it holds, else compiled (`compile_whole`) and stored.  Calling it runs the executable
    and waits for the result; a stored one that fails to run is dropped, compiled again and rerun.
    Off (compiled each time) where the folder is off or the run spans several processes."""

    def __init__(self, parts, jitted, args, out_tree):
        import jax
        self._jitted, self._args, self._out_tree = jitted, tuple(args), out_tree
        self.name = key(*parts) if _folder is not None and jax.process_count() == 1 else None
        self.loaded = False
        entry = load(self.name) if self.name else None
        if entry is not None:
            try:
                self.compiled, self.loaded = executable(entry[1]["fn"], self._args, out_tree), True
            except Exception:                # noqa: BLE001 — an entry that does not load is not used
                discard(self.name)
        if not self.loaded:
            self._compile()

    def _compile(self):
        self.compiled, self.loaded = compile_whole(self._jitted, self._args), False
        if self.name:
            save(self.name, {}, {"fn": self.compiled})

    def __call__(self, *args):
        import jax
        try:
            return jax.block_until_ready(self.compiled(*args))
        except TypeError:                    # arguments of other types or shapes: traced and compiled by jit
            return jax.block_until_ready(self._jitted(*args))
        except jax.errors.JaxRuntimeError:
            if not self.loaded:
                raise
            discard(self.name)
            self._compile()
            return jax.block_until_ready(self.compiled(*args))
