"""Running a study: chunks of work, execution backends, parts on disk, resume, the dataset.

The points of a study are cut into chunks: blocks of the grid (or runs of
samples) of at most ``chunk_size`` points (:attr:`StudySpec.chunk_shape`).
A chunk is computed by :func:`evaluate_chunk`, point by point with the
library's own model and modal analysis and **one BLAS thread**
(:func:`single_blas_thread`), so every value is exactly what a model built
on its own gives, bit for bit, whatever the chunking and the backend
(nothing is summed or reduced across points or chunks).  Backends:

``"serial"``
    In this process.
``"processes"``
    :func:`~stackercrane.studies.sweep.pool.run_pool`: ``workers`` local processes
    that die with the command and retry a chunk whose worker was lost.
``"dask"``
    A Dask cluster (optional package ``distributed``, the ``[sweep]``
    extra): a ``LocalCluster(n_workers=workers, threads_per_worker=1)``
    started for the run, a running scheduler at ``scheduler`` (an address
    such as ``tcp://10.0.0.5:8786``), or a ``client`` given.  Dask computes a
    chunk lost with a worker again.

Without a chunk size given, a pool gets about four chunks per worker (at
most ``chunk_size`` points each), so that the workers share the work evenly;
with ``serial_when_faster`` a study too small to repay the start-up of the
pool (estimated from the time of one point) is computed in this process,
and ``on_note`` says so.

With an output ``out`` (``.nc`` NetCDF4 or ``.zarr``), the packages that
write it are checked before any work, and every finished chunk is written at
once to the Zarr store ``<out>.parts`` (:mod:`stackercrane.studies.sweep.store`), so
an interrupted run keeps its finished chunks and ``resume=True`` computes
only the missing ones.  A run that fails before it has finished a chunk
leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from ...core.validation import ParameterError, check_integer
from ...crane.parameters import Crane
from .backends import BACKENDS, check_backend, compute
from .quantities import Point, Variable, with_swept_options
from .spec import StudySpec

if TYPE_CHECKING:
    import xarray as xr

__all__ = [
    "BACKENDS",
    "STARTUP_SECONDS",
    "ChunkTask",
    "TextProgress",
    "evaluate_chunk",
    "run_study",
    "single_blas_thread",
    "variables",
]

_INVALID_ERRORS = (ParameterError, np.linalg.LinAlgError, ArithmeticError)
#: estimated wall time to start a pool of worker processes (the forkserver
#: imports the package once, about 1 s on the 2-core machine of docs/speed)
STARTUP_SECONDS = 1.0
#: chunks per worker when the chunk size is chosen from the number of workers
_CHUNKS_PER_WORKER = 4


def single_blas_thread() -> contextlib.AbstractContextManager[Any]:
    """Context manager: one BLAS (and OpenMP) thread in this process, restored on exit.

    Every backend computes under it, the serial path included: BLAS kernels
    with several threads split their sums differently, which changes the
    last bits of the results (up to 3e-12 relative at N_d = 186), and the
    small dense problems of one crane gain nothing from threads.
    """
    return _blas_controller().limit(limits=1)


@functools.lru_cache(maxsize=1)
def _blas_controller() -> Any:
    """This process's thread pools (BLAS, OpenMP), found once: scanning costs ~30 ms."""
    import scipy.linalg  # noqa: F401  (load SciPy's BLAS before the scan)
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


@dataclass(frozen=True, eq=False)
class ChunkTask:
    """The work of one chunk: everything needed to compute it, picklable.

    Attributes
    ----------
    index : int
        Chunk number.
    base : Crane
        The base crane.
    keys : tuple of tuple
        Path (keys, 0-based indices) of every parameter.
    integer : tuple of bool
        Which parameters are integers.
    values : ndarray, shape (n, p)
        Parameter values of the chunk's points.
    quantities : tuple
        Configured quantities.
    """

    index: int
    base: Crane
    keys: tuple[tuple[str | int, ...], ...]
    integer: tuple[bool, ...]
    values: np.ndarray
    quantities: tuple[Any, ...]


def variables(quantities: Iterable[Any]) -> list[Variable]:
    """The dataset variables that the configured quantities fill, in order."""
    return [v for q in quantities for v in q.variables()]


def _set_in(value: Any, keys: tuple[str | int, ...], new: Any) -> Any:
    """``value`` (a tuple, or a nested tuple) with the entry at ``keys`` replaced."""
    if not keys:
        return new
    items = list(value)
    items[keys[0]] = _set_in(items[keys[0]], keys[1:], new)  # type: ignore[index]
    return tuple(items)


