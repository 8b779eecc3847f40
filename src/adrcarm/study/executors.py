"""Where a study's batches run: in this process, or as futures on a Dask cluster (a new LocalCluster,
or an existing one by address)."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time

from ..errors import ConfigError
from .worker import run_batch


# ---------------------------------------------------------------------- executors
class SerialExecutor:
    """Batches one after the other in this process."""

    workers = 0
    description = "in this process"

    def map_unordered(self, batches, fn=None):
        """``fn(*batch)`` for each batch (default :func:`~adrcarm.study.worker.run_batch`)."""
        fn = fn or run_batch
        for b in batches:
            yield b, fn(*b), None

    def close(self):
        pass


class DaskExecutor:
    """Batches as futures on a Dask cluster: a new LocalCluster, or an existing one by address."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        from dask.distributed import Client

        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise ConfigError(None, "--scheduler", scheduler, f"the address of a running Dask scheduler "
                                  f"(e.g. tcp://host:8786); connecting failed: {exc}") from None
            self.description = f"the Dask cluster at {scheduler}"
        else:
            n = workers or os.cpu_count() or 1
            # one single-threaded process per core; numba and BLAS stay on that thread; the
            # scheduler's HTTP server on any free port (another cluster may hold 8787)
            env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                   "MKL_NUM_THREADS": "1"}
            self.cluster = _start_local_cluster(n_workers=n, threads_per_worker=1, processes=True,
                                                dashboard_address=":0", env=env, silence_logs=logging.ERROR)
            try:
                self.client = Client(self.cluster)
                from ._dask_worker import StudyWorker

                self.client.register_plugin(StudyWorker())
            except BaseException:
                self.close()
                raise
            self.description = f"a LocalCluster of {n} worker process{'es' if n > 1 else ''}"
        self.workers = len(self.client.nthreads()) if not self.cluster else n

    def map_unordered(self, batches, fn=None):
        """``fn(*batch)`` for each batch on the cluster (default :func:`~adrcarm.study.worker.run_batch`),
        yielded as they finish."""
        from dask.distributed import as_completed

        fn = fn or run_batch
        futs = {}
        for i, b in enumerate(batches):
            f = self.client.submit(fn, *b, pure=False, key=f"adrcarm-batch-{i}-{os.urandom(4).hex()}")
            futs[f] = b
        try:
            for fut in as_completed(list(futs)):
                b = futs.pop(fut)
                try:
                    yield b, fut.result(), None
                except Exception as exc:  # noqa: BLE001 -- e.g. KilledWorker after Dask's retries
                    yield b, None, f"{type(exc).__name__}: {exc}"
                fut.release()
        except KeyboardInterrupt:      # Ctrl-C or SIGTERM (Interrupted) while waiting on the cluster
            self._quiet_event_loop()
            raise
        finally:
            for f in futs:
                f.cancel()

    def _quiet_event_loop(self) -> None:
        """Silence the event loop's error log until :meth:`close`: an interrupt that lands while
        ``distributed.utils.sync`` waits can make sync's own cancel callback fail on the loop
        thread (a NameError it logs with a traceback); the interruption is reported by the caller."""
        log = logging.getLogger("tornado.application")
        if getattr(self, "_loop_log_level", None) is None:
            self._loop_log_level = log.level
            log.setLevel(logging.CRITICAL + 1)

    def close(self):
        try:
            if getattr(self, "client", None) is not None:
                self.client.close()
        finally:
            try:
                if self.cluster is not None:
                    self.cluster.close()
            finally:
                level = getattr(self, "_loop_log_level", None)
                if level is not None:
                    logging.getLogger("tornado.application").setLevel(level)
                    self._loop_log_level = None


#: how long an interrupted cluster start may take to stop before this process goes on without it [s]
_ABANDON_WAIT_S = 10.0


def _start_local_cluster(**kwargs):
    """``LocalCluster(**kwargs)``, started so that Ctrl-C and SIGTERM stop the start itself.

    The cluster starts in a thread of its own whose SIGINT is blocked: its event loop thread, and
    through it every worker process its nannies spawn (also one restarted later), inherit the
    blocked SIGINT, so a terminal's Ctrl-C never reaches a worker, not even in the second it
    imports. This thread keeps its handler and waits interruptibly (not ``Thread.join``, which an
    interrupt leaves believing the thread has ended). On an interrupt the start is abandoned: the
    worker processes it started are killed, so it fails at once (Dask's logging is silenced
    meanwhile: the failure is ours), or a cluster that came up in that instant is closed; then
    the interrupt goes on up, within a fraction of a second.

    multiprocessing starts its resource tracker with SIGINT blocked and *unblocks* it afterwards in
    the thread that started it; it is started here, before the mask, so that does not happen in
    the start thread (and the tracker's own start-up cannot be interrupted either).
    """
    import multiprocessing as mp
    from multiprocessing import resource_tracker

    from dask.distributed import LocalCluster

    state = {"cluster": None, "error": None, "abandoned": False}
    done, lock = threading.Event(), threading.Lock()
    ours_before = set(mp.active_children())

    def start():
        try:
            cluster = LocalCluster(**kwargs)
        except BaseException as exc:  # noqa: BLE001 -- handed to the waiting thread
            state["error"] = exc
        else:
            with lock:
                keep = not state["abandoned"]
                if keep:
                    state["cluster"] = cluster
            if not keep:
                with contextlib.suppress(Exception):
                    cluster.close()
        finally:
            done.set()

    resource_tracker.ensure_running()
    mask = hasattr(signal, "pthread_sigmask")
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if mask else None
    try:
        threading.Thread(target=start, name="adrcarm LocalCluster start", daemon=True).start()
    finally:
        if mask:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
    try:
        while not done.wait(0.1):
            pass
    except BaseException:
        _abandon_start(state, lock, done, ours_before)
        raise
    if state["error"] is not None:
        raise state["error"]
    return state["cluster"]


def _abandon_start(state, lock, done, ours_before) -> None:
    """Stop a cluster start nobody waits for any more (see :func:`_start_local_cluster`)."""
    import multiprocessing as mp

    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.CRITICAL + 1)
    try:
        with lock:
            state["abandoned"] = True
            cluster, state["cluster"] = state["cluster"], None
        if cluster is not None:          # it came up just now
            with contextlib.suppress(Exception):
                cluster.close()
            return
        deadline = time.monotonic() + _ABANDON_WAIT_S
        while not done.is_set() and time.monotonic() < deadline:
            for p in set(mp.active_children()) - ours_before:
                with contextlib.suppress(Exception):
                    p.kill()
            done.wait(0.05)
    finally:
        log.setLevel(level)


def make_executor(workers: int | None, scheduler: str | None):
    if scheduler:
        return DaskExecutor(scheduler=scheduler)
    if workers == 0:
        return SerialExecutor()
    return DaskExecutor(workers=workers)


# ---------------------------------------------------------------------- the driver
