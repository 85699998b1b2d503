"""Fan-out of independent work items: serially, on a local Dask cluster, or on a running one.

:func:`map` calls ``fn(item, **shared)`` for every item and returns the results
in item order (:class:`MapResult`). Where the calls run:

* ``workers=1``: in this process, one after the other, no Dask;
* by default (``workers`` None or > 1, no ``scheduler``): an in-process Dask
  ``LocalCluster`` of ``workers`` worker processes (default: the cores this
  process may use), one thread each, bound to 127.0.0.1, no dashboard; it is
  closed when the map ends. Its workers are forked from this process (where
  the platform can fork): they start with this package already imported, in
  about a second, where a fresh interpreter importing it (OR-Tools,
  scikit-learn) takes 5 s of CPU, tens of seconds on a loaded machine; a worker
  that dies is forked again;
* ``scheduler="tcp://HOST:8786"``: a running Dask cluster (``dask scheduler``
  and ``dask worker``, see docs/ROBUST.md); its workers must import this
  package (same version).

The engine is Dask distributed, not a home-made pool: it schedules, moves data
and survives lost workers. ``shared`` values (e.g. the bench and its plans)
are sent to every worker once (``Client.scatter(broadcast=True)``) and
handed to each call, so the items stay small (an index and a seed). A task
whose worker dies is re-run on another (Dask re-schedules it; up to
``distributed.scheduler.allowed-failures`` times); a call that raises is tried
again up to ``retries`` times and then reported in :attr:`MapResult.errors`
(serially the same). Ctrl-C cancels what has not finished and returns what
has (``interrupted``). ``progress`` is called in this process as each item
completes (:class:`Progress` prints it).
"""
from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import dataclass, field
from typing import IO, Any, Callable, Sequence

from .errors import InputError, Problem

#: called as each item completes: (items done, items in all, item index, result or None, error text or None)
ProgressFn = Callable[[int, int, int, Any, "str | None"], None]


def default_workers() -> int:
    """The cores this process may run on (the local cluster's default size)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass
class MapResult:
    """Per item (in item order): its result (None when not done or failed), whether it finished, the
    error text of an item that failed after its retries; whether Ctrl-C ended the map; wall time (s);
    where it ran."""

    results: list[Any]
    done: list[bool]
    errors: dict[int, str] = field(default_factory=dict)
    interrupted: bool = False
    wall_s: float = 0.0
    where: str = "serial"

    @property
    def n_done(self) -> int:
        return sum(self.done)


class Progress:
    """Prints progress as items complete: one updating line on a terminal, else one line per item.

    ``describe(result)`` -> a few words on one result (optional); ``label``: what the items are.
    """

    def __init__(self, label: str = "runs", describe: Callable[[Any], str] | None = None,
                 stream: IO[str] | None = None):
        self.label = label
        self.describe = describe
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self.failed = 0

    def __call__(self, done: int, total: int, index: int, result: Any, error: str | None) -> None:
        if error is not None:
            self.failed += 1
        el = time.monotonic() - self.t0
        left = el / done * (total - done) if done else 0.0
        head = f"{self.label}: {done}/{total} done, {el:.0f} s elapsed, ~{left:.0f} s left"
        if self.failed:
            head += f", {self.failed} errors"
        if self.tty:
            self.stream.write("\r" + head + ("\n" if done == total else ""))
        else:
            what = f"error: {error}" if error is not None else (self.describe(result) if self.describe else "")
            self.stream.write(f"{head}; #{index}: {what}\n")
        self.stream.flush()

    def end(self) -> None:
        """Finish an updating line (after an interruption)."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _serial(fn: Callable, items: Sequence, shared: dict, retries: int, progress: ProgressFn | None,
            out: MapResult) -> None:
    for i, item in enumerate(items):
        for attempt in range(retries + 1):
            try:
                out.results[i] = fn(item, **shared)
                out.errors.pop(i, None)
                break
            except Exception as exc:  # noqa: BLE001 - reported per item, like a Dask task's error
                out.errors[i] = f"{type(exc).__name__}: {exc}"
        out.done[i] = i not in out.errors
        if progress:
            progress(i + 1, len(items), i, out.results[i], out.errors.get(i))


