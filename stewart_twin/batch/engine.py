"""The batch engine: independent tasks on Dask distributed, or serially in this process.

One code path for a laptop and a cluster::

    with Engine(workers=2) as engine:                      # a LocalCluster of 2 processes
        for done in engine.map_unordered(fly, scenarios):  # results as they complete
            ...

Modes
-----
* ``Engine(workers=N)``, N >= 1: starts a :class:`distributed.LocalCluster` of N worker
  processes (spawned, not forked: MuJoCo and JSBSim are not fork-safe), one thread each, every
  socket on 127.0.0.1 (the scheduler's HTTP endpoint on a free loopback port); closed on exit.
  Default N: the machine's cores.
* ``Engine(address="tcp://host:8786")`` (or the environment variable
  :data:`SCHEDULER_ENV`): connects to a running scheduler instead (``dask scheduler`` and
  ``dask worker`` processes, dask-jobqueue's ``SLURMCluster``, dask-kubernetes, ...; TLS
  addresses work when Dask's TLS configuration is set). Workers must import this package at the
  same version (install the same wheel into their environment): :meth:`Engine.check_workers`.
* ``Engine(workers=0)``: serial, in this process, same API (tests, debugging, profiling).

Tasks are module-level functions (pickled by reference, so importable on the workers) and must
be deterministic: a task whose worker dies is re-run elsewhere (``retries``), and content keys
(``key=``) let the scheduler run a task once however often it is submitted. Every worker runs
its BLAS on one thread (:class:`~stewart_twin.batch.plugins.SingleThreadedBlas`, a worker plugin
registered on start), like the command line
(:func:`stewart_twin.core.threads.single_threaded_blas`): the loop's small products are slower on
several BLAS threads, and N one-thread workers already fill N cores.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

SCHEDULER_ENV: str = "STEWART_TWIN_SCHEDULER"
"""Environment variable with a scheduler address used when no address is given."""
CONNECT_TIMEOUT_S: float = 20.0
"""Time allowed to connect to a scheduler and to see its first worker (s)."""


@dataclass(frozen=True)
class Done:
    """A finished task of :meth:`Engine.map_unordered`.

    Attributes
    ----------
    index : int
        Position of the item in the input.
    key : str or None
        The task key given for it.
    result : object
        The task's return value (None if it failed).
    error : BaseException or None
        The task's exception (a worker that died ``retries + 1`` times gives
        ``distributed.KilledWorker``).
    """

    index: int
    key: str | None
    result: Any = None
    error: BaseException | None = None

    @property
    def ok(self) -> bool:
        """True if the task returned."""
        return self.error is None


class _SerialFuture:
    """A task of the serial engine, computed once on first demand."""

    def __init__(self, fn: Callable[..., Any] | None, args: tuple, kwargs: dict, key: str | None):
        self.fn, self.args, self.kwargs, self.key = fn, args, kwargs, key
        self._done = fn is None
        self._value: Any = args[0] if fn is None else None
        self._error: BaseException | None = None

    def _run(self) -> None:
        if self._done:
            return
        self._done = True
        try:
            args = [a.result() if isinstance(a, _SerialFuture) else a for a in self.args]
            self._value = self.fn(*args, **self.kwargs)  # type: ignore[misc]
        except Exception as exc:  # kept, raised by result()
            self._error = exc
        self.fn = self.args = self.kwargs = None  # type: ignore[assignment]

    def result(self) -> Any:
        self._run()
        if self._error is not None:
            raise self._error
        return self._value

    def exception(self) -> BaseException | None:
        self._run()
        return self._error

    def release(self) -> None:
        pass


class Engine:
    """Run independent tasks serially, on a local cluster, or on a Dask scheduler.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the embedded local cluster (default: the machine's cores); 0 runs
        every task serially in this process. Ignored when connecting to a scheduler.
    address : str, optional
        Scheduler address (``tcp://host:8786``, ``tls://...``); default the environment variable
        :data:`SCHEDULER_ENV`, else the embedded cluster.
    quiet_logs : bool
        Keep Dask's own log output to errors.

    Notes
    -----
    Use as a context manager; the embedded cluster is started on enter and closed on exit.
    """

    def __init__(
        self, workers: int | None = None, address: str | None = None, *, quiet_logs: bool = True
    ) -> None:
        if workers is not None and workers < 0:
            raise ValueError(f"workers must be >= 0, got {workers}")
        self.address = address if address is not None else (os.environ.get(SCHEDULER_ENV) or None)
        self.workers = (os.cpu_count() or 1) if workers is None else int(workers)
        self.quiet_logs = quiet_logs
        self.client: Any = None
        self.cluster: Any = None

    # -- lifecycle -------------------------------------------------------------------------------
    @property
    def mode(self) -> str:
        """``serial``, ``local`` (embedded cluster) or ``remote`` (connected by address)."""
        if self.address:
            return "remote"
        return "serial" if self.workers == 0 else "local"

    def start(self) -> Engine:
        """Start the embedded cluster or connect to the scheduler (idempotent)."""
        if self.client is not None or self.mode == "serial":
            return self
        from distributed import Client

        if self.mode == "remote":
            try:
                self.client = Client(self.address, timeout=CONNECT_TIMEOUT_S)
                self.client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                self.close()
                from stewart_twin.core.errors import UserError

                raise UserError(
                    f"cannot use the Dask scheduler at {self.address}: "
                    f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                ) from None
            self._register_plugins()
            return self
        import dask
        from distributed import LocalCluster

        # Dask's statistical profiler samples every worker thread every 10 ms: about 9 % of a
        # worker's time on these runs (tools/bench_sweep.py), for a view nobody reads here.
        # The embedded workers are spawned with this setting (the nannies pass the config on).
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                # None still binds the scheduler's HTTP server on a fixed 8787 (this Dask
                # version); port 0 gives a free loopback port, so concurrent sweeps do not
                # collide
                dashboard_address="127.0.0.1:0",
                worker_dashboard_address=None,
                silence_logs=logging.ERROR if self.quiet_logs else logging.WARNING,
            )
        self.client = Client(self.cluster)
        self._register_plugins()
        return self

    def _register_plugins(self) -> None:
        """Worker plugins: one BLAS thread per worker (workers joining later get it too)."""
        from stewart_twin.batch.plugins import SingleThreadedBlas

        self.client.register_plugin(SingleThreadedBlas())

    def close(self) -> None:
        """Disconnect, and shut the embedded cluster down."""
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def __enter__(self) -> Engine:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def n_workers(self) -> int:
        """Workers currently connected (1 in serial mode)."""
        if self.client is None:
            return 1
        return len(self.client.nthreads())

    def describe(self) -> str:
        """One line: mode, workers, scheduler address."""
        if self.client is None:
            return "serial (in this process)"
        where = self.client.scheduler.address
        return f"{self.mode} Dask cluster, {self.n_workers} worker(s), scheduler {where}"

    def check_workers(self, module: str = "stewart_twin") -> None:
        """Raise :class:`~stewart_twin.core.errors.UserError` unless every worker imports ``module``
        at this process's version (a cluster installed from another wheel would give other
        numbers, or fail every task)."""
        if self.client is None:
            return
        import importlib

        mine = getattr(importlib.import_module(module), "__version__", None)
        seen = self.client.run(_module_version, module)
        bad = {w: v for w, v in seen.items() if v != mine}
        if bad:
            from stewart_twin.core.errors import UserError

            w, v = next(iter(bad.items()))
            raise UserError(
                f"worker {w} has {module} {v}, this driver {mine}: install the same version on "
                f"every worker ({len(bad)} of {len(seen)} differ)"
            )

    # -- tasks ------------------------------------------------------------------------------------
    def submit(
        self, fn: Callable[..., Any], *args: Any, key: str | None = None, retries: int = 2
    ) -> Any:
        """Submit ``fn(*args)``; futures among ``args`` are passed as their results.

        Returns a future (``result()``, ``exception()``, ``release()``).
        """
        if self.client is None:
            return _SerialFuture(fn, args, {}, key)
        kw: dict[str, Any] = {"retries": retries, "pure": False}
        if key is not None:
            kw["key"] = key
        return self.client.submit(fn, *args, **kw)

    def map(
        self, fn: Callable[..., Any], items: Iterable[Any], *shared: Any, retries: int = 2
    ) -> list[Any]:
        """``[fn(*shared, item) for item in items]``, the calls run as tasks; input order.

        ``shared`` are passed to every call (futures from :meth:`scatter` as their results).
        The first failing task's exception is raised (the others are cancelled).
        """
        futs = [self.submit(fn, *shared, it, retries=retries) for it in items]
        try:
            return [f.result() for f in futs]
        finally:
            for f in futs:
                f.release()

    def scatter(self, obj: Any, broadcast: bool = False) -> Any:
        """Place ``obj`` on the cluster once; pass the returned future to many tasks.

        ``broadcast`` copies it to every worker up front (else it moves on first use).
        """
        if self.client is None:
            return _SerialFuture(None, (obj,), {}, None)
        return self.client.scatter(obj, broadcast=broadcast, hash=False)

    def as_completed(
        self, futures: Sequence[Any]
    ) -> Iterator[tuple[Any, Any, BaseException | None]]:
        """Yield ``(future, result, error)`` as the futures finish (serial: in order)."""
        if self.client is None:
            for f in futures:
                err = f.exception()
                yield f, (None if err is not None else f.result()), err
            return
        from distributed import as_completed

        for f in as_completed(list(futures)):
            if f.status == "finished":
                try:
                    yield f, f.result(), None
                except Exception as exc:  # lost between status and result
                    yield f, None, exc
            else:
                try:
                    err = f.exception()
                except BaseException as exc:  # cancelled futures raise here
                    err = exc
                yield f, None, err if err is not None else RuntimeError(f"task {f.status}")

    def map_unordered(
        self,
        fn: Callable[..., Any],
        items: Iterable[Any],
        *,
        keys: Sequence[str] | None = None,
        retries: int = 2,
        progress: str | None = None,
    ) -> Iterator[Done]:
        """Run ``fn(item)`` for every item; yield :class:`Done` in completion order.

        Parameters
        ----------
        fn : callable
            A module-level function.
        items : iterable
            Arguments, one task each (futures are passed as their results).
        keys : sequence of str, optional
            Content keys, one per item (equal keys run once).
        retries : int
            Re-runs of a task whose worker died or that raised.
        progress : str, optional
            Label of a progress bar on stderr (None: no bar).
        """
        items = list(items)
        if keys is not None and len(keys) != len(items):
            raise ValueError(f"{len(keys)} keys for {len(items)} items")
        futs = [
            self.submit(fn, it, key=None if keys is None else keys[i], retries=retries)
            for i, it in enumerate(items)
        ]
        where = {id(f): i for i, f in enumerate(futs)}
        bar = ProgressBar(len(futs), progress or "", enabled=progress is not None)
        try:
            for f, result, err in self.as_completed(futs):
                i = where[id(f)]
                bar.update(failed=err is not None)
                yield Done(i, None if keys is None else keys[i], result, err)
        finally:
            bar.close()


def _module_version(module: str) -> str:
    """On a worker: the module's ``__version__`` or the import error (one line)."""
    import importlib

    try:
        return str(getattr(importlib.import_module(module), "__version__", "unknown"))
    except Exception as exc:  # reported to the driver
        return f"not importable ({type(exc).__name__}: {exc})"


class ProgressBar:
    """A tqdm bar on stderr with ETA and a failure count (no-op when disabled).

    Parameters
    ----------
    total : int
        Tasks expected.
    label : str
        Text before the bar.
    enabled : bool
    initial : int
        Tasks already done (e.g. on resume).
    """

    def __init__(self, total: int, label: str, enabled: bool = True, initial: int = 0) -> None:
        self.failed = 0
        self.bar: Any = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                initial=initial,
                desc=label,
                unit="run",
                file=sys.stderr,
                dynamic_ncols=True,
                smoothing=0.1,
            )
            self.bar.set_postfix(failed=0)

    def update(self, failed: bool = False) -> None:
        """One task finished."""
        self.failed += int(failed)
        if self.bar is not None:
            if failed:
                self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
