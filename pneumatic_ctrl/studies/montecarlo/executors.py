"""Where a study's batches run: in this process, or on Dask workers, results in order.

:func:`run_serial` runs them one after the other in this process (no Dask).
:func:`run_on_dask` fans them out with :mod:`dask.distributed`: a
``LocalCluster`` of worker processes on this machine, or an existing cluster
at a scheduler's address. At most :data:`IN_FLIGHT` batches per worker are
submitted at a time, and the results are handed back in batch order (those
that finish early wait, at most that many), so that runs.csv is written as it
comes, in order, with memory flat in the number of runs.
"""

from __future__ import annotations

import logging
import time

__all__ = ["DaskMissing", "SchedulerUnreachable", "IN_FLIGHT", "SCHEDULER_TIMEOUT",
           "run_serial", "run_on_dask", "lost_rows", "leave_sigint_to_the_parent"]

#: Batches submitted per worker before the first comes back (assumed: 4, enough that a
#: worker never waits for the parent, few enough that the buffer stays small).
IN_FLIGHT = 4

#: Seconds to reach a scheduler before giving up (assumed: a cluster on a network answers
#: within a second; 5 s is a stalled address, not a slow one).
SCHEDULER_TIMEOUT = 5.0

#: Attempts of a batch after its first whose worker died (Dask's ``retries``).
RETRIES = 1


class DaskMissing(ImportError):
    """The ``dask`` extra is not installed: the message says how to install it."""


class SchedulerUnreachable(ConnectionError):
    """No scheduler answered at the address within :data:`SCHEDULER_TIMEOUT`."""


def run_serial(batches, fn):
    """``(index, rows)`` of each batch, computed here one after the other."""
    for i, batch in enumerate(batches):
        yield i, fn(batch)


def _dask():
    try:
        import dask.distributed as dd
    except ImportError:
        raise DaskMissing("more than one worker needs Dask: pip install "
                          "'pneumatic-ctrl[dask]' (or pip install '.[dask]' in a checkout), "
                          "or run with --workers 1") from None
    return dd


def connect(workers: int | None = None, scheduler: str | None = None):
    """``(client, cluster or None, start-up seconds)``: a local cluster, or the scheduler's."""
    dd = _dask()
    start = time.perf_counter()
    if scheduler:
        try:
            client = dd.Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SchedulerUnreachable(f"no Dask scheduler answered at {scheduler} within "
                                       f"{SCHEDULER_TIMEOUT:g} s ({type(exc).__name__})"
                                       ) from None
        return client, None, time.perf_counter() - start
    _start_resource_tracker()
    # no dashboard; the scheduler's HTTP server (health checks) on a free port: on its
    # default 8787, taken by any other cluster, it warns on stderr. Dask's ERROR lines are
    # silenced too: a worker's failure reaches runs.csv as a lost batch, and a cluster
    # closed while its workers start or send a heartbeat logs tracebacks of no use
    cluster = dd.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None, silence_logs=logging.CRITICAL,
                              scheduler_kwargs={"dashboard_address": ":0"})
    client = dd.Client(cluster)
    return client, cluster, time.perf_counter() - start


def _start_resource_tracker():
    """Start multiprocessing's resource tracker ignoring SIGHUP, as it ignores SIGINT and SIGTERM.

    A closed terminal sends SIGHUP to its whole process group: a tracker it
    killed is relaunched by the cluster's shutdown and prints a traceback per
    semaphore it no longer knows. It inherits the ignored SIGHUP (across exec)
    when started here; one already running is left as it is.
    """
    import signal
    import threading
    from multiprocessing import resource_tracker
    if not hasattr(signal, "SIGHUP") or threading.current_thread() is not threading.main_thread():
        return
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        resource_tracker.ensure_running()
    finally:
        signal.signal(signal.SIGHUP, previous)


def leave_sigint_to_the_parent():
    """On a worker (``client.run``): ignore SIGINT, which the study's process handles.

    Ctrl-C in a terminal reaches every process of its group, the workers of a
    LocalCluster too: the parent stops the study and closes the cluster, and a
    worker that raised KeyboardInterrupt meanwhile would only print its
    traceback. Returns whether the worker took it (its loop in its main thread).
    """
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        return False
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return True


def lost_rows(batch, reason: str) -> list:
    """Rows for the runs of a batch no worker could finish."""
    from pneumatic_ctrl.studies.montecarlo.runs import failed_row
    _, _, _, runs = batch
    return [(index, p + c, failed_row(f"lost: {reason}")) for index, p, c in runs]


def run_on_dask(batches, fn, client):
    """``(index, rows)`` of each batch, in order, computed on ``client``'s workers.

    A batch whose worker died is retried (:data:`RETRIES`); one that still
    fails gives :func:`lost_rows`, and the study goes on.
    """
    dd = _dask()
    n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
    window = IN_FLIGHT * n_workers
    todo = iter(enumerate(batches))
    index_of, batch_of = {}, {}
    done = dd.as_completed()

    def submit():
        try:
            i, batch = next(todo)
        except StopIteration:
            return False
        future = client.submit(fn, batch, pure=False, retries=RETRIES, key=f"batch-{i}-"
                               f"{time.monotonic_ns()}")
        index_of[future.key], batch_of[i] = i, batch
        done.add(future)
        return True

    for _ in range(window):
        if not submit():
            break
    waiting, expected = {}, 0
    for future in done:
        i = index_of.pop(future.key)
        try:
            rows = future.result()
        except Exception as exc:        # a worker that died too often, or a lost batch
            rows = lost_rows(batch_of[i], f"{type(exc).__name__}: {exc}"[:200])
        batch_of.pop(i)
        future.release()
        waiting[i] = rows
        submit()
        while expected in waiting:
            yield expected, waiting.pop(expected)
            expected += 1
