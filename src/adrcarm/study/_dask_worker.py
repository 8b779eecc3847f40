"""What the worker processes of a study's own LocalCluster run at start-up (a Dask worker plugin).

Kept apart from :mod:`adrcarm.study.engine` so that engine imports nothing of Dask until a cluster
is wanted; Dask imports this module on every worker (adrcarm is installed there).
"""

from __future__ import annotations

import contextlib
import signal

from distributed.diagnostics.plugin import WorkerPlugin


class IgnoreSigint(WorkerPlugin):
    """The worker ignores SIGINT: a terminal's Ctrl-C reaches the whole process group, and only the
    study process decides what it means (it closes the cluster). Registered on a LocalCluster the
    study starts itself, never on an existing cluster (``--scheduler``): those workers are not
    ours. The workers already start with SIGINT blocked (engine._start_local_cluster); this makes
    it ignored as well, so a pending Ctrl-C is dropped rather than kept."""

    name = "adrcarm-ignore-sigint"
    idempotent = True

    def setup(self, worker):
        with contextlib.suppress(ValueError):   # not the main thread: the mask still holds it back
            signal.signal(signal.SIGINT, signal.SIG_IGN)