#: dimensions of a section's cross-section (RectangularHollowSection), parameter names
_SHAPE_FIELDS = ("width", "depth", "thickness", "corner_radius")


def with_values(
    base: Crane,
    keys: tuple[tuple[str | int, ...], ...],
    integer: tuple[bool, ...],
    values: np.ndarray,
) -> Crane:
    """The base crane with the numbers at ``keys`` (crane-mapping paths) replaced.

    All changes to one component are applied together and the crane is
    rebuilt once, so only the final combination is validated (as
    :meth:`~stackercrane.Crane.from_dict` of the changed mapping would).
    The dimensions of a section given by its cross-section (``width``,
    ``depth``, ``thickness``, ``corner_radius`` of ``shape = "rhs"``) change
    the cross-section, from which its area, second moment and section modulus
    follow (:meth:`~stackercrane.MastSection.with_shape`); those three cannot
    be set on such a section as well.

    Raises
    ------
    ParameterError
        If the changed crane is not admissible (naming the parameter).
    """
    components: dict[str, dict[str, Any]] = {}
    sections: dict[int, dict[str, Any]] = {}
    crane_fields: dict[str, Any] = {}
    for path, is_int, v in zip(keys, integer, values, strict=True):
        number = int(v) if is_int else float(v)
        if path[0] == "quantities":  # an option of a quantity (with_swept_options)
            continue
        if path[0] == "mast":
            if path[1] == "sections":
                sections.setdefault(int(path[2]), {})[str(path[3])] = number
            else:
                crane_fields[str(path[1])] = number
            continue
        component = "model_options" if path[0] == "model" else str(path[0])  # [model] table
        changes = components.setdefault(component, {})
        field_name = str(path[1])
        if len(path) > 2:
            current = changes.get(field_name, getattr(getattr(base, component), field_name))
            changes[field_name] = _set_in(current, path[2:], number)
        else:
            changes[field_name] = number
    for name, changes in components.items():
        try:
            crane_fields[name] = replace(getattr(base, name), **changes)
        except ParameterError as err:
            raise err.with_prefix("model" if name == "model_options" else name) from None
    if sections:
        secs = list(base.sections)
        for i, changes in sections.items():
            # the cross-section's dimensions (shape = "rhs"): A, I and W follow from them
            shape = {k: changes.pop(k) for k in list(changes) if k in _SHAPE_FIELDS}
            try:
                if shape:
                    secs[i] = secs[i].with_shape(replace(secs[i].shape, **shape))
                secs[i] = replace(secs[i], **changes)
            except ParameterError as err:
                raise err.with_prefix(f"mast.sections[{i}]") from None
        crane_fields["sections"] = tuple(secs)
    return replace(base, **crane_fields)


def evaluate_point(
    base: Crane,
    keys: tuple[tuple[str | int, ...], ...],
    integer: tuple[bool, ...],
    values: np.ndarray,
    quantities: tuple[Any, ...],
    damping: Any = None,
) -> tuple[dict[str, np.ndarray], str]:
    """Compute the quantities of one crane.

    Parameters
    ----------
    base, keys, integer, values
        The base crane and the numbers to change (see :func:`with_values`).
    quantities : tuple
        Configured quantities.
    damping : RayleighDamping, optional
        The crane's Rayleigh damping, when known already (it is the same for
        every point unless a damping number is varied); default: from the
        crane's specification, as :meth:`~stackercrane.MultiBodyModel.modes` does.

    Returns
    -------
    values : dict of ndarray
        One entry per variable (empty where the crane is invalid).
    error : str
        Empty for a valid crane; else the error that made it invalid.
    """
    out: dict[str, np.ndarray] = {}
    try:
        crane = with_values(base, keys, integer, values)
        quantities = with_swept_options(quantities, keys, values)
        point = Point(crane.model(), damping)
        for q in quantities:
            out.update(q.compute(point))
    except _INVALID_ERRORS as err:
        error = str(err) if isinstance(err, ParameterError) else f"{type(err).__name__}: {err}"
        return {}, error or type(err).__name__
    return out, ""


def evaluate_chunk(task: ChunkTask) -> dict[str, np.ndarray]:
    """Compute one chunk (a pure function of ``task``), with one BLAS thread.

    Returns
    -------
    dict of ndarray
        Every variable with the points first, shape (n, *variable.shape);
        ``valid`` (bool, n) and ``error`` (str, n).
    """
    with single_blas_thread():
        return _evaluate_chunk(task)


