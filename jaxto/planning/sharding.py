"""A batch axis sharded over devices with JAX's own sharding (`jax.sharding.Mesh`, `jax.shard_map`).

    mesh = sharding.mesh("all")                       # or an int, or "4"
    fn = sharding.spmd(jax.vmap(one_task), mesh)      # each device maps its own slice of the batch
    out = sharding.run(fn, mesh, batch)               # pad, shard, call, gather in order, unpad

Tasks of a batch study are independent, so every device runs its slice with no communication
(`shard_map`, not GSPMD: a batched `while_loop` then stops on each device when its own tasks
have converged).  The batch is padded to a multiple of the device count by repeating its last
task; padded results are dropped.  Several hosts: `initialize()` starts `jax.distributed` from
the environment (see README, "Scale-out"); `jax.devices()` is then every host's devices, each
process feeds its own shards and every process gets the whole result back.
"""
from __future__ import annotations

import os

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from jaxto.problem.scenario import ScenarioError

AXIS = "batch"
ENV = ("JAX_COORDINATOR_ADDRESS", "JAXTO_NUM_PROCESSES", "JAXTO_PROCESS_ID")


def initialize():
    """`jax.distributed.initialize` when JAX_COORDINATOR_ADDRESS is set (once; before any computation).

    JAXTO_NUM_PROCESSES and JAXTO_PROCESS_ID give the process count and this process's index;
    left unset, JAX detects them on SLURM, Open MPI and the like."""
    address = os.environ.get(ENV[0])
    if not address or jax.distributed.is_initialized():
        return
    counts = {}
    for var in ENV[1:]:
        text = os.environ.get(var)
        try:
            counts[var] = None if text is None else int(text)
        except ValueError:
            raise ScenarioError(f"{var}={text!r}: expected an integer") from None
    n, pid = counts[ENV[1]], counts[ENV[2]]
    if n is not None and (n < 1 or pid is None or not 0 <= pid < n):
        raise ScenarioError(f"{ENV[1]}={n}, {ENV[2]}={pid}: need 0 <= process id < number of processes")
    jax.distributed.initialize(address, num_processes=n, process_id=pid)


def count(spec) -> int:
    """The device count that a ``--devices`` value names: "all", or an integer from 1 to the devices available.

    Several processes take "all" (or its number): every process must own part of the mesh."""
    available = len(jax.devices())
    if spec is None:
        return 1 if jax.process_count() == 1 else available
    if spec == "all":
        return available
    try:
        n = int(spec)
    except (TypeError, ValueError):
        raise ScenarioError(f"--devices {spec}: expected 'all' or a number of devices (1 to {available})") from None
    if not 1 <= n <= available:
        raise ScenarioError(f"--devices {spec}: {available} device(s) available "
                            f"({jax.devices()[0].platform}); give 1 to {available} or 'all'")
    if jax.process_count() > 1 and n != available:
        raise ScenarioError(f"--devices {spec}: {jax.process_count()} processes share {available} devices; give 'all'")
    return n


def mesh(spec=None) -> Mesh:
    """A one-axis mesh over the first `count(spec)` devices (None: one device; all of them on several hosts)."""
    return Mesh(np.array(jax.devices()[:count(spec)]), (AXIS,))


def names(m: Mesh) -> list[str]:
    """The mesh's devices as the JSON reports them."""
    return [str(d) for d in m.devices.flat]


def spmd(batched, m: Mesh):
    """`batched` (a function of arrays with a leading batch axis) run on each device's slice of it.

    No collectives inside, so no replication check (check_vma would reject the solvers' scans,
    whose carries start from constants).  On one device, `batched` itself (no partitioning to do;
    a CPU batch of 16 `halt` tasks with the shard_map took 0–6 % longer, interleaved in one process)."""
    if m.devices.size == 1:
        return batched
    return jax.shard_map(batched, mesh=m, in_specs=PartitionSpec(AXIS), out_specs=PartitionSpec(AXIS),
                         check_vma=False)


def padded(n: int, m: Mesh) -> int:
    """The batch size n rounded up to a multiple of the mesh's device count."""
    d = m.devices.size
    return -(-n // d) * d


def pad(tree, size: int):
    """Host arrays with a leading batch axis, grown to `size` by repeating the last row."""
    def grow(a):
        a = np.asarray(a)
        return np.concatenate([a, np.repeat(a[-1:], size - a.shape[0], axis=0)]) if size > a.shape[0] else a
    return jax.tree.map(grow, tree)


def put(tree, m: Mesh):
    """Host arrays (the same on every process) → global arrays split along the batch axis over the mesh."""
    sh = NamedSharding(m, PartitionSpec(AXIS))
    return jax.tree.map(lambda a: jax.make_array_from_callback(a.shape, sh, lambda idx: a[idx]), tree)


def gather(tree, n: int | None = None):
    """Global arrays → host arrays of the whole batch in order (on every process), the first n rows."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils
        tree = multihost_utils.process_allgather(tree, tiled=True)
    return jax.tree.map(lambda a: np.asarray(a)[:n], tree)


def run(fn, m: Mesh, *args):
    """fn(*args) with args padded, sharded over the mesh; the result gathered, padding removed."""
    n = jax.tree.leaves(args)[0].shape[0]
    return gather(fn(*put(pad(args, padded(n, m)), m)), n)
