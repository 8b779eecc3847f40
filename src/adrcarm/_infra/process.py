"""Interrupts and worker processes: Ctrl-C and SIGTERM stop a command at once and leave no orphan.

How a command stops
-------------------
:func:`signals_interrupt` (the ``adrcarm`` command wraps every subcommand in it) turns the first
SIGINT or SIGTERM into an :class:`Interrupted` exception in the main thread; the code unwinds
normally (the worker processes are killed, the staging folder is removed, the lock released) and
the command exits with 128 + the signal number (130 for Ctrl-C, 143 for SIGTERM). A second signal
while that cleanup runs kills the workers with SIGKILL and leaves with ``os._exit`` at once; a
stale staging folder it may leave is removed by the next run into the same folder.
:func:`deferred_interrupts` holds the first signal back while a few renames must happen together
(moving a finished run into ``--out``).

Worker processes (:func:`map_unordered`) ignore SIGINT (a terminal's Ctrl-C goes to the whole
process group; the parent decides), die with the parent on Linux (``PR_SET_PDEATHSIG``, so even a
SIGKILL of the parent leaves no worker behind), and are killed, not waited for, when the parent
stops early: ``ProcessPoolExecutor``'s own shutdown waits for every running task (tens of
seconds for a long simulation) and a second Ctrl-C during that wait deadlocks it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable

#: pids of live worker processes, killed by the second signal
_CHILDREN: set[int] = set()
_STATE = {"installed": False, "deferred": 0, "pending": None, "count": 0}


class Interrupted(KeyboardInterrupt):
    """The command was stopped by a signal (SIGINT: Ctrl-C, or SIGTERM)."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_status(self) -> int:
        return 128 + self.signum


def _handler(signum, frame):
    _STATE["count"] += 1
    if _STATE["count"] > 1:
        _kill_children()
        os.write(2, f"adrcarm: {signal.Signals(signum).name} again: stopped at once\n".encode())
        os._exit(128 + signum)
    if _STATE["deferred"]:
        _STATE["pending"] = signum
        return
    raise Interrupted(signum)


@contextlib.contextmanager
def signals_interrupt():
    """SIGINT and SIGTERM raise :class:`Interrupted` inside the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread() or _STATE["installed"]:
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    _STATE.update(installed=True, count=0, pending=None, deferred=0)
    try:
        for s in old:
            signal.signal(s, _handler)
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _STATE["installed"] = False


@contextlib.contextmanager
def deferred_interrupts():
    """A first signal arriving inside the block is raised when the block ends."""
    _STATE["deferred"] += 1
    try:
        yield
    finally:
        _STATE["deferred"] -= 1
        if not _STATE["deferred"] and _STATE["pending"] is not None:
            signum, _STATE["pending"] = _STATE["pending"], None
            raise Interrupted(signum)


def _kill_children() -> None:
    for pid in list(_CHILDREN):
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
            if os.getppid() == 1:  # the parent died before prctl took effect
                os._exit(1)


def map_unordered(fn: Callable, items: Iterable, workers: int, on_result: Callable) -> None:
    """Call ``fn(item)`` for every item in up to ``workers`` processes; ``on_result(item, value)``
    runs in this process as each one finishes (in completion order).

    An exception from a worker (or from ``on_result``, or an interrupt) kills the other workers
    at once and is re-raised here. ``fn`` and the items must pickle; with the ``fork`` start
    method (Linux) the workers inherit this process's imported modules.
    """
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    items = list(items)
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context()
    pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(items))), mp_context=ctx,
                               initializer=_worker_init)
    try:
        pending = {}
        for item in items:
            pending[pool.submit(fn, item)] = item
            _CHILDREN.update(pool._processes or ())
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                item = pending.pop(f)
                on_result(item, f.result())
    except BaseException:
        _stop(pool, kill=True)
        raise
    else:
        _stop(pool, kill=False)


def _stop(pool, kill: bool) -> None:
    procs = list((pool._processes or {}).values())
    if kill:
        for p in procs:
            with contextlib.suppress(Exception):
                p.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(timeout=1.0)
    else:
        pool.shutdown(wait=True)
    for p in procs:
        _CHILDREN.discard(p.pid)