def _evaluate_chunk(task: ChunkTask) -> dict[str, np.ndarray]:
    variables_ = variables(task.quantities)
    n = task.values.shape[0]
    damping = None
    if not any(k[0] == "damping" for k in task.keys):
        damping = task.base.model().damping()  # the same for every point of the chunk
    arrays = {v.name: np.full((n, *v.shape), np.nan) for v in variables_}
    valid = np.zeros(n, dtype=bool)
    errors = [""] * n
    for i in range(n):
        values, error = evaluate_point(
            task.base, task.keys, task.integer, task.values[i], task.quantities, damping
        )
        if error:
            errors[i] = error
            continue
        valid[i] = True
        for v in variables_:
            arrays[v.name][i] = values[v.name]
    arrays["valid"] = valid
    arrays["error"] = np.array(errors, dtype=str)
    return arrays


# ------------------------------------------------------------- progress
class TextProgress:
    """A one-line text progress bar (no dependency), e.g. on stderr.

    Parameters
    ----------
    total : int
        Number of chunks.
    points : int
        Number of points.
    stream : file, optional
        Where to write (default ``sys.stderr``).
    label : str
        Text in front of the bar.
    """

    def __init__(
        self, total: int, points: int, stream: IO[str] | None = None, label: str = "sweep"
    ) -> None:
        self.total, self.points, self.label = total, points, label
        self.stream = sys.stderr if stream is None else stream
        self.start = time.monotonic()
        self._last = -1.0

    def update(self, chunks: int, points: int, force: bool = False) -> None:
        """Show ``chunks`` of the chunks and ``points`` of the points done."""
        now = time.monotonic()
        if not force and now - self._last < 0.2 and chunks < self.total:
            return
        self._last = now
        width = 30
        filled = width * chunks // max(self.total, 1)
        bar = "#" * filled + "." * (width - filled)
        self.stream.write(
            f"\r{self.label} [{bar}] {chunks}/{self.total} chunks, "
            f"{points}/{self.points} points, {now - self.start:.1f} s"
        )
        self.stream.flush()

    def close(self) -> None:
        """End the line."""
        self.stream.write("\n")
        self.stream.flush()


# --------------------------------------------------------------- backends
# -------------------------------------------------------------- planning
def pool_chunk_size(points: int, workers: int, largest: int) -> int:
    """Points per chunk for a pool: about four chunks per worker, at most ``largest``."""
    return max(1, min(largest, math.ceil(points / (_CHUNKS_PER_WORKER * workers))))


def _seconds_per_point(spec: StudySpec) -> float:
    """Time of one point, the faster of the first two (the first pays for imports)."""
    keys = tuple(p.keys for p in spec.parameters)
    integer = tuple(p.integer for p in spec.parameters)
    best = math.inf
    for i in range(min(2, spec.size)):
        task = ChunkTask(-1, spec.base, keys, integer, spec.points[i : i + 1], spec.quantities)
        t0 = time.perf_counter()
        evaluate_chunk(task)
        best = min(best, time.perf_counter() - t0)
    return best


def serial_is_faster(seconds: float, workers: int, startup: float = STARTUP_SECONDS) -> bool:
    """Whether ``seconds`` of serial work end sooner here than on a new pool of ``workers``.

    The pool takes ``startup`` + ``seconds`` / ``workers`` (no better than
    ideal sharing), this process ``seconds``.
    """
    return workers <= 1 or startup + seconds / workers >= seconds


