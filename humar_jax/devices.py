"""Several devices through JAX's own SPMD sharding: a 1-D ``("data",)`` mesh, arrays split along a
batch axis over it, the rest replicated, and the compiler doing the communication (gradients
all-reduced, no ``pmap``, no hand-written collectives).

Callers take ``devices``: ``None`` or ``1`` (one device: the code path of a single device,
unchanged), an ``int`` ``N`` (the first ``N`` of ``jax.devices()``), ``"all"``, or a
:class:`jax.sharding.Mesh` built elsewhere (its devices flattened onto the one ``"data"`` axis).
:func:`as_mesh` turns that into ``None`` or a mesh. A batch axis whose length is not a multiple of
``N`` is padded with copies of its last entry (:func:`pad_to_multiple`) by the drivers that say so;
the padded entries' results are dropped.

Multi-host: :func:`initialize_distributed` wraps ``jax.distributed.initialize`` (coordinator
address, number of processes, process id, from arguments or the ``JAX_COORDINATOR_ADDRESS`` /
``JAX_NUM_PROCESSES`` / ``JAX_PROCESS_ID`` environment variables, else JAX's cluster detection:
SLURM, Open MPI, Kubernetes, Cloud TPU). After it ``jax.devices()`` lists every process's devices,
so ``"all"`` spans hosts. :func:`put` builds global arrays with ``jax.make_array_from_callback``
from the full array, which every process holds (the drivers here derive their batches from seeds,
so every process computes the same global batch and contributes its own devices' rows).
"""

from __future__ import annotations

import contextlib
import contextvars
import os

import jax
import numpy as np

from humar_jax.errors import ConfigError

#: The one mesh axis.
AXIS = "data"

_DEFAULT: contextvars.ContextVar = contextvars.ContextVar("humar_devices", default=None)


def device_count(devices) -> int:
    """How many devices ``devices`` (``None``, an int, ``"all"`` or a Mesh) asks for; refuses more
    than ``len(jax.devices())`` and anything else with one ConfigError."""
    if devices is None:
        return 1
    if isinstance(devices, jax.sharding.Mesh):
        return int(devices.devices.size)
    have = len(jax.devices())
    if isinstance(devices, str):
        if devices.strip().lower() == "all":
            return have
        try:
            devices = int(devices)
        except ValueError:
            raise ConfigError(f"devices must be 'all' or a count, got {devices!r}") from None
    if isinstance(devices, bool) or not isinstance(devices, (int, np.integer)):
        raise ConfigError(f"devices must be 'all' or a count, got {devices!r}")
    if not 1 <= devices <= have:
        raise ConfigError(f"devices: asked for {devices}, this process sees {have} "
                          f"({jax.default_backend()}: {', '.join(str(d) for d in jax.devices()[:4])}"
                          f"{', ...' if have > 4 else ''})")
    return int(devices)


def make_mesh(devices="all") -> jax.sharding.Mesh:
    """A 1-D mesh with axis ``"data"`` over ``devices`` (an int ``N``: the first ``N`` devices of
    ``jax.devices()``; ``"all"``: every one). Auto axis type: the compiler propagates shardings."""
    auto = (jax.sharding.AxisType.Auto,)
    if isinstance(devices, jax.sharding.Mesh):
        return jax.sharding.Mesh(devices.devices.reshape(-1), (AXIS,), axis_types=auto)
    n = device_count(devices)
    return jax.make_mesh((n,), (AXIS,), axis_types=auto, devices=jax.devices()[:n])


def as_mesh(devices) -> jax.sharding.Mesh | None:
    """``None`` for one device (``None`` or ``1``: callers keep their single-device path), else
    :func:`make_mesh`. A Mesh passes through (re-axed onto ``"data"``), even of one device."""
    if isinstance(devices, jax.sharding.Mesh):
        return make_mesh(devices)
    return None if device_count(devices) == 1 else make_mesh(devices)


@contextlib.contextmanager
def default_devices(devices):
    """Within the block, library calls given ``devices=None`` use ``devices`` (how ``humar train
    --devices`` reaches :func:`humar_jax.recognition.train.train_group` through the drivers)."""
    device_count(devices)  # refuse a bad value before any work
    token = _DEFAULT.set(devices)
    try:
        yield
    finally:
        _DEFAULT.reset(token)


def resolve(devices) -> jax.sharding.Mesh | None:
    """:func:`as_mesh` of ``devices``, or of the :func:`default_devices` in force when it is ``None``."""
    return as_mesh(_DEFAULT.get() if devices is None else devices)


def replicated(mesh: jax.sharding.Mesh) -> jax.sharding.NamedSharding:
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())