def _client(scheduler: str | None, workers: int):
    """A Dask client (and the local cluster it owns, or None)."""
    import warnings

    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(Problem("--scheduler", scheduler, f"cannot connect to the Dask scheduler: "
                                                               f"{exc}")) from None
        try:
            client.wait_for_workers(1, timeout=30)
        except TimeoutError:
            client.close()
            raise InputError(Problem("--scheduler", scheduler, "the scheduler has no worker (start one with "
                                                               "`dask worker " + scheduler + "`)")) from None
        return client, None
    with warnings.catch_warnings():  # the scheduler's HTTP port (health checks) moving off a busy 8787
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.CRITICAL)
    # CRITICAL: a worker's heartbeat failing while the cluster closes is logged as an ERROR with a
    # traceback (seen at the end of a 34-minute map); task failures come back through the futures
    return Client(cluster), cluster


def _apply(fn: Callable, item: Any, shared: dict) -> Any:
    """``fn(item, **shared)`` on a worker: the shared values travel as one dict, so that none of their
    names (``workers``, ``key``, ``resources``, ...) is taken by ``Client.submit`` for itself."""
    return fn(item, **shared)


def _dask(fn: Callable, items: Sequence, shared: dict, retries: int, progress: ProgressFn | None,
          out: MapResult, scheduler: str | None, workers: int) -> None:
    import multiprocessing

    import dask
    import distributed  # noqa: F401 - its config defaults loaded before the override below, not undone by it

    # local workers forked from here (restarts too, so for the whole map), without the statistical profiler
    # (a thread walking the task's stack every 10 ms); no effect on a remote cluster
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    with dask.config.set({"distributed.worker.multiprocessing-method": method,
                          "distributed.worker.profile.enabled": False}):
        _dask_run(fn, items, shared, retries, progress, out, scheduler, workers)


def _dask_run(fn: Callable, items: Sequence, shared: dict, retries: int, progress: ProgressFn | None,
              out: MapResult, scheduler: str | None, workers: int) -> None:
    from distributed import as_completed

    client, cluster = _client(scheduler, workers)
    n = len(client.scheduler_info(n_workers=-1)["workers"])
    out.where = f"Dask scheduler {scheduler} ({n} workers)" if scheduler else f"local Dask cluster ({n} processes)"
    futures = []
    try:
        scattered = {k: client.scatter(v, broadcast=True, hash=False) for k, v in shared.items()}
        index = {}
        for i, item in enumerate(items):
            f = client.submit(_apply, fn, item, scattered, retries=retries, pure=False)
            index[f.key] = i
            futures.append(f)
        finished = 0
        for f in as_completed(futures):
            i = index[f.key]
            if f.status == "error":
                exc = f.exception()
                out.errors[i] = f"{type(exc).__name__}: {exc}"
            else:
                out.results[i] = f.result()
                out.done[i] = True
            finished += 1
            if progress:
                progress(finished, len(items), i, out.results[i], out.errors.get(i))
    except KeyboardInterrupt:
        out.interrupted = True
        client.cancel(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def map(fn: Callable, items: Sequence, *, shared: dict | None = None, scheduler: str | None = None,
        workers: int | None = None, retries: int = 2, progress: ProgressFn | None = None) -> MapResult:
    """``fn(item, **shared)`` for every item, fanned out as the module docstring says.

    ``fn`` and the items must be picklable (a module-level function, plain data) for Dask.
    """
    shared = dict(shared or {})
    items = list(items)
    if workers is not None and workers < 1:
        raise InputError(Problem("--workers", str(workers), "expected a positive number of workers"))
    out = MapResult([None] * len(items), [False] * len(items))
    t0 = time.monotonic()
    try:
        if scheduler is None and (workers == 1 or (workers is None and default_workers() == 1)):
            _serial(fn, items, shared, retries, progress, out)
        else:
            _dask(fn, items, shared, retries, progress, out, scheduler, workers or default_workers())
    except KeyboardInterrupt:
        out.interrupted = True
    out.wall_s = time.monotonic() - t0
    return out