# ------------------------------------------------------------------- run
def run_study(
    spec: StudySpec,
    out: str | os.PathLike[str] | None = None,
    *,
    backend: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: bool | IO[str] | None = False,
    on_chunk: Callable[[int], None] | None = None,
    on_note: Callable[[str], None] | None = None,
    serial_when_faster: bool = False,
    pool: Any = None,
) -> xr.Dataset:
    """Compute a study and return (and, with ``out``, write) its dataset.

    Parameters
    ----------
    spec : StudySpec
        From :func:`~stackercrane.studies.sweep.load_spec` or
        :func:`~stackercrane.studies.sweep.parse_spec`.
    out : path, optional
        ``.nc`` (NetCDF4, h5netcdf) or ``.zarr`` (Zarr store) to write; finished
        chunks are kept in the Zarr store :func:`parts_folder` ``(out)`` until it
        is written.
    backend : {"serial", "processes", "dask"}
        Where the chunks are computed (see the module notes); ``scheduler`` or
        ``client`` imply ``"dask"``.
    workers : int, optional
        Processes (``"processes"``) or workers of the local Dask cluster
        (``"dask"``); default the number of CPUs.
    scheduler : str, optional
        Address of a running Dask scheduler.
    client : distributed.Client, optional
        A Dask client to use (not closed here).
    resume : bool
        Continue an interrupted run: keep the chunks in the parts store and
        compute only the missing ones (a damaged store or chunk is reported
        through ``on_note`` and computed again).
    chunk_size : int, optional
        Largest number of points per chunk, instead of the specification's;
        without it a pool or cluster gets about four chunks per worker.
    progress : bool or file
        Show a text progress bar on stderr (``True``) or on a given stream.
    on_chunk : callable, optional
        Called with the chunk index after each chunk computed here has been
        stored (an exception it raises interrupts the run).
    on_note : callable, optional
        Called with one-line notes: a small study computed serially, a chunk
        retried after its worker died, a damaged part computed again.
    serial_when_faster : bool
        Compute in this process when the study is too small to repay the
        start-up of a pool (:func:`serial_is_faster`, from the time of one point).
    pool : WorkerPool, optional
        Worker processes to compute on (``"processes"`` implied; not closed
        here): one pool kept for many studies, e.g. the batches of an
        optimisation (:class:`~stackercrane.studies.sweep.pool.WorkerPool`
        of :func:`evaluate_chunk`); ``workers`` defaults to its size.

    Returns
    -------
    xarray.Dataset
        See :func:`~stackercrane.studies.sweep.study_dataset`; with ``out`` the file
        written, opened lazily (Dask-backed; ``.load()`` reads it into memory).
    """
    from .dataset import check_output, open_study, study_dataset
    from .store import PartsStore

    if not isinstance(spec, StudySpec):
        raise ParameterError("spec", "must be a StudySpec (see load_spec)", spec)
    fmt = check_output(out) if out is not None else None
    backend, n_workers, scheduler = check_backend(backend, workers, scheduler, client, pool)
    if chunk_size is not None:
        spec = replace(spec, chunk_size=check_integer("chunk_size", chunk_size, 1))
    note = on_note or (lambda text: None)

    if backend == "processes" and serial_when_faster:
        per_point = _seconds_per_point(spec)
        if serial_is_faster(per_point * spec.size, n_workers):
            note(
                f"{spec.size} points take about {per_point * spec.size:.1f} s here, less "
                f"than starting {n_workers} worker processes saves: computed in this process"
            )
            backend = "serial"
    if chunk_size is None and backend != "serial":
        cluster = n_workers if client is None and scheduler is None else max(n_workers, 2)
        spec = replace(spec, chunk_size=pool_chunk_size(spec.size, cluster, spec.chunk_size))

    store = None
    if out is not None:
        store = PartsStore.open(
            out, spec, resume=resume, chunk_size_given=chunk_size is not None, on_note=note
        )
        spec = store.spec
    results: dict[int, dict[str, np.ndarray]] = {}
    done = set(np.flatnonzero(store.done).tolist()) if store is not None else set()
    keys = tuple(p.keys for p in spec.parameters)
    integer = tuple(p.integer for p in spec.parameters)
    tasks = [
        ChunkTask(i, spec.base, keys, integer, spec.points[spec.chunk_points(i)], spec.quantities)
        for i in range(spec.chunks)
        if i not in done
    ]
    bar = None
    if progress:
        bar = TextProgress(spec.chunks, spec.size, None if progress is True else progress)
    done_points = sum(int(spec.chunk_points(i).size) for i in done)
    finished = len(done)
    if bar is not None:
        bar.update(finished, done_points, force=True)

    stream: Iterator[tuple[int, dict[str, np.ndarray]]] = iter(())
    completed = False
    try:
        from .pool import terminate_as_interrupt

        with terminate_as_interrupt():
            stream = compute(
                evaluate_chunk,
                tasks,
                backend=backend,
                workers=n_workers,
                scheduler=scheduler,
                client=client,
                pool=pool if backend == "processes" else None,
                on_note=note,
                key=f"{spec.fingerprint[:16]}-chunk",
            )
            for index, arrays in stream:
                if store is not None:
                    store.write(index, arrays)
                else:
                    results[index] = arrays
                finished += 1
                done_points += int(arrays["valid"].size)
                if bar is not None:
                    bar.update(finished, done_points)
                if on_chunk is not None:
                    on_chunk(index)
            completed = True
    finally:
        stream.close()  # ends the pool or cluster started here, cancels what is queued
        if bar is not None:
            bar.update(finished, done_points, force=True)
            bar.close()
        if store is not None and not completed and store.created and not store.done.any():
            store.remove()  # nothing finished: leave nothing behind

    if store is None:
        return study_dataset(spec, [results[i] for i in range(spec.chunks)])
    assert out is not None and fmt is not None
    path = store.finish(out, fmt)
    return open_study(path, chunks={})
