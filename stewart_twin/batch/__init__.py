"""Batch runs: the Dask engine, sweep specs and the sweep runner.

:mod:`~stewart_twin.batch.engine` dispatches independent tasks (serial, a local cluster, or any
Dask scheduler by address); :mod:`~stewart_twin.batch.spec` parses and validates a sweep spec
into flights and runs; :mod:`~stewart_twin.batch.sweep` flies, runs and tabulates them.
"""