def batch_sharding(mesh: jax.sharding.Mesh, axis: int = 0) -> jax.sharding.NamedSharding:
    """Split axis ``axis`` over ``"data"``, the others whole."""
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec(*([None] * axis), AXIS))


def put(tree, sharding: jax.sharding.NamedSharding):
    """Every leaf of ``tree`` as a global array with ``sharding``. One process: ``jax.device_put``.
    Several: each process passes the same full array and keeps its own devices' pieces."""
    if jax.process_count() == 1:
        return jax.device_put(tree, sharding)

    def one(a):
        a = np.asarray(a)
        return jax.make_array_from_callback(a.shape, sharding, lambda idx: a[idx])

    return jax.tree.map(one, tree)


def replicate(tree, mesh: jax.sharding.Mesh):
    """Every leaf whole on every device of ``mesh``."""
    return put(tree, replicated(mesh))


def shard_leading(tree, mesh: jax.sharding.Mesh, axis: int = 0):
    """Every leaf split along ``axis`` over the mesh (its length must be a multiple of the mesh's
    size: :func:`pad_to_multiple` first)."""
    n = mesh.devices.size
    for a in jax.tree.leaves(tree):
        if np.shape(a)[axis] % n:
            raise ConfigError(f"axis {axis} of length {np.shape(a)[axis]} does not split over {n} devices; pad it "
                              "(pad_to_multiple)")
    return put(tree, batch_sharding(mesh, axis))


def padded_length(n: int, multiple: int) -> int:
    return -(-n // multiple) * multiple


def pad_to_multiple(tree, multiple: int, axis: int = 0):
    """Every leaf's ``axis`` padded up to a multiple of ``multiple`` with copies of its last entry
    (real values: padded streams, worlds or windows compute like the last one, with no NaN or
    empty case) -> ``(padded tree, original length)``; drop the padding with ``[:length]``."""
    leaves = jax.tree.leaves(tree)
    n = np.shape(leaves[0])[axis]
    if n == 0 or any(np.shape(a)[axis] != n for a in leaves):
        raise ConfigError(f"pad_to_multiple: the leaves' axis {axis} lengths differ or are 0: "
                          f"{[np.shape(a)[axis] for a in leaves]}")
    extra = padded_length(n, multiple) - n

    def one(a):
        if not extra:
            return a
        xp = np if isinstance(a, np.ndarray) else jax.numpy
        last = xp.take(a, xp.asarray([n - 1]), axis=axis)
        return xp.concatenate([a, xp.repeat(last, extra, axis=axis)], axis=axis)

    return jax.tree.map(one, tree), n


def initialize_distributed(coordinator_address: str | None = None, num_processes: int | None = None,
                           process_id: int | None = None) -> bool:
    """``jax.distributed.initialize`` for a multi-host run, before any JAX computation. Arguments
    left ``None`` come from ``JAX_COORDINATOR_ADDRESS`` (``host:port`` of process 0),
    ``JAX_NUM_PROCESSES``, ``JAX_PROCESS_ID``; with none of the three set anywhere, JAX detects the
    cluster (SLURM, Open MPI, ...) itself. Returns ``True`` if it initialised, ``False`` for the
    single-process case (``num_processes == 1``, nothing started) or when already initialised."""
    env = os.environ
    addr = coordinator_address or env.get("JAX_COORDINATOR_ADDRESS") or None
    nproc, pid = num_processes, process_id
    for name, value, var in (("num_processes", nproc, "JAX_NUM_PROCESSES"), ("process_id", pid, "JAX_PROCESS_ID")):
        if value is None and env.get(var, "").strip():
            try:
                value = int(env[var])
            except ValueError:
                raise ConfigError(f"{var}={env[var]!r} is not an integer") from None
            if name == "num_processes":
                nproc = value
            else:
                pid = value
    if nproc is not None and nproc < 1:
        raise ConfigError(f"the number of processes must be >= 1, got {nproc}")
    if pid is not None and nproc is not None and not 0 <= pid < nproc:
        raise ConfigError(f"the process id must be in 0..{nproc - 1}, got {pid}")
    if nproc == 1 and (pid or 0) == 0:
        return False  # one process: nothing to coordinate
    given = [v is not None for v in (addr, nproc, pid)]
    if any(given) and not all(given):
        raise ConfigError("a multi-process run needs the coordinator address (host:port), the number of processes "
                          "and this process's id (--coordinator / --num-processes / --process-id or JAX_COORDINATOR_"
                          "ADDRESS / JAX_NUM_PROCESSES / JAX_PROCESS_ID), or none of them for a detected cluster")
    if jax.distributed.is_initialized():
        return False
    try:
        jax.distributed.initialize(addr, nproc, pid)
    except (RuntimeError, ValueError) as exc:
        raise ConfigError(f"jax.distributed.initialize failed: {exc}") from None
    return True
