"""Dask worker plugins of the batch engine (imported on start, when Dask is in use)."""

from __future__ import annotations

from contextlib import ExitStack
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin


class SingleThreadedBlas(WorkerPlugin):
    """BLAS on one thread in the worker process, from its setup to its teardown.

    :func:`~stewart_twin.core.threads.single_threaded_blas`, as in the command line: the loop's
    small matrix products are slower on several BLAS threads, and a cluster of one-thread
    workers already fills its cores. Registered by :meth:`stewart_twin.batch.engine.Engine.start`
    under one name, so it is set up once per worker, also on workers that join later.
    """

    name = "stewart-twin-single-threaded-blas"
    idempotent = True

    def __init__(self) -> None:
        self._stack: ExitStack | None = None

    def setup(self, worker: Any) -> None:
        from stewart_twin.core.threads import single_threaded_blas

        self._stack = ExitStack()
        self._stack.enter_context(single_threaded_blas())

    def teardown(self, worker: Any) -> None:
        if self._stack is not None:
            self._stack.close()
            self._stack = None

    def __getstate__(self) -> dict[str, Any]:
        return {}  # an open context does not travel

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._stack = None
