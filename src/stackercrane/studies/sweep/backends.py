"""Where a study's tasks are computed: in this process, on local processes, on Dask.

One function, :func:`compute`, runs ``func(task)`` for a list of picklable
tasks (each with an ``index``) on one of the execution backends of the
studies and yields ``(task.index, result)`` as the results arrive:

``"serial"``
    In this process, in order.
``"processes"``
    :func:`~stackercrane.studies.sweep.pool.run_pool`: ``workers`` local
    processes that die with the command and retry a task whose worker was
    lost; or a :class:`~stackercrane.studies.sweep.pool.WorkerPool` given
    (kept for further runs).
``"dask"``
    A Dask cluster (optional package ``distributed``, the ``[sweep]``
    extra): a ``LocalCluster(n_workers=workers, threads_per_worker=1)``
    started for the run and closed after it, a running scheduler at
    ``scheduler`` (an address such as ``tcp://10.0.0.5:8786``), or a
    ``client`` given (not closed here).  Dask computes a task lost with a
    worker again (three retries).

A :class:`Session` keeps one pool or one Dask client for several runs (the
batches of an optimisation, the two stages of the rack cycles).  Sweeps
(:func:`~stackercrane.studies.sweep.run_study`), optimisations and the
warehouse's rack cycles all dispatch their work through this module.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ...core.validation import ParameterError, check_integer

__all__ = [
    "BACKENDS",
    "CONNECT_TIMEOUT_S",
    "Session",
    "check_backend",
    "check_scheduler",
    "compute",
    "connect",
    "start_local_cluster",
]

#: execution backends
BACKENDS = ("serial", "processes", "dask")
#: how long to try to reach a Dask scheduler given by its address (s)
CONNECT_TIMEOUT_S = 10.0


def import_distributed() -> Any:
    """The optional package ``distributed``, or a ParameterError naming the extra."""
    try:
        import distributed
    except ImportError:
        raise ParameterError(
            "backend",
            "dask needs the optional package distributed (pip install 'stackercrane[sweep]')",
        ) from None
    return distributed


def start_local_cluster(workers: int) -> Any:
    """A Dask ``Client`` on a new ``LocalCluster(n_workers=workers, threads_per_worker=1)``.

    Close it with ``client.close(); client.cluster.close()``.
    """
    import logging

    distributed = import_distributed()
    cluster = distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return distributed.Client(cluster)


def check_scheduler(address: object) -> str:
    """A Dask scheduler address (``tcp://host:port`` or ``host:port``), checked for form only."""
    if not isinstance(address, str) or not address.strip() or any(c.isspace() for c in address):
        raise ParameterError(
            "scheduler",
            "must be the address of a Dask scheduler, e.g. tcp://10.0.0.5:8786",
            address,
        )
    return address


def connect(address: str) -> Any:
    """A Dask ``Client`` of the scheduler at ``address`` (ParameterError if unreachable)."""
    distributed = import_distributed()
    try:
        return distributed.Client(address, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as err:
        raise ParameterError(
            "scheduler", f"cannot reach a Dask scheduler at {address} ({err})"
        ) from None


def check_backend(
    backend: object,
    workers: object = None,
    scheduler: object = None,
    client: Any = None,
    pool: Any = None,
) -> tuple[str, int, str | None]:
    """The backend named by these options, the number of workers and the scheduler address.

    ``scheduler`` or ``client`` imply ``"dask"``, ``pool`` ``"processes"``
    (with its size as the default number of workers); ``workers`` defaults
    to the number of CPUs.

    Raises
    ------
    ParameterError
        For an unknown backend, a pool given with a Dask scheduler or
        client, a malformed scheduler address or workers < 1.
    """
    if scheduler is not None:
        scheduler = check_scheduler(scheduler)
    if scheduler is not None or client is not None:
        backend = "dask"
    if pool is not None:
        if scheduler is not None or client is not None:
            raise ParameterError("pool", "cannot be given with a Dask scheduler or client")
        backend = "processes"
        workers = pool.workers if workers is None else workers
    if backend not in BACKENDS:
        raise ParameterError("backend", f"must be one of {', '.join(BACKENDS)}", backend)
    n = (os.cpu_count() or 1) if workers is None else check_integer("workers", workers, 1)
    return str(backend), n, scheduler  # type: ignore[return-value]


def _dask(
    func: Callable[[Any], Any], tasks: Sequence[Any], client: Any, key: str
) -> Iterator[tuple[int, Any]]:
    distributed = import_distributed()
    futures = [
        client.submit(func, t, key=f"stackercrane-{key}-{t.index}", retries=3) for t in tasks
    ]
    index = {f.key: t.index for f, t in zip(futures, tasks, strict=True)}
    try:
        for fut in distributed.as_completed(futures):
            yield index[fut.key], fut.result()
    finally:
        for fut in futures:
            fut.release()


def compute(
    func: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    backend: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    pool: Any = None,
    on_note: Callable[[str], None] | None = None,
    key: str = "task",
) -> Iterator[tuple[int, Any]]:
    """Yield ``(task.index, func(task))`` for every task, on the backend (module notes).

    Parameters
    ----------
    func : callable
        A picklable (module-level) function of one task.
    tasks : sequence
        Picklable objects with an integer ``index`` attribute.
    backend : {"serial", "processes", "dask"}
        Where to compute; ``scheduler`` or ``client`` imply ``"dask"``,
        ``pool`` ``"processes"``.
    workers : int, optional
        Local processes or workers of the local Dask cluster (default the
        number of CPUs).
    scheduler : str, optional
        Address of a running Dask scheduler.
    client : distributed.Client, optional
        A Dask client to use (not closed here).
    pool : WorkerPool, optional
        Worker processes of ``func`` to use (not closed here).
    on_note : callable, optional
        Called with a one-line message when a lost task is given again.
    key : str
        Prefix of the Dask task keys (unique per run on a shared cluster).

    Notes
    -----
    Close the generator (or run it to its end) to end the processes and the
    cluster started here; results not yet taken are cancelled.
    """
    from .pool import run_pool

    backend, n, address = check_backend(backend, workers, scheduler, client, pool)
    if not tasks:
        return
    if backend == "serial":
        for task in tasks:
            yield task.index, func(task)
        return
    if backend == "processes":
        stream = pool.run(tasks) if pool is not None else run_pool(func, tasks, n, on_note=on_note)
        try:
            yield from stream
        finally:
            stream.close()
        return
    own = None
    if client is None:
        own = connect(address) if address is not None else start_local_cluster(n)
    stream = _dask(func, tasks, client or own, key)
    try:
        yield from stream
    finally:
        stream.close()
        if own is not None:
            cluster = own.cluster if address is None else None
            own.close()
            if cluster is not None:
                cluster.close()


class Session:
    """One backend for several runs: a worker pool per function, or one Dask client.

    ``"processes"``: a :class:`~stackercrane.studies.sweep.pool.WorkerPool`
    per function, started with its first run and ended by :meth:`close`;
    ``"dask"`` without a client: a client of the scheduler, or of a local
    cluster, made once and closed by :meth:`close` (a client given is not).
    Use it as a context manager.

    Parameters
    ----------
    backend, workers, scheduler, client
        As for :func:`compute`.
    on_note : callable, optional
        Called with a one-line message when a lost task is given again.
    """

    def __init__(
        self,
        backend: str = "serial",
        workers: int | None = None,
        scheduler: str | None = None,
        client: Any = None,
        on_note: Callable[[str], None] | None = None,
    ) -> None:
        self.backend, self.workers, self.scheduler = check_backend(
            backend, workers, scheduler, client
        )
        self.client, self.on_note = client, on_note
        self._pools: dict[Any, Any] = {}
        self._own_client: Any = None

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def options(self, func: Callable[[Any], Any]) -> dict[str, Any]:
        """Keyword arguments of :func:`compute` (or ``run_study``) for a run of ``func``."""
        if self.backend == "serial":
            return {"backend": "serial"}
        if self.backend == "processes":
            if func not in self._pools:
                from .pool import WorkerPool

                self._pools[func] = WorkerPool(func, self.workers, on_note=self.on_note)
            return {"pool": self._pools[func], "workers": self.workers}
        if self.client is None and self._own_client is None:
            self._own_client = (
                connect(self.scheduler) if self.scheduler else start_local_cluster(self.workers)
            )
        return {"client": self.client or self._own_client, "workers": self.workers}

    def compute(
        self, func: Callable[[Any], Any], tasks: Sequence[Any], key: str = "task"
    ) -> Iterator[tuple[int, Any]]:
        """:func:`compute` of ``func`` over ``tasks`` on this session's backend.

        The Dask keys are ``key`` with a token of this run (unique on a
        shared cluster).
        """
        import uuid

        if self.backend != "serial" and len(tasks) <= 1:
            # one task: no pool or cluster to start for it
            yield from compute(func, tasks)
            return
        run_key = f"{key}-{uuid.uuid4().hex[:12]}"
        yield from compute(func, tasks, on_note=self.on_note, key=run_key, **self.options(func))

    def close(self) -> None:
        """End the pools, or the client made here (and its local cluster)."""
        for pool in self._pools.values():
            pool.close()
        self._pools.clear()
        if self._own_client is not None:
            cluster = self._own_client.cluster if self.scheduler is None else None
            self._own_client.close()
            if cluster is not None:
                cluster.close()
            self._own_client = None

    def map_in_order(
        self,
        items: Sequence[Any],
        here: Callable[[Any], Any],
        make_task: Callable[[int, tuple], Any],
        func: Callable[[Any], list],
        *,
        key: str = "batch",
        tasks_per_worker: int = 3,
        progress: Callable[[int, int], None] | None = None,
    ) -> list[Any]:
        """The result of every item, in order: here one by one, or in runs on the workers.

        Serially ``here(item)`` is computed for each item in this process
        (with one BLAS thread, as the workers); otherwise the items are cut
        into about ``tasks_per_worker`` runs per worker, ``make_task(index,
        run)`` makes the picklable task of a run and ``func(task)`` (in a
        worker) returns the list of its items' results.  ``progress(done,
        total)`` is called after each item (serially) or run.
        """
        import itertools

        import numpy as np

        from .run import single_blas_thread

        total = len(items)
        out: list[Any] = [None] * total
        done = 0
        if self.backend == "serial":
            with single_blas_thread():
                for i, item in enumerate(items):
                    out[i] = here(item)
                    done += 1
                    if progress is not None:
                        progress(done, total)
            return out
        n_tasks = max(1, min(total, tasks_per_worker * self.workers))
        bounds = np.linspace(0, total, n_tasks + 1).round().astype(int)
        tasks = [
            make_task(i, tuple(items[lo:hi]))
            for i, (lo, hi) in enumerate(itertools.pairwise(bounds))
            if hi > lo
        ]
        for index, results in self.compute(func, tasks, key=key):
            lo = int(bounds[index])
            out[lo : lo + len(results)] = results
            done += len(results)
            if progress is not None:
                progress(done, total)
        return out
