"""Scale-out: map a pure per-item function over items with ``dask.distributed``.

One function, :func:`map_items`, runs ``fn(item)`` for every item

- on an **existing Dask cluster** when a scheduler address is given (``params.yaml``
  ``compute.scheduler_address``, overridden by the environment variable
  ``TRUNKDYN_SCHEDULER``; see :func:`scheduler_address`);
- else on a **local cluster** of ``compute.workers`` worker processes with one thread
  each, started for the call and shut down after it;
- else, with 0 or 1 workers, **in this process**, one item after the other (no cluster).

Results come back in the order of ``items`` whichever worker computed them, so a run is
bit-identical to a serial one as long as ``fn`` is pure (same input → same output, no
shared state); every per-trial and per-subject function of the study is. A
:class:`~trunkdyn.errors.TrunkdynError` raised by ``fn`` in a worker is re-raised here as
the same error with the same message (:class:`~trunkdyn.errors.InputError` keeps its
problem, source and line); a worker that dies or a cluster that cannot be reached is a
:class:`~trunkdyn.errors.ComputeError`, or an :class:`~trunkdyn.errors.InputError` naming
the address. Any other exception of ``fn`` (a bug) is re-raised unchanged, with the
worker's traceback.

Items and results travel between processes serialised by Dask (pickle, in memory only);
the local cluster's workers are started with a plain in-memory store, so nothing is ever
spilled to disk. The compiled stability kernels (:mod:`trunkdyn.stability.native`) are
loaded in each worker from the machine's cache rather than recompiled; the first run on a
fresh machine compiles them once.

``fn`` must be importable by the workers (a module-level function, or a
:func:`functools.partial` of one), e.g. ``map_items(partial(muscle_forces,
config=config), subjects)`` for the per-subject muscle forces.
"""

from __future__ import annotations

import logging
import os
from typing import Any, Callable, Iterable

from ..config import DEFAULTS, Compute
from ..errors import ComputeError, InputError, TrunkdynError
from .progress import progress_bar

__all__ = ["ENV_SCHEDULER", "scheduler_address", "map_items"]

#: Environment variable naming a Dask scheduler (``tcp://host:8786``); overrides params.
ENV_SCHEDULER = "TRUNKDYN_SCHEDULER"

#: Seconds to wait for a scheduler at a given address before giving up.
CONNECT_TIMEOUT_S = 20.0


def scheduler_address(compute: Compute = DEFAULTS.compute, *, environ=None) -> str | None:
    """The Dask scheduler to compute on: a non-empty ``TRUNKDYN_SCHEDULER`` in
    ``environ`` (default ``os.environ``), else ``compute.scheduler_address`` (None: no scheduler; the work runs locally)."""
    env = os.environ if environ is None else environ
    return env.get(ENV_SCHEDULER) or compute.scheduler_address


def map_items(fn: Callable[[Any], Any], items: Iterable, *, scheduler_address: str | None = None,
              workers: int = 1, progress: bool = False, label: str = "trunkdyn") -> list:
    """``[fn(item) for item in items]``, computed in parallel with Dask.

    Parameters
    ----------
    fn : callable
        Pure function of one item, importable by the workers.
    items : iterable
        The items; each is sent to a worker as is.
    scheduler_address : str, optional
        Address of a running Dask scheduler; the work goes there, ``workers`` is ignored.
    workers : int
        Without an address: worker processes of a local cluster (one thread each); 0 or
        1 computes in this process, without a cluster. Never more workers than items.
    progress : bool
        Draw a progress bar (tqdm) on standard error.
    label : str
        The progress bar's label.

    Returns
    -------
    list
        ``fn(item)`` for each item, in the order of ``items``.

    Raises
    ------
    TrunkdynError
        A library error raised by ``fn``: in-process the first item's, on a cluster the
        first to arrive (the remaining items are cancelled).
    ComputeError
        A worker died (e.g. killed for memory) or the cluster failed.
    InputError
        The scheduler address cannot be reached.
    """
    items = list(items)
    if workers < 0:
        raise InputError(f"workers must be ≥ 0, got {workers}")
    if not items:
        return []
    if scheduler_address is None and min(workers, len(items)) <= 1:
        out = []
        with progress_bar(len(items), progress, label) as bar:
            for item in items:
                out.append(fn(item))
                bar.update()
        return out
    return _map_distributed(fn, items, scheduler_address, min(workers, len(items)),
                            progress, label)


def _map_distributed(fn, items, address, workers, progress, label) -> list:
    from distributed import Client, LocalCluster

    if address is not None:
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {address!r} "
                             f"(compute.scheduler_address or {ENV_SCHEDULER}): {exc}") from None
        with client:
            return _run(client, fn, items, progress, label)
    # data=dict: the workers keep results in memory only (no spilling to disk, which
    # would pickle them into the worker's directory). dashboard_address ":0": the
    # scheduler's HTTP server on a free port (None would still take 8787, which another
    # cluster may hold).
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.CRITICAL,
                               data=dict)
    except (RuntimeError, OSError, TimeoutError) as exc:
        raise ComputeError(f"could not start a local Dask cluster of {workers} workers "
                           f"({exc}); set compute.workers to 1 to compute in-process") from exc
    with cluster, Client(cluster, set_as_default=False) as client:
        return _run(client, fn, items, progress, label)


def _run(client, fn, items, progress, label) -> list:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures = client.map(fn, items, pure=False)
    index = {f.key: k for k, f in enumerate(futures)}
    out: list = [None] * len(items)
    try:
        with progress_bar(len(items), progress, label) as bar:
            for fut in as_completed(futures, loop=client.loop):
                if fut.status == "error":
                    exc = fut.exception()
                    if isinstance(exc, TrunkdynError):
                        raise exc
                    if isinstance(exc, KilledWorker):
                        raise ComputeError(f"a Dask worker died computing item "
                                           f"{index[fut.key]} ({exc})") from None
                    fut.result()  # re-raises any other error with the worker's traceback
                if fut.status == "cancelled":
                    raise ComputeError(f"item {index[fut.key]} was cancelled by the cluster")
                out[index[fut.key]] = fut.result()
                bar.update()
    except BaseException:
        client.cancel(futures)
        raise
    return out
