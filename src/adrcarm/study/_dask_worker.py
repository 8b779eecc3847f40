"""What the worker processes of a study's own LocalCluster run at start-up (a Dask worker plugin).

Kept apart from :mod:`adrcarm.study.executors` so that it imports nothing of Dask until a cluster
is wanted; Dask imports this module on every worker (adrcarm is installed there).
"""

from __future__ import annotations

import contextlib
import logging
import signal

from distributed.diagnostics.plugin import WorkerPlugin

#: what Dask's worker logs, with a traceback, when the scheduler's side of a heartbeat closes first
#: (a known race when a cluster is closed, dask/distributed#7105); the worker goes on or closes
HEARTBEAT_FAILURE = "Failed to communicate with scheduler during heartbeat"


class StudyWorker(WorkerPlugin):
    """A worker of the study's own LocalCluster (never of an existing one, ``--scheduler``: those
    workers are not ours):

    * ignores SIGINT: a terminal's Ctrl-C reaches the whole process group, and only the study
      process decides what it means (it closes the cluster). The workers already start with
      SIGINT blocked (executors._start_local_cluster); ignoring it drops a pending Ctrl-C too;
    * drops the heartbeat failure its logging reports when the cluster closes under a worker
      that is still busy (Ctrl-C during a study): the command's stderr keeps its one line.
    """

    name = "adrcarm-study-worker"
    idempotent = True

    def setup(self, worker):
        with contextlib.suppress(ValueError):   # not the main thread: the mask still holds it back
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        log = logging.getLogger("distributed.worker")
        if _not_a_heartbeat_failure not in log.filters:
            log.addFilter(_not_a_heartbeat_failure)


def _not_a_heartbeat_failure(record: logging.LogRecord) -> bool:
    return not str(record.msg).startswith(HEARTBEAT_FAILURE)
